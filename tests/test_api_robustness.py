"""Hostile arguments never crash the interpreter: every failure is an ordinary exception.

pyo3 turns a Rust panic into ``PanicException``, a ``BaseException``: catching ``Exception``
below lets any panic escape and fail the test.
"""

import itertools
import math

import numpy as np
import pytest

import ibsr

ODD_INTS = [0, 1, -1, 2**31, 2**62, -(2**62)]
ODD_SIZES = [0, 1, -1, 2**31, 2**40, 2**62, -(2**62)]
ODD_FLOATS = [0.0, -0.0, 1e-300, 1e300, -1.0, math.nan, math.inf, -math.inf]
ODD_VALUES = [None, "", "x", [], [[]], (), {}, object(), b"\x00", np.zeros((0, 0))]


def survives(call):
    """Runs `call`; any ordinary exception is fine, a BaseException (panic) is not."""
    try:
        call()
    except Exception as e:
        return type(e)
    return None


def test_learner_constructors():
    for cls in (ibsr.QLearning, ibsr.TrueOnlineSarsa):
        for n_states, n_actions in itertools.product(ODD_SIZES, ODD_SIZES):
            survives(lambda cls=cls, s=n_states, a=n_actions: cls(s, a))
        for alpha in ODD_FLOATS:
            survives(lambda cls=cls, alpha=alpha: cls(3, 2, alpha=alpha))
        for q0 in ODD_VALUES:
            survives(lambda cls=cls, q0=q0: cls(3, 2, q0=q0))


def test_learner_updates():
    for learner in (ibsr.QLearning(3, 2), ibsr.TrueOnlineSarsa(3, 2)):
        for s, a in itertools.product(ODD_INTS, ODD_INTS):
            survives(lambda s=s, a=a, learner=learner: learner.update(s, a, 0.0, s, a, False))
        for r in ODD_FLOATS:
            survives(lambda r=r, learner=learner: learner.update(0, 0, r, 1, 1, True))
        assert np.isfinite(learner.q).all()


def test_zero_sized_tables():
    for cls in (ibsr.QLearning, ibsr.TrueOnlineSarsa):
        for shape in [(0, 3), (3, 0), (0, 0)]:
            learner_or_error = survives(lambda cls=cls, shape=shape: cls(*shape))
            assert learner_or_error in (None, ibsr.StateSpaceSizeError)
    agent_error = survives(lambda: ibsr.Agent("q-sr", ibsr.StateSpace([3]), n_actions=0))
    assert agent_error is not None and issubclass(agent_error, ibsr.IbsrError)


def test_boltzmann_and_bias():
    for z in [*ODD_VALUES, [math.nan], [1e308, -1e308], list(range(1000))]:
        for t in ODD_FLOATS:
            survives(lambda z=z, t=t: ibsr.boltzmann(z, t))
    space = ibsr.StateSpace([2, 3])
    for q in [*ODD_VALUES, np.zeros((6, 1)), np.full((6, 2), math.nan)]:
        for state in ODD_INTS:
            survives(lambda q=q, state=state: space.bias(q, state))


def test_agents_and_tasks():
    task = ibsr.Task("maze4x4", "gridworld")
    for name in [*ODD_VALUES, "q-sr", "tosl-ibsr"]:
        survives(lambda name=name: ibsr.Agent(name, task))
    for key, value in itertools.product(
        ["alpha", "lambda", "trace_mode", "lrle_window", "selection", "bias_naive_max_size"],
        [*ODD_FLOATS[:6], -5, 2**70, "x", None, [1], {"truncated": {}}],
    ):
        survives(lambda key=key, value=value: ibsr.Agent("tosl-qbiassr", task, **{key: value}))
    agent = ibsr.Agent("tosl-ibsr", task)
    for state in ODD_INTS:
        for heuristic in [None, [], np.zeros(9), np.full(9, math.nan), np.full(9, 1e308)]:
            survives(lambda s=state, h=heuristic: agent.act(s, h))
    for episodes, steps in itertools.product([0, 1, -1, 2**40], [0, 1, -1, 2**40]):
        survives(lambda e=episodes, n=steps: agent.train(task, episodes=e, steps=n))
    for action in ODD_INTS:
        survives(lambda a=action: task.step(a))
    for seed in [0, 2**64 - 1]:
        task.reset(seed)
    survives(lambda: task.reset(-1))
    survives(lambda: task.reset(2**64))


