"""ibsr.boltzmann against a numerically careful NumPy reference; StateSpace.bias by brute force."""

import itertools
import math

import numpy as np
import pytest

import ibsr


def reference_boltzmann(z, temperature):
    z = np.asarray(z, dtype=float)
    if temperature == 0.0:
        best = z == z.max()
        return best / best.sum()
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        shifted = z - z.max()  # <= 0; -inf when the difference overflows (scores near +-MAX)
        scaled = shifted / temperature
        # Where the difference overflows, divide each term first: (z_a / T) - (max z / T).
        overflow = ~np.isfinite(shifted)
        scaled[overflow] = z[overflow] / temperature - z.max() / temperature
        weights = np.exp(scaled)
    return weights / weights.sum()


CASES = [
    ([1.0, 2.0, 3.0], 1.0),
    ([1.0, 2.0, 3.0], 0.5),
    ([0.0, 0.0, 0.0, 0.0], 2.0),
    ([5.0, 5.0, 1.0], 0.0),
    ([1e308, -1e308, 0.0], 1.0),
    ([1e308, 1e308], 1e-300),
    ([-1e300, -1e300 + 1e285, 3.0], 1e-300),
    ([700.0, 0.0], 1.0),
    ([-745.0, 0.0, 745.0], 1.0),
    ([0.1, 0.2, 0.3], 1e-300),
    ([0.1, 0.2, 0.3], 1e300),
    ([3.0], 0.0),
    ([1.7e308, -1.7e308], 1.7e308),  # softmax([1, -1]) though the difference overflows
    ([1e308, -1e308, 0.0], 1e308),
]


@pytest.mark.parametrize(("z", "temperature"), CASES)
def test_boltzmann_matches_reference(z, temperature):
    p = ibsr.boltzmann(z, temperature)
    assert isinstance(p, np.ndarray)
    assert p.dtype == np.float64
    assert p.shape == (len(z),)
    assert np.isfinite(p).all()
    assert p.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(p, reference_boltzmann(z, temperature), rtol=1e-12, atol=1e-15)


def test_boltzmann_on_random_scores():
    rng = np.random.default_rng(7)
    for _ in range(200):
        z = rng.normal(scale=10.0 ** rng.integers(-3, 4), size=int(rng.integers(1, 12)))
        temperature = float(10.0 ** rng.uniform(-4, 3))
        np.testing.assert_allclose(
            ibsr.boltzmann(z, temperature), reference_boltzmann(z, temperature), rtol=1e-10
        )


def test_boltzmann_greedy_splits_ties_evenly():
    np.testing.assert_array_equal(
        ibsr.boltzmann([2.0, 1.0, 2.0, 2.0], 0.0), [1 / 3, 0, 1 / 3, 1 / 3]
    )


@pytest.mark.parametrize("temperature", [-1.0, -1e-300, math.nan, math.inf, -math.inf])
def test_boltzmann_rejects_bad_temperature(temperature):
    with pytest.raises(ibsr.InvalidParameterError, match="temperature"):
        ibsr.boltzmann([1.0, 2.0], temperature)


def test_boltzmann_rejects_bad_scores():
    with pytest.raises(ibsr.InvalidParameterError, match="`z`"):
        ibsr.boltzmann([1.0, math.nan], 1.0)
    with pytest.raises(ibsr.InvalidParameterError, match="`z`"):
        ibsr.boltzmann([1.0, math.inf], 1.0)
    with pytest.raises(ibsr.ShapeMismatchError, match="`z`"):
        ibsr.boltzmann([], 1.0)
    with pytest.raises(ibsr.ShapeMismatchError, match="`z`"):
        ibsr.boltzmann([[1.0, 2.0]], 1.0)


def brute_force_bias(sizes, q, state):
    """(1/n) sum_i mean over the states agreeing with `state` on every input but i of Q(ss, .)."""
    all_features = list(itertools.product(*(range(k) for k in reversed(sizes))))
    all_features = [tuple(reversed(f)) for f in all_features]  # first variable fastest

    def index(f):
        s, stride = 0, 1
        for x, k in zip(f, sizes, strict=True):
            s, stride = s + x * stride, stride * k
        return s

    target = next(f for f in all_features if index(f) == state)
    total = np.zeros(q.shape[1])
    for i in range(len(sizes)):
        members = [
            f for f in all_features if all(f[j] == target[j] for j in range(len(sizes)) if j != i)
        ]
        assert len(members) == sizes[i]
        total += np.mean([q[index(f)] for f in members], axis=0)
    return total / len(sizes)


@pytest.mark.parametrize("sizes", [[5], [4, 4], [3, 2, 4], [4, 4, 8, 2, 2, 2]])
def test_bias_equals_brute_force(sizes):
    rng = np.random.default_rng(len(sizes))
    space = ibsr.StateSpace(sizes)
    q = rng.normal(size=(space.n_states, 9))
    for state in rng.choice(space.n_states, size=min(12, space.n_states), replace=False):
        np.testing.assert_allclose(
            space.bias(q, int(state)), brute_force_bias(sizes, q, int(state)), rtol=1e-12
        )


def test_bias_of_a_sparse_table_by_hand():
    space = ibsr.StateSpace([2, 2])  # states: (0,0)=0, (1,0)=1, (0,1)=2, (1,1)=3
    q = np.zeros((4, 1))
    q[3, 0] = 4.0
    # state 1 = (1, 0): input 0 varies over {0, 1} -> mean 0; input 1 over {1, 3} -> mean 2.
    assert space.bias(q, 1)[0] == pytest.approx(1.0)
    assert space.bias(q, 0)[0] == 0.0
    # state 3 = (1, 1): input 0 over {2, 3} -> mean 2; input 1 over {1, 3} -> mean 2.
    assert space.bias(q, 3)[0] == pytest.approx(2.0)
    assert space.bias(q, 2)[0] == pytest.approx(1.0)


def test_bias_rejects_bad_input():
    space = ibsr.StateSpace([2, 3])
    with pytest.raises(ibsr.ShapeMismatchError, match="`q`"):
        space.bias(np.zeros((5, 2)), 0)
    with pytest.raises(ibsr.ShapeMismatchError, match="`q`"):
        space.bias(np.zeros(6), 0)
    with pytest.raises(ibsr.ShapeMismatchError, match="`q`"):
        space.bias(np.zeros((6, 0)), 0)
    with pytest.raises(ibsr.StateOutOfRangeError, match="state 6"):
        space.bias(np.zeros((6, 2)), 6)
    with pytest.raises(ibsr.StateOutOfRangeError, match="state -1"):
        space.bias(np.zeros((6, 2)), -1)
