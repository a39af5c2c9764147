"""A hostile-argument campaign over the public Python API (docs/design.md §9): hypothesis
draws NaN, infinities, huge and negative integers, strings (lone surrogates included),
bytes, bools, None, NumPy scalars, dicts, paths, callables and arrays of every dtype and
shape for every argument of the constructors, ``Task.*``, ``Scene.*``, ``Agent.*``, the
learners, the state space, ``boltzmann``, the native ``VecTask``, the single and vector
Gymnasium envs, ``run_experiment`` and the experiment settings (3,250 examples).
Every argument of ibsr's own is drawn from every type, its own among them (Gymnasium's
``reset(seed=)`` only from its own): whatever it draws, a call either succeeds or raises an
``ibsr.IbsrError`` subclass (which one, for each kind of argument, is
``test_api_argument_types.py``'s business), never a ``PanicException``, an ``OverflowError``, a bare
``TypeError``, ``ValueError``, ``RuntimeError`` or ``UnicodeEncodeError``, and never an
abort. Derandomised, so a failure reproduces; about 25 s.
"""

import dataclasses
import os
import pathlib

import gymnasium
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ibsr
from ibsr.experiment import ReproduceArgs
from ibsr.experiment.settings import resolve, validate

FUZZ = settings(
    max_examples=250,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

EDGES = [-(2**200), -(2**64), -(2**63) - 1, -1, 0, 1, 2, 8, 2**31, 2**63 - 1, 2**63, 2**64]
ints = st.one_of(st.integers(-(2**70), 2**70), st.sampled_from(EDGES))
floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 5e-324, 3.5e38, -0.0]),
)
dtypes = st.sampled_from(
    [np.float64, np.float32, np.int64, np.uint8, np.bool_, np.complex128, np.str_, object]
)


@st.composite
def arrays(draw):
    shape = draw(st.lists(st.integers(0, 10), min_size=0, max_size=3))
    dtype = draw(dtypes)
    values = draw(st.lists(floats, min_size=1, max_size=4))
    flat = np.resize(np.array(values, dtype=np.float64), int(np.prod(shape, dtype=np.int64)))
    if dtype is object:
        return flat.astype(object).reshape(shape)
    with np.errstate(all="ignore"):
        return flat.astype(dtype).reshape(shape)


numpy_scalars = st.one_of(
    st.builds(np.float32, st.floats(width=32)),
    st.builds(np.float64, floats),
    st.builds(np.int64, st.integers(-(2**63), 2**63 - 1)),
    st.builds(np.uint8, st.integers(0, 255)),
    st.builds(np.bool_, st.booleans()),
    st.builds(np.complex128, floats),
)
others = st.sampled_from(
    [b"abc", bytearray(b"x"), {"a": 1}, {}, 1 + 2j, object(), pathlib.Path("x"), "\ud800", len]
)
anything = st.one_of(
    ints,
    floats,
    st.text(max_size=6),
    st.booleans(),
    st.none(),
    st.lists(ints, max_size=4),
    arrays(),
    numpy_scalars,
    others,
)


def of(own):
    """An argument's own values (so that valid calls are drawn too), or anything else."""
    return st.one_of(own, anything)


# (state, action, reward, next_state, next_action, terminal) of a learning step.
transitions = st.tuples(anything, anything, of(floats), anything, anything, of(st.booleans()))
# Counts a valid draw keeps small (a valid large one would just run for long).
sizes = st.one_of(st.sampled_from([-1, 0, 1, 2, 3, 2**30, 2**63, 2**64, 10**12]), anything)


def _only_ibsr_errors(call, *args, **kwargs):
    try:
        call(*args, **kwargs)
    except ibsr.IbsrError:
        pass


TASK = ibsr.Task.gridworld("S...\n.#..\n...G")
SPACE = ibsr.StateSpace([3, 4])


@FUZZ
@given(seed=anything, action=anything)
def test_task_reset_and_step(seed, action):
    _only_ibsr_errors(TASK.reset, seed)
    _only_ibsr_errors(TASK.step, action)


@FUZZ
@given(
    name=st.one_of(st.sampled_from(ibsr.Agent.presets()), st.text(max_size=8)),
    seed=anything,
    n_actions=st.one_of(st.none(), sizes),
    key=st.sampled_from(["alpha", "gamma", "lam", "epsilon", "heuristic_weight", "nope"]),
    value=st.one_of(floats, ints, st.text(max_size=4), st.none(), st.lists(floats, max_size=2)),
)
def test_agent_construction(name, seed, n_actions, key, value):
    _only_ibsr_errors(ibsr.Agent, name, SPACE, n_actions=n_actions, seed=seed, **{key: value})
    _only_ibsr_errors(ibsr.Agent, value, SPACE)
    _only_ibsr_errors(ibsr.Agent, "q-sr", value)
    _only_ibsr_errors(ibsr.Agent.preset_config, value)


