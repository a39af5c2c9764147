"""The Gymnasium environments: registration, check_env, seeding, info, training through them."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ibsr

IDS = {
    "ibsr/Maze4x4-v0": ("maze4x4", "grid", 64),
    "ibsr/Scatter6x6-v0": ("scatter6x6", "grid", 144),
    "ibsr/Maze4x4Wheels-v0": ("maze4x4", "wheels", 1024),
    "ibsr/Scatter6x6Wheels-v0": ("scatter6x6", "wheels", 1024),
}


@pytest.mark.parametrize("env_id", IDS)
def test_registered_with_the_papers_episode_length(env_id):
    assert env_id in gymnasium.registry
    spec = gymnasium.spec(env_id)
    assert spec.max_episode_steps == 3600
    env = gymnasium.make(env_id)
    scene, task, n_states = IDS[env_id]
    assert env.observation_space == gymnasium.spaces.Discrete(n_states)
    assert env.action_space == gymnasium.spaces.Discrete(9)
    assert env.unwrapped.task.kind == task
    assert env.unwrapped.task.scene == ibsr.Scene.builtin(scene)
    assert env.unwrapped.state_space.n_states == n_states


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped)


@pytest.mark.parametrize("env_id", IDS)
def test_info_carries_pose_sonar_and_heuristic(env_id):
    env = gymnasium.make(env_id)
    obs, info = env.reset(seed=3)
    space = env.unwrapped.state_space
    assert info["features"] == space.features(obs)
    assert info["heuristic"].shape == (9,)
    assert info["sonar"].shape == (16,)
    assert ((info["sonar"] > 0) & (info["sonar"] <= 1.0)).all()
    scene = env.unwrapped.task.scene
    x, y, _ = info["pose"]
    assert (x, y) == info["position"]
    assert (x, y) == pytest.approx(scene.start[:2])
    gx, gy, _ = scene.goal
    # The heuristic is a distance to the goal from a position one step away: never farther
    # than the current distance plus one step of the fastest action (a diagonal cell).
    distance = np.hypot(gx - x, gy - y)
    assert (np.abs(info["heuristic"] - distance) <= scene.cell_size * np.sqrt(2) + 1e-9).all()
    obs, reward, terminated, truncated, info = env.step(8 if IDS[env_id][1] == "grid" else 4)
    assert isinstance(obs, int) and isinstance(reward, float)
    assert terminated is False and truncated is False
    assert info["collision"] is False


def rollout(env, seed, actions):
    obs, info = env.reset(seed=seed)
    trace = [(obs, info["pose"])]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        trace.append((obs, reward, terminated, truncated, info["pose"], info["sonar"].tolist()))
    return trace


@pytest.mark.parametrize("env_id", ["ibsr/Maze4x4-v0", "ibsr/Maze4x4Wheels-v0"])
def test_reset_with_a_seed_reproduces_the_trajectory(env_id):
    actions = np.random.default_rng(0).integers(0, 9, size=40).tolist()
    env = gymnasium.make(env_id, noise={"range_std": 0.05, "dropout": 0.1})
    first = rollout(env, 7, actions)
    rollout(env, 8, actions)  # something else in between, same env object
    assert rollout(env, 7, actions) == first
    assert (
        rollout(gymnasium.make(env_id, noise={"range_std": 0.05, "dropout": 0.1}), 7, actions)
        == first
    )
    # The seed drives the sonar noise: another seed gives other readings.
    assert rollout(env, 8, actions) != first


def test_the_time_limit_truncates_and_never_terminates():
    env = gymnasium.make("ibsr/Maze4x4-v0", max_episode_steps=5)
    env.reset(seed=0)
    for k in range(5):
        _, _, terminated, truncated, _ = env.step(8)  # stay
        assert terminated is False
        assert truncated is (k == 4)


def test_overrides_through_make():
    env = gymnasium.make("ibsr/Maze4x4-v0", scene="scatter6x6", reward={"goal_reward": 5.0})
    assert env.observation_space.n == 144
    assert env.unwrapped.task.config["reward"]["goal_reward"] == 5.0
    env = gymnasium.make("ibsr/Maze4x4Wheels-v0", x_levels=2, y_levels=2)
    assert env.observation_space.n == 2 * 2 * 8 * 8
    with pytest.raises(ibsr.ConfigError, match="move_time_limt"):
        gymnasium.make("ibsr/Maze4x4-v0", move_time_limt=2.0)
    with pytest.raises(ibsr.InvalidParameterError, match="move_time_limit"):
        gymnasium.make("ibsr/Maze4x4-v0", move_time_limit=-1.0)
    with pytest.raises(ibsr.SceneError, match="nowhere"):
        gymnasium.make("ibsr/Maze4x4-v0", scene="nowhere")
    with pytest.raises(ibsr.InvalidParameterError, match="render_mode"):
        ibsr.NavigationEnv(render_mode="human")


def test_bad_actions_and_order():
    env = ibsr.NavigationEnv("maze4x4", "grid")
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ibsr.ActionOutOfRangeError, match="action 9"):
        env.step(9)
    with pytest.raises(ibsr.ActionOutOfRangeError, match="action -1"):
        env.step(-1)


def test_train_through_gymnasium_wrappers_equals_training_on_the_task():
    env = gymnasium.make("ibsr/Maze4x4-v0")
    assert env.unwrapped is not env  # TimeLimit, OrderEnforcing, PassiveEnvChecker
    a = ibsr.Agent("tosl-ibsr", env, seed=3)
    run_a = a.train(env, episodes=2, steps=300, seed=4)
    task = ibsr.Task("maze4x4", "grid")
    b = ibsr.Agent("tosl-ibsr", task, seed=3)
    run_b = b.train(task, episodes=2, steps=300, seed=4)
    np.testing.assert_array_equal(run_a["rewards"], run_b["rewards"])
    np.testing.assert_array_equal(a.q, b.q)


def test_python_side_training_loop_reaches_the_goal_and_terminates():
    env = gymnasium.make("ibsr/Maze4x4-v0")
    agent = ibsr.Agent("tosl-ibsr", env, seed=2)
    gx, gy, radius = env.unwrapped.task.scene.goal
    reached = []
    for episode in range(3):
        obs, info = env.reset(seed=episode)
        agent.begin_episode()
        action = agent.act(obs, info["heuristic"])
        for _ in range(600):
            next_obs, reward, terminated, truncated, info = env.step(action)
            next_action = agent.act(next_obs, info["heuristic"])
            agent.learn(obs, action, reward, next_obs, next_action, terminated)
            obs, action = next_obs, next_action
            if terminated or truncated:
                break
        reached.append(terminated)
        if terminated:
            assert reward == 10.0
            x, y = info["position"]
            assert np.hypot(x - gx, y - gy) <= radius + 1e-9
    assert all(reached)


@pytest.mark.parametrize("env_id", IDS)
def test_render_returns_the_simulators_frame(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray)
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    scene = env.unwrapped.task.scene
    # 100 pixels per metre plus the margin on both sides.
    assert frame.shape[:2] == (round(scene.height * 100) + 24, round(scene.width * 100) + 24)
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3  # walls, goal, robot, background
    for _ in range(3):
        env.step(0)
    moved = env.render()
    assert moved.shape == frame.shape and not np.array_equal(moved, frame)
    plain = gymnasium.make(env_id)
    plain.reset(seed=0)
    assert plain.render() is None
