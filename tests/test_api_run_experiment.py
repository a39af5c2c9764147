"""ibsr.run_experiment: parallel seeded runs in Rust, one dict of NumPy arrays per run."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from store_helpers import RUN_TIME_KEYS

import ibsr

SMALL = {"episodes": 3, "steps": 400}


def test_records_have_the_documented_shapes():
    runs = ibsr.run_experiment("maze4x4", "gridworld", "tosl-ibsr", n_runs=3, seed=1, **SMALL)
    assert len(runs) == 3
    for run in runs:
        assert run["agent"] == "tosl-ibsr"
        assert run["rewards"].shape == run["average_reward"].shape == (3, 400)
        assert run["trajectory"].shape == (3, 401, 2)
        for key in ["reached_goal", "first_goal_step", "collisions", "path_length", "traps"]:
            assert run[key].shape == (3,), key
        assert run["reached_goal"].dtype == np.bool_
        assert run["first_goal_step"].dtype == np.int64
        for key in RUN_TIME_KEYS:
            assert isinstance(run[key], float) and run[key] >= 0.0
        assert run["cpu_total_s"] >= run["cpu_learner_s"]
        assert run["wall_total_s"] >= run["wall_learner_s"]
        assert isinstance(run["steps"], int) and 0 < run["steps"] <= 3 * 400
        steps = np.arange(1, 401)
        np.testing.assert_allclose(
            run["average_reward"], np.cumsum(run["rewards"], axis=1) / steps, atol=1e-12
        )
        # The trajectory stays inside the 4 x 4 m area and moves by at most one diagonal cell.
        assert (run["trajectory"] >= 0).all() and (run["trajectory"] <= 4).all()
        jumps = np.linalg.norm(np.diff(run["trajectory"], axis=1), axis=2)
        assert jumps.max() <= 0.5 * np.sqrt(2) + 1e-9
    assert len({run["seed"] for run in runs}) == 3


def test_results_do_not_depend_on_the_thread_count():
    one = ibsr.run_experiment(
        "scatter6x6", "gridworld", "tosl-qbiassr", n_runs=4, seed=7, threads=1
    )
    two = ibsr.run_experiment(
        "scatter6x6", "gridworld", "tosl-qbiassr", n_runs=4, seed=7, threads=2
    )
    for a, b in zip(one, two, strict=True):
        np.testing.assert_array_equal(a["rewards"], b["rewards"])
        np.testing.assert_array_equal(a["trajectory"], b["trajectory"])
    other = ibsr.run_experiment("scatter6x6", "gridworld", "tosl-qbiassr", n_runs=1, seed=8)
    assert not np.array_equal(other[0]["rewards"], one[0]["rewards"])


def test_a_run_equals_the_same_training_through_agent_train():
    # run_experiment's seeds for run i are documented to derive from (seed, i) only: the first
    # run of a batch equals the first run of a batch of one.
    batch = ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=3, seed=5, **SMALL)
    alone = ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=1, seed=5, **SMALL)
    np.testing.assert_array_equal(batch[0]["rewards"], alone[0]["rewards"])


def test_agent_params_and_progress():
    # The callback runs on the Rust worker threads (threads=None: every core), re-acquiring
    # the GIL each time: had run_experiment kept the GIL, this would deadlock, not pass.
    seen = []
    runs = ibsr.run_experiment(
        "maze4x4",
        "gridworld",
        "tosl-ibsr",
        {"heuristic_weight": 0.0, "lam": 0.0},
        n_runs=4,
        seed=2,
        progress=seen.append,
        record_trajectory=False,
        **SMALL,
    )
    assert sorted(seen) == [1, 2, 3, 4]
    assert "trajectory" not in runs[0]


def test_issue_progress_callback_releasing_the_gil_deadlocked():
    # The bindings held a mutex while calling the callback; a callback that gives up the GIL
    # (here time.sleep, in real use any I/O) let another worker take the GIL and wait on that
    # mutex for ever. Run in a subprocess so that a regression fails on the timeout, not hangs.
    code = textwrap.dedent(
        """
        import time, ibsr
        seen = []
        def slow(finished):
            time.sleep(0.02)
            seen.append(finished)
        ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=16, seed=0, episodes=1,
                            steps=20, threads=2, progress=slow)
        assert sorted(seen) == list(range(1, 17)), seen
        print("ok")
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_progress_exceptions_propagate():
    def fail(_finished):
        raise KeyError("stop")

    with pytest.raises(KeyError, match="stop"):
        ibsr.run_experiment(
            "maze4x4", "gridworld", "q-sr", n_runs=2, seed=0, steps=50, progress=fail
        )