@FUZZ
@given(
    state=anything,
    heuristic=st.one_of(st.none(), anything),
    transition=transitions,
)
def test_agent_act_and_learn(state, heuristic, transition):
    for preset in ("q-sr", "tosl-ibsr"):
        agent = ibsr.Agent(preset, SPACE, seed=1)
        _only_ibsr_errors(agent.act, state, heuristic)
        _only_ibsr_errors(agent.learn, *transition)
        _only_ibsr_errors(agent.bias, state)


@FUZZ
@given(
    episodes=sizes,
    steps=sizes,
    seed=anything,
    goal_mode=of(st.sampled_from(["latch", "restart", "continue"])),
    latch_steps=sizes,
    policy=of(st.sampled_from(["agent", "greedy"])),
    flags=st.tuples(of(st.booleans()), of(st.booleans())),
    env=of(st.just(TASK)),
    data=of(st.binary(max_size=8)),
)
def test_agent_train_and_evaluate(
    episodes, steps, seed, goal_mode, latch_steps, policy, flags, env, data
):
    agent = ibsr.Agent("tosl-ibsr", TASK, seed=2)
    record_trajectory, measure_time = flags
    _only_ibsr_errors(
        agent.train,
        env,
        episodes,
        steps,
        seed,
        goal_mode,
        latch_steps=latch_steps,
        record_trajectory=record_trajectory,
        measure_time=measure_time,
    )
    _only_ibsr_errors(agent.evaluate, env, episodes, steps, seed, policy=policy)
    _only_ibsr_errors(ibsr.Agent.from_bytes, data)
    _only_ibsr_errors(ibsr.Agent.load, data)


@FUZZ
@given(
    n_states=sizes,
    n_actions=sizes,
    alpha=of(floats),
    gamma=of(floats),
    lam=of(floats),
    q0=st.one_of(st.none(), arrays()),
    transition=transitions,
    q=arrays(),
    trace_mode=of(st.sampled_from(["exact", "truncated"])),
    min_trace=of(floats),
)
def test_learners(n_states, n_actions, alpha, gamma, lam, q0, transition, q, trace_mode, min_trace):
    for make in (
        lambda: ibsr.QLearning(n_states, n_actions, alpha=alpha, gamma=gamma, q0=q0),
        lambda: ibsr.TrueOnlineSarsa(n_states, n_actions, alpha=alpha, gamma=gamma, lam=lam),
        lambda: ibsr.TrueOnlineSarsa(
            4, 3, lam=lam, trace_mode=trace_mode, max_states=n_states, min_trace=min_trace
        ),
    ):
        try:
            learner = make()
        except ibsr.IbsrError:
            learner = ibsr.QLearning(4, 3)
        _only_ibsr_errors(learner.update, *transition)

        def set_q(learner=learner):
            learner.q = q

        _only_ibsr_errors(set_q)


@FUZZ
@given(
    sizes_=of(st.lists(sizes, max_size=4)),
    features=of(st.lists(anything, max_size=4)),
    index=anything,
    temperature=of(floats),
)
def test_state_space(sizes_, features, index, temperature):
    _only_ibsr_errors(ibsr.StateSpace, sizes_)
    _only_ibsr_errors(SPACE.index, features)
    _only_ibsr_errors(SPACE.features, index)
    _only_ibsr_errors(ibsr.boltzmann, np.zeros(3) if index is None else index, 1.0)
    _only_ibsr_errors(ibsr.boltzmann, np.zeros(3), temperature)


SCENE = ibsr.Scene.builtin("maze4x4")
render_options = st.fixed_dictionaries(
    {},
    optional={
        "pixels_per_metre": of(st.floats(0.5, 40)),
        "margin": of(st.integers(0, 20)),
        "show_cells": of(st.booleans()),
        "show_start": of(st.booleans()),
    },
)


@FUZZ
@given(
    name=of(st.sampled_from(ibsr.Scene.builtin_names())),
    text=of(st.just(SCENE.to_toml())),
    origin=of(st.text(max_size=4)),
    kind=of(st.sampled_from(ibsr.Scene.generated_kinds())),
    size=of(st.floats(2, 8)),
    density=of(st.floats(0, 1)),
    seed=anything,
    flag=of(st.booleans()),
    options=render_options,
)
def test_scene(tmp_path, name, text, origin, kind, size, density, seed, flag, options):
    _only_ibsr_errors(ibsr.Scene.builtin, name)
    _only_ibsr_errors(ibsr.Scene.resolve, name)
    _only_ibsr_errors(ibsr.Scene.load, name)
    _only_ibsr_errors(ibsr.Scene.from_toml, text, origin)
    _only_ibsr_errors(
        ibsr.Scene.generate, kind, size, size, density, seed, cell_size=size, reserve_route=flag
    )
    _only_ibsr_errors(
        ibsr.Scene.from_ros_map,
        name,
        start=size,
        goal=size,
        goal_radius=size,
        cell_size=size,
        name=origin,
        unknown_is_occupied=flag,
    )
    _only_ibsr_errors(SCENE.render, robot=None, **options)
    # Paths only under a fresh temporary directory, otherwise values that are not paths.
    _only_ibsr_errors(SCENE.save_png, tmp_path / "scene.png", **options)
    if not isinstance(seed, str | os.PathLike):
        _only_ibsr_errors(SCENE.save_png, seed, **options)
        _only_ibsr_errors(SCENE.save, seed)


