"""What each kind of argument of the native API accepts (docs/design.md §12, "argument
types"), and that anything else is an ``ibsr.InvalidTypeError`` naming the argument, what
it must be and the type given, never the value (a str argument may hold anything).

Real numbers: int, float, NumPy integer and floating scalars, ``numbers.Real``; not bool,
str, complex, None or an array. Flags: bool and NumPy's bool only. Strings: str only.
Paths: str or ``os.PathLike``. The Gymnasium envs take exactly the integers of their
action space (bools excepted).
"""

import fractions
import pathlib

import gymnasium
import numpy as np
import pytest

import ibsr

SECRET = "s3cret-content"
NOT_REAL = [True, np.bool_(False), "1.0", SECRET, None, 1 + 0j, np.array(1.0), b"1", [1.0]]
NOT_FLAG = [1, 0, np.int64(1), 1.0, "True", None, np.array(True)]
NOT_TEXT = [1, 1.5, True, None, b"latch", pathlib.Path("latch"), ["latch"]]


def _type_name(value):
    return type(value).__name__


def _float_calls():
    """(parameter name, call taking the value) for every real-number parameter."""
    scene = ibsr.Scene.builtin("maze4x4")
    task = ibsr.Task("maze4x4", "gridworld")
    batch = ibsr._core.VecTask(1, "maze4x4", "gridworld")
    return [
        ("alpha", lambda v: ibsr.QLearning(2, 2, alpha=v)),
        ("gamma", lambda v: ibsr.QLearning(2, 2, gamma=v)),
        ("lam", lambda v: ibsr.TrueOnlineSarsa(2, 2, lam=v)),
        ("min_trace", lambda v: ibsr.TrueOnlineSarsa(2, 2, min_trace=v)),
        ("reward", lambda v: ibsr.QLearning(2, 2).update(0, 0, v, 1, 0, False)),
        ("reward", lambda v: ibsr.TrueOnlineSarsa(2, 2).update(0, 0, v, 1, 0, False)),
        ("reward", lambda v: ibsr.Agent("q-sr", ibsr.StateSpace([2])).learn(0, 0, v, 1, 0, False)),
        ("temperature", lambda v: ibsr.boltzmann([0.0, 1.0], v)),
        ("cell_size", lambda v: ibsr.Task.gridworld("S.G", cell_size=v)),
        ("reward", lambda v: ibsr.Task.gridworld("S.G", reward=v)),
        ("pixels_per_metre", lambda v: scene.render(pixels_per_metre=v)),
        ("pixels_per_metre", lambda v: task.render(pixels_per_metre=v)),
        ("pixels_per_metre", lambda v: batch.render(0, pixels_per_metre=v)),
        ("width", lambda v: ibsr.Scene.generate("maze", v, 4.0, 0.5)),
        ("height", lambda v: ibsr.Scene.generate("maze", 4.0, v, 0.5)),
        ("density", lambda v: ibsr.Scene.generate("maze", 4.0, 4.0, v)),
        ("cell_size", lambda v: ibsr.Scene.generate("maze", 4.0, 4.0, 0.5, cell_size=v)),
        (
            "goal_radius",
            lambda v: ibsr.Scene.from_ros_map(
                "none.yaml", start=(1, 1), goal=(2, 2), goal_radius=v
            ),
        ),
        (
            "cell_size",
            lambda v: ibsr.Scene.from_ros_map("none.yaml", start=(1, 1), goal=(2, 2), cell_size=v),
        ),
    ]


def _flag_calls():
    scene = ibsr.Scene.builtin("maze4x4")
    task = ibsr.Task.gridworld("S.G")
    return [
        ("terminal", lambda v: ibsr.QLearning(2, 2).update(0, 0, 1.0, 1, 0, v)),
        ("terminal", lambda v: ibsr.Agent("q-sr", ibsr.StateSpace([2])).learn(0, 0, 1.0, 1, 0, v)),
        (
            "record_trajectory",
            lambda v: ibsr.Agent("q-sr", task).train(task, 1, 2, record_trajectory=v),
        ),
        ("measure_time", lambda v: ibsr.Agent("q-sr", task).train(task, 1, 2, measure_time=v)),
        ("show_cells", lambda v: scene.render(show_cells=v)),
        ("show_start", lambda v: scene.render(show_start=v)),
        ("reserve_route", lambda v: ibsr.Scene.generate("maze", 4.0, 4.0, 0.5, reserve_route=v)),
        (
            "record_trajectory",
            lambda v: ibsr.run_experiment(
                "maze4x4",
                "gridworld",
                "q-sr",
                n_runs=1,
                seed=0,
                episodes=1,
                steps=2,
                record_trajectory=v,
            ),
        ),
    ]


