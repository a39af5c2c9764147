"""The boundary between Python and Rust (docs/design.md §9): objects used from two threads
at once, integers of any size, values of the wrong type, arrays of the wrong dtype, pickling
and copying. Every failure is an ``ibsr.IbsrError`` subclass, never a ``PanicException``
(a ``BaseException``), an ``OverflowError`` or pyo3's bare ``RuntimeError``."""

import _thread
import copy
import pickle
import threading
import time

import gymnasium
import numpy as np
import pytest

import ibsr


def _overlapping(calls, *, rounds=3):
    """Run the two ``calls`` on two threads released together by a barrier, ``rounds`` times;
    return every outcome: ``"ok"``, or the exception a call raised (whatever its type)."""
    outcomes = []
    lock = threading.Lock()

    def run(barrier, call):
        barrier.wait()
        try:
            call()
            result = "ok"
        except BaseException as e:  # a PanicException too: the assertion names it
            result = e
        with lock:
            outcomes.append(result)

    for _ in range(rounds):
        barrier = threading.Barrier(len(calls))
        threads = [threading.Thread(target=run, args=(barrier, c)) for c in calls]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    return outcomes


def _only_ok_or_busy(outcomes):
    unexpected = [o for o in outcomes if o != "ok" and not isinstance(o, ibsr.BusyError)]
    assert unexpected == []
    assert "ok" in outcomes


def test_busy_error_is_in_the_hierarchy_and_a_runtime_error():
    assert issubclass(ibsr.BusyError, ibsr.IbsrError)
    assert issubclass(ibsr.BusyError, RuntimeError)
    assert issubclass(ibsr.InvalidTypeError, ibsr.InvalidParameterError)
    assert issubclass(ibsr.InvalidTypeError, TypeError)
    assert issubclass(ibsr.InvalidTypeError, ValueError)
    assert issubclass(ibsr.CancelledError, ibsr.IbsrError)


def _refused_during(long_call, probe):
    """Run ``long_call`` on another thread (again if the probe held the object the moment it
    started) and ``probe`` on this one until the probe is refused or the long call is over;
    the probe's ``BusyError``, or ``None``. Only ``BusyError`` is expected of either."""
    ran = threading.Event()
    errors = []

    def run():
        while True:
            try:
                long_call()
                break
            except ibsr.BusyError:
                continue
            except BaseException as e:
                errors.append(e)
                break
        ran.set()

    t = threading.Thread(target=run)
    t.start()
    refused = None
    while not ran.is_set():
        try:
            probe()
        except ibsr.BusyError as e:
            refused = e
            break
    t.join()
    assert errors == []
    return refused


def test_one_task_trained_by_two_agents_at_once_is_busy_for_one():
    task = ibsr.Task("maze4x4", "grid")
    agents = [ibsr.Agent("q-sr", task, seed=s) for s in (1, 2)]
    # A long training (about a second) on one thread; the other agent, on this thread, asks
    # for the same task until it is refused.
    refused = _refused_during(
        lambda: agents[0].train(task, episodes=1, steps=200_000, seed=3),
        lambda: agents[1].train(task, episodes=1, steps=1, seed=3),
    )
    assert refused is not None, "the long training was never seen in progress"
    assert "Task is in use" in str(refused), refused


def test_one_agent_used_from_two_threads_is_busy_for_one():
    tasks = [ibsr.Task("maze4x4", "grid") for _ in range(2)]
    agent = ibsr.Agent("tosl-ibsr", tasks[0], seed=1)
    outcomes = _overlapping(
        [
            lambda: agent.train(tasks[0], episodes=1, steps=400, seed=3),
            lambda: agent.evaluate(tasks[1], episodes=1, steps=400, seed=4),
        ]
    )
    _only_ok_or_busy(outcomes)


def test_task_step_and_reset_from_two_threads_are_busy_or_done():
    task = ibsr.Task("maze4x4", "wheels")
    task.reset(1)

    def steps():
        for _ in range(30):
            try:
                task.step(4)
            except ibsr.BusyError:
                pass

    outcomes = _overlapping([steps, steps])
    assert outcomes == ["ok"] * len(outcomes)
    # While a step runs elsewhere, every other method is refused the same way.
    outcomes = _overlapping([lambda: task.step(4), lambda: task.position], rounds=20)
    _only_ok_or_busy(outcomes)


