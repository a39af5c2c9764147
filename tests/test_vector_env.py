"""The native vector env: make_vec for every id, bit-identical to SyncVectorEnv, bad input."""

import threading
import time

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import batch_space

import ibsr
from ibsr.envs import ENV_IDS
from ibsr.vector import NavigationVectorEnv

IDS = [env_id for env_id, _, _ in ENV_IDS]

#: Per id, task overrides that make random actions end episodes at the goal inside a short
#: time limit (a goal disk reaching close to the start).
EPISODIC = {
    "ibsr/Maze4x4-v0": {"goal_radius": 1.5},
    "ibsr/Scatter6x6-v0": {"goal_radius": 3.5},
    "ibsr/Maze4x4Wheels-v0": {"goal_radius": 3.2, "step_duration": 0.5},
    "ibsr/Scatter6x6Wheels-v0": {"goal_radius": 6.0, "step_duration": 0.5},
}
#: Sonar noise strong enough that every episode seed shows in the observations within a few
#: steps, so that the tests below see a seed used in the wrong place (with 0.02 m and 5 %,
#: two seeds gave the same observations for dozens of steps).
NOISE = {"noise": {"range_std": 0.3, "dropout": 0.3}}
LIMIT = 40


def make_pair(env_id, num_envs):
    kwargs = {**EPISODIC[env_id], **NOISE, "max_episode_steps": LIMIT}
    native = gymnasium.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )
    sync = gymnasium.make_vec(env_id, num_envs=num_envs, vectorization_mode="sync", **kwargs)
    return native, sync


def assert_same(native_out, sync_out, where):
    """(obs, info) of a reset or (obs, rewards, terminated, truncated, info) of a step."""
    *arrays_a, info_a = native_out
    *arrays_b, info_b = sync_out
    names = ("obs", "reward", "terminated", "truncated")
    assert len(arrays_a) == len(arrays_b), where
    for name, a, b in zip(names, arrays_a, arrays_b, strict=False):
        assert a.dtype == b.dtype, (where, name, a.dtype, b.dtype)
        assert np.array_equal(a, b), (where, name, a, b)
    assert np.array_equal(info_a["heuristic"], info_b["heuristic"]), (where, "heuristic")


def seeded_pair(n):
    """Two identical wheels vector envs, truncating every 3 steps, with NOISE."""
    kwargs = {**EPISODIC["ibsr/Maze4x4Wheels-v0"], **NOISE, "max_episode_steps": 3}
    return NavigationVectorEnv(n, task="wheels", **kwargs), NavigationVectorEnv(
        n, task="wheels", **kwargs
    )


def observations(env, steps):
    """The observations of `steps` steps that all take action 8, stacked."""
    return np.stack([env.step(np.full(env.num_envs, 8))[0] for _ in range(steps)])


@pytest.mark.parametrize("env_id", IDS)
def test_bit_identical_to_sync_vector_env_through_terminations_and_truncations(env_id):
    n, steps = 3, 1000
    native, sync = make_pair(env_id, n)
    assert isinstance(native.unwrapped, NavigationVectorEnv)
    assert isinstance(sync, SyncVectorEnv)
    rng = np.random.default_rng(7)
    ends = np.zeros(2, dtype=int)
    assert_same(native.reset(seed=5), sync.reset(seed=5), "reset")
    for t in range(steps):
        actions = rng.integers(0, 9, n)
        out = native.step(actions)
        assert_same(out, sync.step(actions), f"step {t}")
        ends += [out[2].sum(), out[3].sum()]
        if t == steps // 3:
            # Seeds continue each sub-env's generator (None), or restart from a list; a reset
            # right after an episode ended replaces the pending autoreset.
            assert_same(native.reset(), sync.reset(), f"reset(None) at {t}")
        if t == 2 * steps // 3:
            assert_same(native.reset(seed=[9, None, 11]), sync.reset(seed=[9, None, 11]), t)
    terminations, truncations = ends
    assert terminations >= 10, f"only {terminations} terminations"
    assert truncations >= 10, f"only {truncations} truncations"
    native.close()
    sync.close()


def test_a_reset_right_after_an_episode_end_matches_sync():
    native, sync = make_pair("ibsr/Maze4x4Wheels-v0", 2)
    native.reset(seed=1)
    sync.reset(seed=1)
    for _ in range(LIMIT):  # the last step truncates both sub-envs
        out = native.step(np.array([1, 1]))
        sync.step(np.array([1, 1]))
    assert out[3].all()
    assert_same(native.reset(), sync.reset(), "reset after truncation")
    assert_same(native.step(np.array([8, 6])), sync.step(np.array([8, 6])), "step")