def _text_calls():
    task = ibsr.Task.gridworld("S.G")
    return [
        ("task", lambda v: ibsr.Task("maze4x4", v)),
        ("text", lambda v: ibsr.Task.gridworld(v)),
        ("name", lambda v: ibsr.Scene.builtin(v)),
        ("name", lambda v: ibsr.Agent.preset_config(v)),
        ("name_or_path", lambda v: ibsr.Scene.resolve(v)),
        ("text", lambda v: ibsr.Scene.from_toml(v)),
        ("origin", lambda v: ibsr.Scene.from_toml("x", v)),
        ("kind", lambda v: ibsr.Scene.generate(v, 4.0, 4.0, 0.5)),
        ("trace_mode", lambda v: ibsr.TrueOnlineSarsa(2, 2, trace_mode=v)),
        ("goal_mode", lambda v: ibsr.Agent("q-sr", task).train(task, 1, 2, goal_mode=v)),
        ("policy", lambda v: ibsr.Agent("q-sr", task).evaluate(task, policy=v)),
        ("task", lambda v: ibsr._core.VecTask(1, "maze4x4", v)),
        ("task", lambda v: ibsr.run_experiment("maze4x4", v, "q-sr", n_runs=1, seed=0)),
        (
            "goal_mode",
            lambda v: ibsr.run_experiment(
                "maze4x4", "gridworld", "q-sr", n_runs=1, seed=0, goal_mode=v
            ),
        ),
    ]


@pytest.mark.parametrize("value", NOT_REAL, ids=repr)
def test_a_real_number_parameter_rejects_every_other_type_by_name(value):
    for name, call in _float_calls():
        if value is None and name == "pixels_per_metre":
            call(value)  # None is this parameter's default: 100 px/m, fitted to the scene
            continue
        with pytest.raises(ibsr.InvalidTypeError) as info:
            call(value)
        message = str(info.value)
        assert f"`{name}`" in message and "expected a real number" in message, message
        assert f"got {_type_name(value)}" in message and SECRET not in message, message


@pytest.mark.parametrize(
    "value", [1, np.int64(1), np.uint8(1), np.float32(1.0), np.float64(1.0), fractions.Fraction(1)]
)
def test_every_real_number_type_gives_the_float_s_result(value):
    # Q-learning from Q = 0 on a terminal step: Q(0, 0) = alpha * reward, by hand.
    learner = ibsr.QLearning(2, 2, alpha=value, gamma=value)
    assert learner.alpha == 1.0 and learner.gamma == 1.0
    learner = ibsr.QLearning(2, 2, alpha=0.5)
    learner.update(0, 0, value, 1, 0, True)
    assert learner.q[0, 0] == 0.5
    assert list(ibsr.boltzmann([0.0, 0.0], value)) == [0.5, 0.5]


def test_a_fraction_is_converted_exactly_as_float_does():
    learner = ibsr.QLearning(2, 2, alpha=fractions.Fraction(1, 3))
    assert learner.alpha == float(fractions.Fraction(1, 3))
    assert ibsr.QLearning(2, 2, alpha=np.float32(0.1)).alpha == float(np.float32(0.1))


@pytest.mark.parametrize("value", [10**400, -(10**400)])
def test_an_integer_beyond_the_float_range_is_a_named_parameter_error(value):
    for name, call in _float_calls():
        with pytest.raises(ibsr.InvalidParameterError, match=f"`{name}`.*range of a float"):
            call(value)


@pytest.mark.parametrize("value", NOT_FLAG, ids=repr)
def test_a_flag_parameter_rejects_every_other_type_by_name(value):
    for name, call in _flag_calls():
        with pytest.raises(ibsr.InvalidTypeError) as info:
            call(value)
        message = str(info.value)
        assert f"`{name}`: expected a bool, got {_type_name(value)}" in message, message


def test_numpy_bools_are_flags():
    a, b = ibsr.QLearning(2, 2), ibsr.QLearning(2, 2)
    a.update(0, 0, 1.0, 1, 0, np.bool_(True))
    b.update(0, 0, 1.0, 1, 0, True)
    assert a.q.tolist() == b.q.tolist() == [[0.1, 0.0], [0.0, 0.0]]


@pytest.mark.parametrize("value", NOT_TEXT, ids=repr)
def test_a_str_parameter_rejects_every_other_type_by_name(value):
    for name, call in _text_calls():
        with pytest.raises(ibsr.InvalidTypeError) as info:
            call(value)
        message = str(info.value)
        assert f"`{name}`: expected a str, got {_type_name(value)}" in message, message