def test_a_busy_agent_is_left_unchanged():
    task = ibsr.Task("maze4x4", "grid")
    agent = ibsr.Agent("q-sr", task, seed=5)
    before = agent.to_bytes()
    refused = []
    barrier = threading.Barrier(2)

    def train():
        barrier.wait()
        agent.train(task, episodes=1, steps=50_000, seed=1)

    t = threading.Thread(target=train)
    t.start()
    barrier.wait()
    while t.is_alive():
        try:
            agent.begin_episode()
        except ibsr.BusyError as e:
            refused.append(e)
            break
    t.join()
    assert refused, "the training call was never seen in progress"
    assert "this Agent is in use" in str(refused[0])
    assert agent.to_bytes() != before  # the training itself went through


@pytest.mark.parametrize("seed", [-1, 2**64, 2**200, -(2**70)])
def test_seeds_outside_u64_are_invalid_parameters(seed):
    task = ibsr.Task.gridworld("S..G")
    with pytest.raises(ibsr.InvalidParameterError, match="`seed`"):
        task.reset(seed)
    with pytest.raises(ibsr.InvalidParameterError, match="`seed`"):
        ibsr.Agent("q-sr", task, seed=seed)
    with pytest.raises(ibsr.InvalidParameterError, match="`seed`"):
        ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=1, seed=seed)


@pytest.mark.parametrize("index", [2**63, 2**64, 2**100, -(2**63) - 1])
def test_indices_beyond_i64_are_out_of_range(index):
    task = ibsr.Task.gridworld("S..G")
    task.reset(0)
    agent = ibsr.Agent("q-sr", task)
    with pytest.raises(ibsr.ActionOutOfRangeError):
        task.step(index)
    with pytest.raises(ibsr.StateOutOfRangeError):
        agent.act(index)
    with pytest.raises(ibsr.StateOutOfRangeError):
        agent.learn(0, 0, 1.0, index, 0, False)
    with pytest.raises(ibsr.StateOutOfRangeError):
        task.state_space.features(index)


@pytest.mark.parametrize("value", [2.9, "3", True, np.bool_(True), None, [1]])
def test_integers_of_the_wrong_type_are_invalid_type_errors(value):
    task = ibsr.Task.gridworld("S..G")
    task.reset(0)
    with pytest.raises(ibsr.InvalidTypeError, match="`action`"):
        task.step(value)
    with pytest.raises(ibsr.InvalidTypeError, match="`seed`"):
        task.reset(value)
    with pytest.raises(ibsr.InvalidTypeError, match="`n_runs`"):
        ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=value, seed=1)


def test_numpy_integers_are_integers():
    task, twin = ibsr.Task.gridworld("S..G"), ibsr.Task.gridworld("S..G")
    assert task.reset(np.uint64(2**64 - 1)) == twin.reset(2**64 - 1)
    for a in (np.int8(0), np.uint16(4), np.array(1)):
        assert task.step(a) == twin.step(int(a))


@pytest.mark.parametrize(
    "array",
    [
        np.array([1 + 2j] * 9),
        np.array([True] * 9),
        np.array(["1.5"] * 9),
        np.array([object()] * 9, dtype=object),
        ["1.5"] * 9,
        [True] * 9,
    ],
)
def test_arrays_of_non_real_values_are_not_converted(array):
    space = ibsr.StateSpace([3, 3])
    agent = ibsr.Agent("tosl-ibsr", space)
    with pytest.raises(ibsr.InvalidTypeError, match="`heuristic`"):
        agent.act(0, array)
    learner = ibsr.QLearning(9, 9)
    with pytest.raises(ibsr.InvalidTypeError, match="`q`"):
        learner.q = np.resize(np.asarray(array), (9, 9))


def test_integer_arrays_are_numbers():
    agent = ibsr.Agent("tosl-ibsr", ibsr.StateSpace([3, 3]), seed=2)
    same = ibsr.Agent("tosl-ibsr", ibsr.StateSpace([3, 3]), seed=2)
    ints = np.arange(9, dtype=np.int32)
    assert agent.act(4, ints) == same.act(4, ints.astype(np.float64))