@pytest.mark.parametrize("env_id", IDS)
def test_make_vec_spaces_metadata_render_close(env_id):
    single = gymnasium.make(env_id)
    envs = gymnasium.make_vec(
        env_id, num_envs=5, vectorization_mode="vector_entry_point", render_mode="rgb_array"
    )
    assert envs.num_envs == 5
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == batch_space(single.observation_space, 5)
    assert envs.action_space == batch_space(single.action_space, 5)
    assert envs.unwrapped._tasks.max_episode_steps == 3600  # the registered time limit
    obs, info = envs.reset(seed=0)
    assert obs in envs.observation_space
    assert info["heuristic"].shape == (5, 9) and info["_heuristic"].all()
    frames = envs.render()
    single.reset(seed=0)
    single_frame = single.unwrapped.task.render()
    assert len(frames) == 5
    assert all(f.shape == single_frame.shape and f.dtype == np.uint8 for f in frames)
    assert np.array_equal(frames[0], single_frame)  # the same start, drawn the same way
    envs.close()
    assert envs.closed


def test_no_frames_without_render_mode_and_bad_render_mode():
    envs = NavigationVectorEnv(2)
    envs.reset(seed=0)
    assert envs.render() is None
    with pytest.raises(ibsr.InvalidParameterError, match="render_mode"):
        NavigationVectorEnv(2, render_mode="human")


def test_step_before_reset_raises():
    envs = NavigationVectorEnv(2)
    with pytest.raises(gymnasium.error.ResetNeeded):
        envs.step(np.zeros(2, dtype=np.int64))


@pytest.mark.parametrize(
    ("actions", "error", "match"),
    [
        (np.zeros(3, dtype=np.int64), ibsr.ShapeMismatchError, r"expected \(4,\), got \(3,\)"),
        (np.zeros((4, 1), dtype=np.int64), ibsr.ShapeMismatchError, r"got \(4, 1\)"),
        (5, ibsr.ShapeMismatchError, r"got \(\)"),
        (np.zeros(4, dtype=np.float64), ibsr.InvalidTypeError, "float64"),
        (np.zeros(4, dtype=bool), ibsr.InvalidTypeError, "bool"),
        (np.array([0, 1, -1, 0]), ibsr.ActionOutOfRangeError, r"actions\[2\] = -1"),
        (np.array([0, 9, 0, 0]), ibsr.ActionOutOfRangeError, r"actions\[1\] = 9 .* 9 actions"),
        (np.array([0, 0, 0, 2**64 - 1], dtype=np.uint64), ibsr.ActionOutOfRangeError, "0..9"),
        (["a", "b", "c", "d"], ibsr.InvalidTypeError, "dtype"),
    ],
)
def test_bad_actions_are_named_errors_and_nothing_is_half_stepped(actions, error, match):
    probe, clean = seeded_pair(4)  # seeds show in the observations: see NOISE
    probe.reset(seed=2)
    clean.reset(seed=2)
    good = np.array([8, 8, 5, 7])
    for _ in range(3):  # the third step truncates: the next one has resets pending
        probe.step(good)
        clean.step(good)
    with pytest.raises(error, match=match) as caught:
        probe.step(actions)
    assert isinstance(caught.value, ibsr.IbsrError)
    # The rejected batch changed nothing: no sub-env moved, no episode seed was drawn.
    for t in range(12):
        a = probe.step(good)
        b = clean.step(good)
        for x, y in zip(a[:4], b[:4], strict=True):
            assert np.array_equal(x, y), t
        assert np.array_equal(a[4]["heuristic"], b[4]["heuristic"])


@pytest.mark.parametrize("num_envs", [0, -1, 16_385, 10**12])
def test_num_envs_out_of_range_is_rejected_before_anything_is_built(num_envs):
    start = time.perf_counter()
    with pytest.raises(ibsr.InvalidParameterError, match="num_envs"):
        gymnasium.make_vec(
            "ibsr/Maze4x4Wheels-v0", num_envs=num_envs, vectorization_mode="vector_entry_point"
        )
    assert time.perf_counter() - start < 1.0


@pytest.mark.parametrize("num_envs", [True, 2.0, "2"])
def test_num_envs_must_be_an_integer(num_envs):
    with pytest.raises(ibsr.InvalidParameterError, match="num_envs"):
        NavigationVectorEnv(num_envs)