def test_a_str_that_is_not_unicode_is_a_parameter_error_not_an_encode_error():
    for name, call in _text_calls():
        with pytest.raises(ibsr.InvalidParameterError, match=f"`{name}`.*not valid Unicode"):
            call("latch\ud800")
    with pytest.raises(ibsr.InvalidParameterError, match=r"`\*\*overrides`"):
        ibsr.Agent("q-sr", ibsr.StateSpace([2]), **{"al\ud800pha": 0.1})


def test_paths_are_str_or_path_like_and_nothing_else(tmp_path):
    scene = ibsr.Scene.builtin("maze4x4")
    agent = ibsr.Agent("q-sr", ibsr.StateSpace([2]), seed=3)
    for path in (tmp_path / "a", str(tmp_path / "b")):
        scene.save(path)
        assert ibsr.Scene.load(path) == scene
        agent.save(path)
        assert ibsr.Agent.load(path).to_bytes() == agent.to_bytes()
        scene.save_png(path)
    for value in (1, None, str(tmp_path).encode(), [str(tmp_path / "c")]):
        for name, call in [
            ("path", scene.save),
            ("path", ibsr.Scene.load),
            ("path", agent.save),
            ("path", ibsr.Agent.load),
            ("path", scene.save_png),
            ("yaml_path", lambda v: ibsr.Scene.from_ros_map(v, start=(1, 1), goal=(2, 2))),
        ]:
            with pytest.raises(ibsr.InvalidTypeError, match=f"`{name}`: expected a path"):
                call(value)
    assert not (tmp_path / "c").exists()


def test_dict_callable_token_and_object_parameters_are_typed():
    task = ibsr.Task.gridworld("S.G")
    run = dict(n_runs=1, seed=0, episodes=1, steps=2)
    cases = [
        ("params", "a dict or None", lambda: ibsr.Task("maze4x4", "grid", "reward=1")),
        ("params", "a dict or None", lambda: ibsr._core.VecTask(1, "maze4x4", "grid", [1])),
        (
            "agent_params",
            "a dict",
            lambda: ibsr.run_experiment("maze4x4", "gridworld", "q-sr", 1, **run),
        ),
        (
            "task_params",
            "a dict",
            lambda: ibsr.run_experiment("maze4x4", "gridworld", "q-sr", task_params=(), **run),
        ),
        (
            "progress",
            "a callable",
            lambda: ibsr.run_experiment("maze4x4", "gridworld", "q-sr", progress=3, **run),
        ),
        (
            "cancel",
            "a CancelToken",
            lambda: ibsr.run_experiment("maze4x4", "gridworld", "q-sr", cancel=True, **run),
        ),
        ("scene", "a Scene", lambda: ibsr.Task(3.5)),
        ("env", "an ibsr environment or Task", lambda: ibsr.Agent("q-sr", task).train(3)),
        ("space_or_env", "a StateSpace", lambda: ibsr.Agent("q-sr", [3, 3])),
        ("name_or_config", "an agent name", lambda: ibsr.Agent(3, task)),
        ("data", "bytes or bytearray", lambda: ibsr.Agent.from_bytes("abc")),
        ("sizes", "a sequence of integers", lambda: ibsr.StateSpace("33")),
        ("features", "a sequence of integers", lambda: ibsr.StateSpace([3]).index(b"\x01")),
        ("sizes", "an integer", lambda: ibsr.StateSpace([3, 2.0])),
        ("seed", "an integer", lambda: ibsr.Scene.generate("maze", 4.0, 4.0, 0.5, "7")),
    ]
    for name, expected, call in cases:
        with pytest.raises(ibsr.InvalidTypeError, match=f"`{name}`: expected {expected}"):
            call()


def test_sequences_bytearrays_and_seed_ranges():
    assert (
        ibsr.StateSpace((3, np.int64(2)))
        == ibsr.StateSpace(np.array([3, 2]))
        == ibsr.StateSpace([3, 2])
    )
    assert ibsr.StateSpace([3, 2]).index(np.array([2, 1])) == 2 + 3 * 1
    agent = ibsr.Agent("tosl-ibsr", ibsr.StateSpace([2, 2]), seed=5)
    assert ibsr.Agent.from_bytes(bytearray(agent.to_bytes())).to_bytes() == agent.to_bytes()
    with pytest.raises(ibsr.InvalidParameterError, match=r"`seed` = -1"):
        ibsr.Scene.generate("maze", 4.0, 4.0, 0.5, -1)
    big = ibsr.Scene.generate("maze", 4.0, 4.0, 0.5, 2**64 - 1)
    assert big == ibsr.Scene.generate("maze", 4.0, 4.0, 0.5, np.uint64(2**64 - 1))