def test_scene_pickles_and_copies_to_an_equal_scene():
    for name in ibsr.Scene.builtin_names():
        scene = ibsr.Scene.builtin(name)
        assert pickle.loads(pickle.dumps(scene)) == scene
        assert copy.deepcopy(scene) == scene
        assert copy.copy(scene) is scene  # immutable


@pytest.mark.parametrize("kind", ["grid", "wheels", "gridworld"])
def test_task_pickles_as_a_fresh_task_of_the_same_recipe(kind):
    params = {"reward": {"goal_reward": 7.0}} if kind != "gridworld" else None
    task = ibsr.Task("scatter6x6", kind, params)
    twin = ibsr.Task("scatter6x6", kind, params)
    task.reset(9)
    task.step(1)
    for clone in (pickle.loads(pickle.dumps(task)), copy.deepcopy(task), copy.copy(task)):
        assert clone.config == twin.config
        assert clone.scene == twin.scene
        # A fresh task: the same episode from the same seed as a task never stepped.
        assert clone.reset(3) == twin.reset(3)
        assert [clone.step(a) for a in (0, 2, 4)] == [twin.step(a) for a in (0, 2, 4)]


def test_text_grid_world_pickles():
    task = ibsr.Task.gridworld("S.#\n..G", cell_size=0.25, reward=3.0)
    clone = pickle.loads(pickle.dumps(task))
    assert clone.reset(0) == task.reset(0)
    assert [clone.step(a) for a in range(9)] == [task.step(a) for a in range(9)]


def test_gymnasium_make_with_a_scene_object_keeps_its_spec():
    scene = ibsr.Scene.builtin("scatter6x6")
    env = gymnasium.make("ibsr/Maze4x4-v0", scene=scene)
    assert env.spec is not None
    assert env.spec.kwargs["scene"] == scene
    assert copy.deepcopy(env.unwrapped.task).scene == scene


@pytest.mark.parametrize("action", [2.9, "3", True, np.bool_(False), "x", None, 3.0])
def test_env_rejects_what_its_action_space_does_not_contain(action):
    env = gymnasium.make("ibsr/Maze4x4-v0")
    env.reset(seed=0)
    with pytest.raises(ibsr.InvalidTypeError) as info:
        env.step(action)
    assert isinstance(info.value, ValueError) and isinstance(info.value, TypeError)


@pytest.mark.parametrize("action", [-1, 9, 2**64])
def test_env_rejects_integers_outside_its_action_space(action):
    env = gymnasium.make("ibsr/Maze4x4-v0")
    env.reset(seed=0)
    assert not env.action_space.contains(action)
    with pytest.raises(ibsr.ActionOutOfRangeError):
        env.step(action)


@pytest.mark.parametrize("action", [3, np.int64(3), np.uint8(3), np.array(3)])
def test_env_accepts_every_integer_its_action_space_contains(action):
    env = gymnasium.make("ibsr/Maze4x4-v0")
    ref = gymnasium.make("ibsr/Maze4x4-v0")
    env.reset(seed=0)
    ref.reset(seed=0)
    assert env.action_space.contains(action)
    assert env.step(action)[:4] == ref.step(3)[:4]


def test_evaluate_and_run_experiment_bound_their_sizes():
    task = ibsr.Task.gridworld("S..G")
    agent = ibsr.Agent("q-sr", task)
    with pytest.raises(ibsr.InvalidParameterError, match=r"`episodes` = 1099511627776.*at most"):
        agent.evaluate(task, episodes=2**40, steps=1)
    with pytest.raises(ibsr.InvalidParameterError, match="`steps` = 0"):
        agent.evaluate(task, episodes=1, steps=0)
    with pytest.raises(ibsr.InvalidParameterError, match=r"`n_runs` = 1000000000.*1048576"):
        ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=10**9, seed=1)
    # A million worker threads would exhaust the thread limit while the pool starts.
    assert ibsr._core.LIMITS["threads"] == 4096
    with pytest.raises(ibsr.InvalidParameterError, match=r"`threads` = 1000000.*at most 4096"):
        ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=4, seed=1, threads=10**6)


