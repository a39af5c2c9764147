"""The exception hierarchy: one root, ValueError where the error is a bad value."""

import pytest

import ibsr

VALUE_ERRORS = [
    ibsr.InvalidParameterError,
    ibsr.StateOutOfRangeError,
    ibsr.ActionOutOfRangeError,
    ibsr.InvalidFeaturesError,
    ibsr.StateSpaceSizeError,
    ibsr.ShapeMismatchError,
    ibsr.ConfigError,
    ibsr.SceneError,
]
OTHER_ERRORS = [ibsr.EnvError, ibsr.PersistError]


@pytest.mark.parametrize("cls", VALUE_ERRORS + OTHER_ERRORS)
def test_every_error_is_an_ibsr_error(cls):
    assert issubclass(cls, ibsr.IbsrError)
    assert issubclass(cls, Exception)
    assert cls.__module__ == "ibsr"
    assert cls.__doc__


@pytest.mark.parametrize("cls", VALUE_ERRORS)
def test_bad_value_errors_are_value_errors(cls):
    assert issubclass(cls, ValueError)


@pytest.mark.parametrize("cls", OTHER_ERRORS)
def test_other_errors_are_not_value_errors(cls):
    assert not issubclass(cls, ValueError)


def test_ibsr_error_is_not_a_value_error():
    assert not issubclass(ibsr.IbsrError, ValueError)


def test_errors_are_exported():
    for cls in VALUE_ERRORS + OTHER_ERRORS + [ibsr.IbsrError]:
        assert cls.__name__ in ibsr.__all__
        assert getattr(ibsr, cls.__name__) is cls


def test_raised_error_carries_its_message():
    with pytest.raises(ibsr.IbsrError) as info:
        ibsr.StateSpace([0])
    assert "size 0" in str(info.value)
    assert type(info.value) is ibsr.StateSpaceSizeError


def test_errors_pickle_for_multiprocessing():
    import pickle

    with pytest.raises(ibsr.InvalidParameterError) as info:
        ibsr.QLearning(2, 2, alpha=3.0)
    copy = pickle.loads(pickle.dumps(info.value))
    assert type(copy) is ibsr.InvalidParameterError
    assert str(copy) == str(info.value)