def test_the_native_batch_takes_only_the_arrays_the_vector_env_builds():
    batch = ibsr._core.VecTask(2, "maze4x4", "gridworld")
    seeds = np.zeros(2, dtype=np.uint64)
    for bad, got in [
        ([0, 0], "list"),
        (np.zeros(2, dtype=np.int64), "int64"),
        (np.zeros((2, 1), np.uint64), "2-D"),
    ]:
        with pytest.raises(
            ibsr.InvalidTypeError, match=f"`seeds`: expected a 1-D uint64 NumPy array, got .*{got}"
        ):
            batch.reset(bad)
    batch.reset(seeds)
    with pytest.raises(
        ibsr.InvalidTypeError, match=r"`actions`: expected a 1-D int64 NumPy array, got .*float64"
    ):
        batch.step(np.zeros(2), seeds)
    with pytest.raises(ibsr.InvalidTypeError, match="`reset_seeds`"):
        batch.step(np.zeros(2, dtype=np.int64), None)


# ---- Gymnasium envs: exactly the integers of the action space ----------------------------

ENV_KINDS = [
    ("ibsr/Maze4x4-v0", {}),
    ("ibsr/Maze4x4Wheels-v0", {}),
    ("ibsr/Maze4x4-v0", {"task": "gridworld"}),
]


def _candidates(n):
    """Action candidates: in range and out of it, of every integer type and others."""
    inside = [
        3,
        np.int8(3),
        np.int64(3),
        np.uint8(3),
        np.uint64(3),
        np.array(3),
        np.array(3, np.uint16),
    ]
    outside = [-1, n, np.int64(n), np.array(-1), 2**64]
    other = [
        3.0,
        np.float64(3.0),
        "3",
        True,
        np.bool_(True),
        None,
        [3],
        np.array([3]),
        np.array(3.0),
        3 + 0j,
    ]
    return inside, outside, other


@pytest.mark.parametrize(("env_id", "kwargs"), ENV_KINDS)
def test_each_env_kind_accepts_exactly_the_integers_of_its_action_space(env_id, kwargs):
    env = gymnasium.make(env_id, **kwargs)
    reference = gymnasium.make(env_id, **kwargs)
    n = env.action_space.n
    inside, outside, other = _candidates(n)
    for action in inside:
        # Gymnasium agrees that each is in the space, but for np.uint64, which it refuses
        # only because uint64 does not cast to int64 (docs/design.md §12).
        assert env.action_space.contains(action) or action.dtype == np.uint64
        env.reset(seed=4)
        reference.reset(seed=4)
        assert env.step(action)[:4] == reference.step(3)[:4], action
    for action in outside:
        assert not env.action_space.contains(action)
        env.reset(seed=4)
        with pytest.raises(ibsr.ActionOutOfRangeError):
            env.step(action)
    for action in other:
        # Not in the space (Gymnasium's Discrete takes the bool True as 1: ibsr does not).
        assert not env.action_space.contains(action) or isinstance(action, bool)
        env.reset(seed=4)
        with pytest.raises(ibsr.InvalidTypeError, match="`action`: expected an integer") as info:
            env.step(action)
        assert _type_name(action) in str(info.value)


@pytest.mark.parametrize(("env_id", "kwargs"), ENV_KINDS)
def test_each_vector_env_kind_accepts_exactly_integer_batches(env_id, kwargs):
    envs = gymnasium.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    reference = gymnasium.make_vec(
        env_id, num_envs=2, vectorization_mode="vector_entry_point", **kwargs
    )
    n = envs.single_action_space.n
    accepted = [
        [3, 1],
        (3, 1),
        np.array([3, 1]),
        np.array([3, 1], np.uint8),
        np.array([3, 1], np.uint64),
        [np.int16(3), np.int64(1)],
    ]
    for actions in accepted:
        envs.reset(seed=2)
        reference.reset(seed=2)
        got, want = envs.step(actions), reference.step(np.array([3, 1], dtype=np.int64))
        for a, b in zip(got[:4], want[:4], strict=True):
            assert np.array_equal(a, b), actions
    for actions in (
        [3.0, 1.0],
        np.array([True, False]),
        ["3", "1"],
        np.array([3, 1], dtype=object),
    ):
        assert (
            not envs.action_space.contains(np.asarray(actions)) or np.asarray(actions).dtype == bool
        )
        envs.reset(seed=2)
        with pytest.raises(ibsr.InvalidTypeError, match="`actions`"):
            envs.step(actions)
    for actions in ([n, 0], [-1, 0]):
        envs.reset(seed=2)
        with pytest.raises(ibsr.ActionOutOfRangeError):
            envs.step(actions)
