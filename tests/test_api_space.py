"""ibsr.StateSpace against an independent mixed-radix definition (first variable fastest)."""

import itertools

import pytest

import ibsr


def brute_force_index(features, sizes):
    index, stride = 0, 1
    for x, k in zip(features, sizes, strict=True):
        index += x * stride
        stride *= k
    return index


@pytest.mark.parametrize("sizes", [[1], [7], [4, 4], [4, 4, 8, 2, 2, 2], [3, 1, 5]])
def test_index_and_features_are_inverse_bijections(sizes):
    space = ibsr.StateSpace(sizes)
    n = 1
    for k in sizes:
        n *= k
    assert space.n_states == n == len(space)
    assert space.sizes == tuple(sizes)
    assert space.n_inputs == len(sizes)
    seen = set()
    for features in itertools.product(*(range(k) for k in sizes)):
        s = space.index(features)
        assert s == brute_force_index(features, sizes)
        assert space.features(s) == features
        seen.add(s)
    assert seen == set(range(n))


def test_index_accepts_lists_and_tuples():
    space = ibsr.StateSpace((4, 4))
    assert space.index([1, 2]) == space.index((1, 2)) == 9


def test_equality_and_repr():
    assert ibsr.StateSpace([4, 4]) == ibsr.StateSpace((4, 4))
    assert ibsr.StateSpace([4, 4]) != ibsr.StateSpace([4, 5])
    assert repr(ibsr.StateSpace([4, 2])) == "StateSpace([4, 2])"


@pytest.mark.parametrize(
    ("sizes", "match"),
    [([], "at least one"), ([4, 0], "size 0"), ([1 << 20, 1 << 20], "more than")],
)
def test_bad_sizes_raise_state_space_size_error(sizes, match):
    with pytest.raises(ibsr.StateSpaceSizeError, match=match):
        ibsr.StateSpace(sizes)


def test_negative_size_names_the_argument():
    with pytest.raises(ibsr.InvalidParameterError, match="sizes"):
        ibsr.StateSpace([4, -1])


@pytest.mark.parametrize("features", [[4, 0], [0, 4], [0], [0, 0, 0], [-1, 0]])
def test_bad_features_raise_invalid_features_error(features):
    space = ibsr.StateSpace([4, 4])
    with pytest.raises(ibsr.InvalidFeaturesError, match="features"):
        space.index(features)


@pytest.mark.parametrize("state", [16, 17, -1, 1 << 40])
def test_state_out_of_range(state):
    space = ibsr.StateSpace([4, 4])
    with pytest.raises(ibsr.StateOutOfRangeError, match=f"state {state} out of range"):
        space.features(state)
    with pytest.raises(ValueError):
        space.features(state)


def test_documented_keyword_names():
    space = ibsr.StateSpace(sizes=[3, 2])
    assert space.index(features=[2, 1]) == 5
    assert space.features(index=5) == (2, 1)