def test_bad_task_arguments_are_the_single_envs_errors():
    with pytest.raises(ibsr.ConfigError):
        NavigationVectorEnv(2, task="wheels", no_such_field=1)
    with pytest.raises(ibsr.ConfigError):
        NavigationVectorEnv(2, task="flying")
    with pytest.raises(ibsr.InvalidParameterError, match="max_episode_steps"):
        NavigationVectorEnv(2, max_episode_steps=0)
    with pytest.raises(ibsr.ShapeMismatchError, match="seed"):
        NavigationVectorEnv(2).reset(seed=[1, 2, 3])


@pytest.mark.parametrize("actions", [[8, 0, 3], (8, 0, 3), np.array([8, 0, 3], dtype=np.int32)])
def test_any_integer_array_like_is_a_batch_of_actions(actions):
    envs = NavigationVectorEnv(3, task="wheels", step_duration=0.05)
    reference = NavigationVectorEnv(3, task="wheels", step_duration=0.05)
    envs.reset(seed=4)
    reference.reset(seed=4)
    got = envs.step(actions)
    expected = reference.step(np.array([8, 0, 3], dtype=np.int64))
    for a, b in zip(got[:4], expected[:4], strict=True):
        assert np.array_equal(a, b)


def test_arrays_are_fresh_each_step():
    envs = NavigationVectorEnv(2, task="wheels", step_duration=0.05)
    obs0, _ = envs.reset(seed=0)
    out1 = envs.step(np.array([8, 8]))
    out2 = envs.step(np.array([8, 8]))
    assert all(a is not b for a, b in zip(out1[:4], out2[:4], strict=True))
    assert out1[0] is not obs0 and out1[4]["heuristic"] is not out2[4]["heuristic"]


def test_gridworld_task_batches_too():
    envs = NavigationVectorEnv(3, task="gridworld", max_episode_steps=5)
    single = ibsr.Task("maze4x4", "gridworld")
    obs, info = envs.reset(seed=0)
    start = single.reset(0)
    assert (obs == start).all()
    assert np.array_equal(info["heuristic"][1], single.heuristic())
    obs, reward, term, trunc, _ = envs.step(np.array([0, 2, 4]))
    for i, a in enumerate([0, 2, 4]):
        lone = ibsr.Task("maze4x4", "gridworld")
        lone.reset(0)
        s, r, te, tr, _ = lone.step(a)
        assert (obs[i], reward[i], term[i], trunc[i]) == (s, r, te, tr)


def test_module_docstring_example_runs():
    import doctest

    import ibsr.vector

    result = doctest.testmod(ibsr.vector)
    assert result.attempted > 0 and result.failed == 0


def test_seeds_as_any_sequence_or_numpy_integer_match_sync():
    native, sync = make_pair("ibsr/Maze4x4Wheels-v0", 2)
    # Seeded first: a None entry continues the sub-env's generator, which a first reset
    # would seed from the OS's entropy.
    assert_same(native.reset(seed=1), sync.reset(seed=1), "int")
    assert_same(native.reset(seed=(3, None)), sync.reset(seed=(3, None)), "tuple")
    assert_same(native.reset(seed=np.int64(8)), sync.reset(seed=8), "numpy integer")
    for t in range(5):
        assert_same(native.step(np.array([8, 2])), sync.step(np.array([8, 2])), t)


