"""Specular misses from Python: ``noise.specular`` in the task configuration (docs/design.md §4)."""

import numpy as np
import pytest

import ibsr


def _readings_at_range(specular: float) -> int:
    task = ibsr.Task("maze4x4", "grid", {"noise": {"specular": specular}})
    task.reset(2)
    rng = np.random.default_rng(2)
    count = 0
    for _ in range(100):
        task.step(int(rng.integers(9)))
        count += int((task.sonar() >= 1.0).sum())
    return count


def test_specular_misses_lose_echoes():
    assert _readings_at_range(1.0) > _readings_at_range(0.0)
    assert _readings_at_range(0.5) == _readings_at_range(0.5)  # seeded


@pytest.mark.parametrize("bad", [-0.5, 2.0, float("nan"), float("inf")])
def test_bad_specular_is_a_typed_error(bad):
    with pytest.raises(ibsr.InvalidParameterError, match=r"noise\.specular"):
        ibsr.Task("maze4x4", "wheels", {"noise": {"specular": bad}})