def test_scene_from_a_file(tmp_path):
    path = tmp_path / "copy.toml"
    ibsr.Scene.builtin("maze4x4").save(path)
    from_file = ibsr.run_experiment(str(path), "gridworld", "q-sr", n_runs=1, seed=3, **SMALL)
    from_path = ibsr.run_experiment(path, "gridworld", "q-sr", n_runs=1, seed=3, **SMALL)
    from_object = ibsr.run_experiment(
        ibsr.Scene.load(path), "gridworld", "q-sr", n_runs=1, seed=3, **SMALL
    )
    builtin = ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=1, seed=3, **SMALL)
    for run in (from_file, from_path, from_object):
        np.testing.assert_array_equal(run[0]["rewards"], builtin[0]["rewards"])


@pytest.mark.parametrize(
    ("change", "error", "match"),
    [
        ({"task": "wheelz"}, ibsr.ConfigError, "wheelz"),
        ({"agent": "sarsa"}, ibsr.ConfigError, "sarsa"),
        ({"agent_params": {"alpha": 2.0}}, ibsr.InvalidParameterError, "alpha"),
        ({"agent_params": {"alhpa": 0.2}}, ibsr.ConfigError, "alhpa"),
        ({"n_runs": -1}, ibsr.InvalidParameterError, "n_runs"),
        ({"episodes": 0}, ibsr.InvalidParameterError, "episodes"),
        ({"steps": 0}, ibsr.InvalidParameterError, "steps"),
        ({"threads": -2}, ibsr.InvalidParameterError, "threads"),
        ({"goal_mode": "stop"}, ibsr.InvalidParameterError, "goal_mode"),
        ({"scene": "maze9x9"}, ibsr.SceneError, "maze9x9"),
        ({"scene": "/no/such/scene.toml"}, ibsr.SceneError, r"scene\.toml"),
    ],
)
def test_bad_arguments(change, error, match):
    kwargs = {"scene": "maze4x4", "task": "gridworld", "agent": "q-sr", "n_runs": 1, "seed": 0}
    kwargs.update(change)
    with pytest.raises(error, match=match):
        ibsr.run_experiment(**kwargs)


def test_zero_runs_is_an_empty_list():
    assert ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=0, seed=0) == []


def test_physical_tasks_run_and_report_cpu_time():
    for task in ("grid", "wheels"):
        # Two runs on two threads at once: a process-wide CPU clock would read about twice
        # the wall time and fail the bound below.
        runs = ibsr.run_experiment(
            "maze4x4", task, "tosl-ibsr", n_runs=2, seed=0, episodes=2, steps=300, threads=2
        )
        for run in runs:
            assert run["cpu_env_s"] > 0.0 and run["cpu_learner_s"] > 0.0
            assert run["cpu_total_s"] >= run["cpu_env_s"] + run["cpu_learner_s"] - 1e-9
            assert run["wall_total_s"] >= run["wall_env_s"] + run["wall_learner_s"] - 1e-9
            # One thread cannot use more CPU than the wall time that passed. The two clocks
            # come from different sources and drift apart by tens of ppm (a CI run once read
            # 36 ppm more CPU than wall time), hence 1 % and 1 ms of slack.
            assert run["cpu_total_s"] <= run["wall_total_s"] * 1.01 + 1e-3
            assert np.isfinite(run["trajectory"]).all()