def test_threads_sharing_one_env_take_turns_and_leave_it_consistent():
    # The batch step releases the GIL. Two threads stepping (and one rendering) one env must
    # neither fail nor desynchronise its seeding bookkeeping: with the same actions from
    # both threads, 2 x 150 steps in any interleaving are 300 steps taken one at a time.
    n, steps = 64, 150
    kwargs = {"task": "wheels", "step_duration": 0.05, "max_episode_steps": 3, **NOISE}
    shared = NavigationVectorEnv(n, render_mode="rgb_array", **kwargs)
    alone = NavigationVectorEnv(n, **kwargs)
    shared.reset(seed=3)
    alone.reset(seed=3)
    actions = np.full(n, 8)
    errors = []
    start = threading.Barrier(3)

    def stepper():
        start.wait()
        try:
            for _ in range(steps):
                shared.step(actions)
        except Exception as e:  # reported below
            errors.append(e)

    def renderer():
        start.wait()
        try:
            for _ in range(3):
                assert len(shared.render()) == n
        except Exception as e:  # reported below
            errors.append(e)

    threads = [threading.Thread(target=f) for f in (stepper, stepper, renderer)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    for _ in range(2 * steps):
        alone.step(actions)
    for t in range(2 * LIMIT):  # through several autoresets, whose seeds were drawn above
        a, b = shared.step(actions), alone.step(actions)
        for x, y in zip(a[:4], b[:4], strict=True):
            assert np.array_equal(x, y), t


def test_loud_noise_makes_episode_seeds_observable():
    # What the seeding tests below rely on: a different seed shows within 12 steps.
    a, b = seeded_pair(8)
    a.reset(seed=2)
    b.reset(seed=3)
    assert not np.array_equal(observations(a, 12), observations(b, 12))


@pytest.mark.parametrize("bad", [[0, 1, 2, 3, 4, 5, 6, -1], [*range(7), "x"], [*range(7), 2.5]])
def test_a_rejected_seed_list_changes_no_sub_envs_seeding(bad):
    probe, clean = seeded_pair(8)
    probe.reset(seed=20)
    clean.reset(seed=20)
    # The third step truncates: autoresets, with seeds already drawn, are pending.
    assert np.array_equal(observations(probe, 3), observations(clean, 3))
    with pytest.raises(gymnasium.error.Error, match=r"[Ss]eed"):
        probe.reset(seed=bad)
    # Through the pending autoresets and a reset that continues each sub-env's generator.
    assert np.array_equal(observations(probe, 12), observations(clean, 12))
    assert np.array_equal(probe.reset()[0], clean.reset()[0])
    assert np.array_equal(observations(probe, 12), observations(clean, 12))


def test_a_partial_reset_is_refused_not_widened_to_every_sub_env():
    # Gymnasium's options["reset_mask"] resets only the masked sub-envs; the native env
    # cannot, and must say so rather than reset them all.
    envs, clean = seeded_pair(3)
    envs.reset(seed=4)
    clean.reset(seed=4)
    observations(envs, 2)
    observations(clean, 2)
    with pytest.raises(ibsr.ConfigError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.array([True, False, False])})
    assert np.array_equal(observations(envs, 12), observations(clean, 12))


@pytest.mark.parametrize("num_envs", [2**63, 2**70, -(2**70), np.uint64(2**64 - 1)])
def test_num_envs_beyond_int64_is_a_named_error_not_an_overflow(num_envs):
    with pytest.raises(ibsr.InvalidParameterError, match="`num_envs`"):
        NavigationVectorEnv(num_envs)


@pytest.mark.parametrize("limit", [True, 2.5, "3", -1, 0, 2**70])
def test_max_episode_steps_must_be_a_count(limit):
    with pytest.raises(ibsr.InvalidParameterError, match="`max_episode_steps`"):
        NavigationVectorEnv(2, max_episode_steps=limit)


def test_max_episode_steps_from_a_numpy_integer_truncates_there():
    envs = NavigationVectorEnv(2, max_episode_steps=np.int32(2))
    envs.reset(seed=0)
    assert not envs.step([0, 0])[3].any()
    assert envs.step([0, 0])[3].all()


def test_the_native_batch_refuses_a_second_thread_with_a_typed_error():
    # ibsr._core.VecTask without the Python env's lock: a call while another thread's step
    # runs (GIL released) is refused with BusyError and changes nothing.
    n = 512
    params = {"step_duration": 0.05}
    shared = ibsr._core.VecTask(n, "maze4x4", "wheels", params, 3)
    alone = ibsr._core.VecTask(n, "maze4x4", "wheels", params, 3)
    seeds = np.arange(n, dtype=np.uint64)
    shared.reset(seeds)
    alone.reset(seeds)
    actions = np.full(n, 8, dtype=np.int64)
    steps = {"worker": 0, "main": 0}
    refused, other = [], []
    first_step = threading.Event()

    def worker():
        # Each of the 20 steps is retried until it gets through: this thread may meet the
        # main thread's step too, which is refused the same way.
        while steps["worker"] < 20:
            try:
                shared.step(actions, seeds)
            except ibsr.BusyError:
                continue
            steps["worker"] += 1
            first_step.set()

    thread = threading.Thread(target=worker)
    thread.start()
    # Only once the worker has stepped, so that the loop below cannot end before it began.
    assert first_step.wait(timeout=600)
    while thread.is_alive():
        try:
            shared.step(actions, seeds)
            steps["main"] += 1
        except ibsr.BusyError as e:
            refused.append(e)
        except Exception as e:  # reported below
            other.append(e)
    thread.join()
    assert other == []
    assert refused, "no call met a running step"
    assert "another thread" in str(refused[0])
    for _ in range(steps["worker"] + steps["main"]):
        alone.step(actions, seeds)
    (got, _), (expected, _) = shared.step(actions, seeds), alone.step(actions, seeds)
    for x, y in zip(got, expected, strict=True):
        assert np.array_equal(x, y)
