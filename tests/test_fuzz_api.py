"""A hostile-argument campaign over the public Python API (docs/design.md §9): hypothesis
draws NaN, infinities, huge and negative integers, strings, bools, None and arrays of every
dtype and shape for the arguments of the constructors, ``Task.step``/``reset``, ``Agent.*``,
the learners, the state space, the single and vector Gymnasium envs, ``run_experiment`` and
the experiment settings (2,500 examples). Whatever it draws, a call either succeeds or
raises an ``ibsr.IbsrError`` subclass: never a ``PanicException``, an ``OverflowError``, a
bare ``TypeError``, ``ValueError`` or ``RuntimeError``, and never an abort. Derandomised,
so a failure reproduces; about 25 s.

Arguments pyo3 converts itself (floats such as ``reward``, strings such as ``goal_mode``,
bools such as ``terminal``) are drawn from their own type only: a value of another type
there is still pyo3's ``TypeError`` (docs/design.md §12).
"""

import dataclasses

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


anything = st.one_of(
    ints,
    floats,
    st.text(max_size=6),
    st.booleans(),
    st.none(),
    st.lists(ints, max_size=4),
    arrays(),
)
# (state, action, reward, next_state, next_action, terminal) of a learning step.
transitions = st.tuples(anything, anything, floats, anything, anything, st.booleans())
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
    goal_mode=st.one_of(st.sampled_from(["latch", "restart", "continue"]), st.text(max_size=5)),
    latch_steps=sizes,
    policy=st.one_of(st.sampled_from(["agent", "greedy"]), st.text(max_size=5)),
)
def test_agent_train_and_evaluate(episodes, steps, seed, goal_mode, latch_steps, policy):
    agent = ibsr.Agent("tosl-ibsr", TASK, seed=2)
    _only_ibsr_errors(agent.train, TASK, episodes, steps, seed, goal_mode, latch_steps=latch_steps)
    _only_ibsr_errors(agent.evaluate, TASK, episodes, steps, seed, policy=policy)


@FUZZ
@given(
    n_states=sizes,
    n_actions=sizes,
    alpha=floats,
    gamma=floats,
    lam=floats,
    q0=st.one_of(st.none(), arrays()),
    transition=transitions,
    q=arrays(),
)
def test_learners(n_states, n_actions, alpha, gamma, lam, q0, transition, q):
    for make in (
        lambda: ibsr.QLearning(n_states, n_actions, alpha=alpha, gamma=gamma, q0=q0),
        lambda: ibsr.TrueOnlineSarsa(n_states, n_actions, alpha=alpha, gamma=gamma, lam=lam),
        lambda: ibsr.TrueOnlineSarsa(4, 3, lam=lam, trace_mode="truncated", max_states=n_states),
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
@given(sizes_=st.lists(sizes, max_size=4), features=st.lists(anything, max_size=4), index=anything)
def test_state_space(sizes_, features, index):
    _only_ibsr_errors(ibsr.StateSpace, sizes_)
    _only_ibsr_errors(SPACE.index, features)
    _only_ibsr_errors(SPACE.features, index)
    _only_ibsr_errors(ibsr.boltzmann, np.zeros(3) if index is None else index, 1.0)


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
    agent=st.one_of(st.sampled_from(["q-sr", "tosl-ibsr"]), st.text(max_size=5)),
)
def test_run_experiment(n_runs, episodes, steps, seed, threads, first_run, agent):
    _only_ibsr_errors(
        ibsr.run_experiment,
        "maze4x4",
        "gridworld",
        agent,
        n_runs=n_runs,
        seed=seed,
        episodes=episodes,
        steps=steps,
        threads=threads,
        first_run=first_run,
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