@FUZZ
@given(
    scene=of(st.sampled_from(["maze4x4", SCENE])),
    kind=of(st.sampled_from(ibsr.Task.kinds())),
    params=of(st.just({"reward": {"goal_reward": 7.0}})),
    text=of(st.just("S.\n.G")),
    cell_size=of(st.floats(0.1, 2)),
    reward=of(floats),
    options=render_options,
)
def test_task(scene, kind, params, text, cell_size, reward, options):
    _only_ibsr_errors(ibsr.Task, scene, kind, params)
    _only_ibsr_errors(ibsr.Task.gridworld, text, cell_size, reward)
    _only_ibsr_errors(GRID_TASK.render, **options)


GRID_TASK = ibsr.Task("maze4x4", "gridworld")
NATIVE_BATCH = ibsr._core.VecTask(2, "maze4x4", "gridworld")
NATIVE_BATCH.reset(np.zeros(2, dtype=np.uint64))


@FUZZ
@given(
    num_envs=of(st.integers(0, 3)),
    kind=of(st.sampled_from(ibsr.Task.kinds())),
    params=of(st.just({})),
    limit=st.one_of(st.none(), sizes),
    seeds=of(st.just(np.zeros(2, dtype=np.uint64))),
    actions=of(st.just(np.zeros(2, dtype=np.int64))),
    options=render_options,
    index=anything,
)
def test_native_vec_task(num_envs, kind, params, limit, seeds, actions, options, index):
    _only_ibsr_errors(ibsr._core.VecTask, num_envs, "maze4x4", kind, params, limit)
    _only_ibsr_errors(NATIVE_BATCH.reset, seeds)
    _only_ibsr_errors(NATIVE_BATCH.step, actions, seeds)
    _only_ibsr_errors(NATIVE_BATCH.render, index, **options)


ENV = gymnasium.make("ibsr/Maze4x4-v0", task="gridworld")


@FUZZ
@given(action=anything, seed=st.one_of(st.none(), st.integers(0, 2**32)))
def test_env_step(action, seed):
    ENV.reset(seed=seed)
    _only_ibsr_errors(ENV.step, action)


@FUZZ
@given(
    n_runs=sizes,
    episodes=sizes,
    steps=sizes,
    seed=anything,
    threads=st.one_of(st.none(), sizes),
    first_run=sizes,
    agent=of(st.sampled_from(["q-sr", "tosl-ibsr"])),
    strings=st.tuples(
        of(st.sampled_from(["maze4x4", SCENE])),
        of(st.just("gridworld")),
        of(st.sampled_from(["latch", "restart"])),
    ),
    dicts=st.tuples(of(st.none()), of(st.none())),
    record_trajectory=of(st.booleans()),
    callbacks=st.tuples(of(st.just(lambda finished: None)), of(st.builds(ibsr.CancelToken))),
)
def test_run_experiment(
    n_runs,
    episodes,
    steps,
    seed,
    threads,
    first_run,
    agent,
    strings,
    dicts,
    record_trajectory,
    callbacks,
):
    scene, task, goal_mode = strings
    agent_params, task_params = dicts
    progress, cancel = callbacks
    _only_ibsr_errors(
        ibsr.run_experiment,
        scene,
        task,
        agent,
        agent_params,
        n_runs=n_runs,
        seed=seed,
        episodes=episodes,
        steps=steps,
        threads=threads,
        first_run=first_run,
        goal_mode=goal_mode,
        task_params=task_params,
        record_trajectory=record_trajectory,
        progress=progress,
        cancel=cancel,
    )


@FUZZ
@given(
    changes=st.fixed_dictionaries(
        {},
        optional={
            name: anything
            for name in ("runs", "episodes", "steps", "bootstrap", "chunk_runs", "threads", "seed")
        },
    )
)
def test_experiment_settings(changes):
    args = dataclasses.replace(ReproduceArgs(), **changes)
    _only_ibsr_errors(lambda: validate(resolve(args)))


VEC_ENV = gymnasium.make_vec("ibsr/Maze4x4-v0", num_envs=3, vectorization_mode="vector_entry_point")


@FUZZ
@given(
    actions=st.one_of(anything, st.lists(anything, max_size=4)),
    seed=st.one_of(st.none(), st.integers(0, 2**32)),
)
def test_vector_env_step(actions, seed):
    VEC_ENV.reset(seed=seed)
    _only_ibsr_errors(VEC_ENV.step, actions)
