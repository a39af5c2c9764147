"""The pose sources from Python: ibsr.Task, run_experiment records, the episodes table and
the Gymnasium envs (docs/design.md §6.2)."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ibsr
from ibsr.experiment import episode_columns, episodes_rows, stack_runs

ODOMETRY = {"pose_source": "odometry", "odometry": {"alpha": [0.05, 0.05, 0.05, 0.05]}}
SMALL = {"episodes": 2, "steps": 40}


def test_task_reports_its_estimate_and_the_error_of_every_step():
    task = ibsr.Task("maze4x4", "grid", ODOMETRY)
    task.reset(3)
    assert task.estimated_pose == task.pose  # the estimate starts at the known start
    for _ in range(6):
        task.step(0)
    errors = task.localisation_errors
    assert errors.shape == (6,)
    (x, y, _), (ex, ey, _) = task.pose, task.estimated_pose
    assert errors[-1] == pytest.approx(np.hypot(ex - x, ey - y), abs=1e-12)
    truth = ibsr.Task("maze4x4", "grid")
    truth.reset(3)
    truth.step(0)
    assert truth.localisation_errors.shape == (0,)
    assert truth.estimated_pose == truth.pose
    assert truth.config["pose_source"] == "truth"


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"pose_source": "gps"}, "gps"),
        ({"odometry": {"alpha": [0.1, -1.0, 0.0, 0.0]}}, r"odometry\.alpha\[1\]"),
        ({"odometry": {"alpha": [0.1, 0.0, 1e400, 0.0]}}, r"odometry\.alpha\[2\]"),
        ({"mcl": {"particles": 0}}, r"mcl\.particles"),
        ({"mcl": {"particles": 10**9}}, r"mcl\.particles"),
        ({"mcl": {"sigma_hit": -0.1}}, r"mcl\.sigma_hit"),
        ({"mcl": {"free_space": 1.0}}, r"mcl\.free_space"),
        ({"mcl": {"free_space": float("nan")}}, r"mcl\.free_space"),
        ({"mcl": {"particle": 5}}, "particle"),
    ],
)
def test_bad_localisation_settings_are_typed_errors_naming_the_field(params, match):
    with pytest.raises(ibsr.IbsrError, match=match) as caught:
        ibsr.Task("maze4x4", "wheels", params)
    assert isinstance(caught.value, ValueError)


def test_records_carry_the_error_only_when_the_pose_is_estimated():
    truth = ibsr.run_experiment("maze4x4", "grid", "tosl-ibsr", n_runs=2, seed=1, **SMALL)
    assert all("localisation_error" not in r for r in truth)
    runs = ibsr.run_experiment(
        "maze4x4", "grid", "tosl-ibsr", n_runs=2, seed=1, task_params=ODOMETRY, **SMALL
    )
    for run in runs:
        error = run["localisation_error"]
        assert error.shape == (2,) and error.dtype == np.float64
        assert (error > 0).all() and np.isfinite(error).all()
    arrays = stack_runs(runs)
    assert arrays.localisation_error is not None
    columns = episode_columns(["scene"], traps=True, localisation_error=True)
    rows = list(episodes_rows(arrays, {"scene": "maze4x4"}))
    assert list(rows[0]) == columns
    assert rows[3]["localisation_error"] == float(runs[1]["localisation_error"][1])


def test_truth_runs_are_unchanged_by_an_explicit_truth():
    a = ibsr.run_experiment("maze4x4", "grid", "tosl-ibsr", n_runs=2, seed=4, **SMALL)
    b = ibsr.run_experiment(
        "maze4x4",
        "grid",
        "tosl-ibsr",
        n_runs=2,
        seed=4,
        task_params={"pose_source": "truth"},
        **SMALL,
    )
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x["rewards"], y["rewards"])
        np.testing.assert_array_equal(x["trajectory"], y["trajectory"])


@pytest.mark.parametrize("source", ["odometry", "mcl"])
@pytest.mark.parametrize("env_id", ["ibsr/Maze4x4-v0", "ibsr/Maze4x4Wheels-v0"])
def test_envs_take_a_pose_source_and_pass_check_env(env_id, source):
    env = gymnasium.make(env_id, pose_source=source, odometry={"alpha": [0.05] * 4})
    check_env(env.unwrapped)
    _, info = env.reset(seed=2)
    # Odometry starts at the start; MCL at the mean of particles drawn around it (sd 0.05 m and
    # 0.05 rad, 500 of them: the mean lies within about 0.01 of the start).
    assert info["estimated_pose"] == pytest.approx(info["pose"], abs=0.02)
    _, _, _, _, info = env.step(0)
    (x, y, _), (ex, ey, _) = info["pose"], info["estimated_pose"]
    assert info["localisation_error"] == pytest.approx(np.hypot(ex - x, ey - y), abs=1e-12)
    plain = gymnasium.make(env_id)
    _, info = plain.reset(seed=2)
    assert "estimated_pose" not in info