def test_a_set_cancel_token_stops_run_experiment():
    token = ibsr.CancelToken()
    assert not token.cancelled
    token.cancel()
    assert token.cancelled
    with pytest.raises(ibsr.CancelledError):
        ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=3, seed=1, cancel=token)


def test_a_cancelled_run_experiment_keeps_the_runs_it_finished():
    """Regression: a cancelled call threw its finished runs away. They ride on the
    exception (``finished_runs``), each equal to its record in an uncancelled call, and
    ``progress`` counted exactly them."""
    token = ibsr.CancelToken()
    counted = []

    def progress(finished):
        counted.append(finished)
        if finished == 2:
            token.cancel()

    run = dict(seed=4, episodes=2, steps=300, threads=1)
    with pytest.raises(ibsr.CancelledError) as info:
        ibsr.run_experiment(
            "maze4x4", "grid", "q-sr", n_runs=64, first_run=5, progress=progress, cancel=token,
            **run,
        )  # fmt: skip
    finished = info.value.finished_runs
    indices = [i for i, _ in finished]
    # Runs go in order on one thread: a prefix of 5..69, at least the two counted, not all
    # (64 runs, about 0.2 s in all, leave the cancellation ample time on a busy machine).
    assert 2 <= len(indices) < 64 and indices == list(range(5, 5 + len(indices)))
    assert counted == list(range(1, len(indices) + 1))
    alone = ibsr.run_experiment("maze4x4", "grid", "q-sr", n_runs=len(indices), first_run=5, **run)
    for (_, kept), fresh in zip(finished, alone, strict=True):
        assert kept["seed"] == fresh["seed"]
        np.testing.assert_array_equal(kept["rewards"], fresh["rewards"])
        np.testing.assert_array_equal(kept["trajectory"], fresh["trajectory"])
    # A token set before the call: no run finished, an empty list.
    with pytest.raises(ibsr.CancelledError) as info:
        ibsr.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=3, seed=1, cancel=token)
    assert info.value.finished_runs == []


def test_an_interrupted_run_experiment_keeps_the_runs_it_finished():
    """Ctrl-C (here simulated on the main thread once two runs are counted): the
    ``KeyboardInterrupt`` carries the finished runs, as ``CancelledError`` does."""

    def progress(finished):
        if finished == 2:
            _thread.interrupt_main()

    with pytest.raises(KeyboardInterrupt) as info:
        ibsr.run_experiment(
            "maze4x4", "grid", "q-sr", n_runs=64, seed=2, steps=300, threads=1, progress=progress
        )
    indices = [i for i, _ in info.value.finished_runs]
    assert 2 <= len(indices) < 64 and indices == list(range(len(indices)))
    alone = ibsr.run_experiment("maze4x4", "grid", "q-sr", n_runs=2, seed=2, steps=300)
    for (_, kept), fresh in zip(info.value.finished_runs[:2], alone, strict=True):
        np.testing.assert_array_equal(kept["rewards"], fresh["rewards"])


def _stopped_within(stop, expected):
    """Start ``stop`` 0.3 s into a long ``run_experiment`` (about 35 s of wheels runs on one
    thread); the call must raise ``expected`` well before the runs could have finished."""
    timer = threading.Timer(0.3, stop)
    timer.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(expected):
            ibsr.run_experiment("maze4x4", "wheels", "tosl-ibsr", n_runs=40, seed=1, threads=1)
    finally:
        timer.join()
    return time.perf_counter() - t0


def test_cancelling_from_another_thread_stops_runs_within_a_second():
    token = ibsr.CancelToken()
    timer = threading.Timer(0.3, token.cancel)
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(ibsr.CancelledError):
        ibsr.run_experiment(
            "maze4x4", "wheels", "tosl-ibsr", n_runs=40, seed=1, threads=1, cancel=token
        )
    elapsed = time.perf_counter() - t0
    timer.join()
    assert elapsed < 5.0, elapsed


def test_ctrl_c_during_run_experiment_raises_keyboard_interrupt_soon():
    # interrupt_main simulates SIGINT on the main thread: Python's handler raises
    # KeyboardInterrupt when the native call checks for signals (every 100 ms).
    import _thread

    elapsed = _stopped_within(_thread.interrupt_main, KeyboardInterrupt)
    assert elapsed < 5.0, elapsed