def test_scenes_and_rendering(tmp_path):
    for text in ["", "width = 'x'", "[[obstacles]]", "\x00", "width = 1e309\nheight = 1"]:
        survives(lambda text=text: ibsr.Scene.from_toml(text))
    scene = ibsr.Scene.builtin("maze4x4")
    for ppm, margin in itertools.product(ODD_FLOATS, [0, -1, 2**62]):
        survives(lambda ppm=ppm, margin=margin: scene.render(pixels_per_metre=ppm, margin=margin))
    for trajectory in [*ODD_VALUES, np.full((3, 2), math.nan), np.full((2, 2), 1e300)]:
        survives(lambda t=trajectory: scene.render(trajectory=t))
    for robot in [(math.nan, math.nan), (1e300, -1e300, 1e300), (1.0, 1.0, math.inf)]:
        survives(lambda r=robot: scene.render(robot=r, sonar=np.full(16, math.nan)))
    survives(lambda: scene.save_png(tmp_path / "no" / "dir" / "x.png"))
    survives(lambda: ibsr.Agent.from_bytes(b""))
    survives(lambda: ibsr.Agent.from_bytes(bytes(range(256)) * 10))


@pytest.mark.parametrize("kind", ["grid", "wheels"])
def test_extreme_task_parameters(kind):
    params = [
        {"physics": {"dt": 1e-9}},  # would mean billions of sub-steps per step: rejected
        {"physics": {"dt": 1e9}},
        {"goal_radius": 1e300},
        {"noise": {"range_std": 1e300, "dropout": 1.0}},
        {"reward": {"goal_reward": 1e308}},
        {"heading_sectors": 2**40},
        {"sonar_bounds": [math.nan]},
        {"sonar_bounds": [0.5, 0.2]},
        {"sonar_bounds": [-1.0]},
    ]
    for p in params:
        created = survives(lambda p=p: ibsr.Task("maze4x4", kind, p))
        if created is None:
            task = ibsr.Task("maze4x4", kind, p)
            task.reset(0)
            survives(lambda task=task: task.step(0))


def test_non_finite_parameters_are_named():
    with pytest.raises(ibsr.InvalidParameterError, match=r"sonar_bounds\[0\]"):
        ibsr.Task("maze4x4", "grid", {"sonar_bounds": [math.nan]})
    with pytest.raises(ibsr.InvalidParameterError, match=r"reward\.goal_reward"):
        ibsr.Task("maze4x4", "wheels", {"reward": {"goal_reward": math.inf}})
    with pytest.raises(ibsr.InvalidParameterError, match=r"trace_mode\.truncated\.min_trace"):
        ibsr.Agent(
            "tosl-ibsr",
            ibsr.StateSpace([4]),
            trace_mode={"truncated": {"max_states": 3, "min_trace": math.nan}},
        )


def test_issue_table_of_2_pow_31_entries_exhausted_memory():
    # Core used to accept 2**31 entries and fill 16 GiB (the OOM killer ended the test run);
    # the limit is now 2**28 entries, beyond it a typed error.
    for cls in (ibsr.QLearning, ibsr.TrueOnlineSarsa):
        with pytest.raises(ibsr.StateSpaceSizeError, match="table entries"):
            cls(2**31, 1)
        with pytest.raises(ibsr.StateSpaceSizeError, match="table entries"):
            cls(2**28 + 1, 1)
    with pytest.raises(ibsr.StateSpaceSizeError):
        ibsr.StateSpace([2**14, 2**14, 2])
