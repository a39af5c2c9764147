"""Same seed => bit-identical results, across separate Python processes."""

import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest

PROGRAM = textwrap.dedent(
    """
    import pickle, sys
    import ibsr

    kind = sys.argv[1]
    if kind == "experiment":
        runs = ibsr.run_experiment(
            "scatter6x6", "gridworld", "tosl-ibsr", n_runs=3, seed=11, episodes=2, steps=500,
            threads=2,
        )
        out = [(r["rewards"], r["trajectory"], r["first_goal_step"]) for r in runs]
    elif kind == "agent":
        task = ibsr.Task("maze4x4", "gridworld")
        agent = ibsr.Agent("tosl-qbiassr", task, seed=4)
        run = agent.train(task, episodes=3, steps=400, seed=9)
        out = (run["rewards"], agent.q, agent.to_bytes())
    else:
        import gymnasium
        env = gymnasium.make(kind, noise={"range_std": 0.02, "dropout": 0.05})
        obs, info = env.reset(seed=21)
        env.action_space.seed(5)
        trace = [(obs, info["position"])]
        for _ in range(60):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            trace.append((obs, reward, terminated, truncated, info["pose"], info["sonar"]))
        out = trace
    sys.stdout.buffer.write(pickle.dumps(out))
    """
)


def run_in_subprocess(kind):
    done = subprocess.run(
        [sys.executable, "-c", PROGRAM, kind], capture_output=True, check=True, timeout=300
    )
    return pickle.loads(done.stdout)


def assert_identical(a, b):
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape
        assert a.tobytes() == b.tobytes()  # bit for bit, NaN-safe
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            assert_identical(x, y)
    else:
        assert a == b


@pytest.mark.parametrize(
    "kind", ["experiment", "agent", "ibsr/Scatter6x6-v0", "ibsr/Maze4x4Wheels-v0"]
)
def test_two_processes_give_identical_results(kind):
    first, second = run_in_subprocess(kind), run_in_subprocess(kind)
    assert_identical(first, second)
