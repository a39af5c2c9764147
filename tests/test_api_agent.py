"""ibsr.Agent: presets, overrides validated in Rust, step-by-step use, whole runs in Rust."""

import math

import numpy as np
import pytest
from agent_helpers import step_by_step
from conftest import MAZE

import ibsr

PRESETS = ["q-sr", "tosl-qbiassr", "tosl-ibsr"]


def test_presets_and_their_defaults():
    # The paper's three first, then the readings and controls (tests/test_controls.py).
    assert ibsr.Agent.presets()[:3] == PRESETS
    for name in PRESETS:
        config = ibsr.Agent.preset_config(name)
        assert config["name"] == name
        assert (config["alpha"], config["gamma"]) == (0.1, 0.9)
    assert ibsr.Agent.preset_config("q-sr")["learner"] == "q_learning"
    assert ibsr.Agent.preset_config("tosl-qbiassr")["lrle"] is True
    assert ibsr.Agent.preset_config("tosl-ibsr")["selector"] == "informed"
    assert ibsr.Agent.preset_config("tosl-ibsr")["lambda"] == 0.9


def test_agent_on_a_state_space_defaults_to_nine_actions():
    agent = ibsr.Agent("q-sr", ibsr.StateSpace([4, 4]))
    assert agent.n_actions == 9
    assert agent.q.shape == (16, 9)
    assert agent.state_space == ibsr.StateSpace([4, 4])
    agent = ibsr.Agent("q-sr", ibsr.StateSpace([4, 4]), n_actions=3)
    assert agent.q.shape == (16, 3)


def test_agent_takes_its_shape_from_a_task(grid_task):
    agent = ibsr.Agent("tosl-ibsr", grid_task, seed=3)
    assert agent.state_space == grid_task.state_space
    assert agent.n_actions == grid_task.n_actions == 9
    assert agent.name == "tosl-ibsr"
    assert "tosl-ibsr" in repr(agent)


def test_overrides_reach_the_config_and_lam_means_lambda():
    agent = ibsr.Agent(
        "tosl-ibsr",
        ibsr.StateSpace([3, 3]),
        lam=0.5,
        heuristic_weight=2.0,
        heuristic_sign="paper_literal",
        selection="argmax",
        t_max=3.0,
    )
    config = agent.config
    assert config["lambda"] == 0.5
    assert config["heuristic_weight"] == 2.0
    assert config["heuristic_sign"] == "paper_literal"
    assert config["selection"] == "argmax"
    assert agent.temperature == 3.0


def test_config_round_trips_through_the_constructor():
    a = ibsr.Agent("tosl-qbiassr", ibsr.StateSpace([4, 4]), alpha=0.3)
    b = ibsr.Agent(a.config, ibsr.StateSpace([4, 4]))
    assert b.config == a.config
    c = ibsr.Agent(a.config, ibsr.StateSpace([4, 4]), gamma=0.5)
    assert c.config["gamma"] == 0.5 and c.config["alpha"] == 0.3


@pytest.mark.parametrize(
    ("overrides", "error", "match"),
    [
        ({"alpha": 1.5}, ibsr.InvalidParameterError, "alpha"),
        ({"alpha": math.nan}, ibsr.InvalidParameterError, "alpha"),
        ({"t_min": math.inf}, ibsr.InvalidParameterError, "t_min"),
        ({"gamma": -0.1}, ibsr.InvalidParameterError, "gamma"),
        ({"lam": 2.0}, ibsr.InvalidParameterError, "lambda"),
        ({"temperature": -1.0}, ibsr.InvalidParameterError, "temperature"),
        ({"heuristic_weight": -1.0}, ibsr.InvalidParameterError, "heuristic_weight"),
        ({"alpah": 0.2}, ibsr.ConfigError, "alpah"),
        ({"heuristic_sign": "plus"}, ibsr.ConfigError, "plus"),
        ({"alpha": "big"}, ibsr.ConfigError, "alpha|big|f64"),
        ({"alpha": object()}, ibsr.ConfigError, "JSON"),
    ],
)
def test_bad_overrides_are_rejected(overrides, error, match):
    with pytest.raises(error, match=match):
        ibsr.Agent("tosl-ibsr", ibsr.StateSpace([4, 4]), **overrides)


def test_unknown_preset_and_bad_arguments():
    with pytest.raises(ibsr.ConfigError, match="unknown agent `sarsa`"):
        ibsr.Agent("sarsa", ibsr.StateSpace([4]))
    with pytest.raises(ibsr.ConfigError):
        ibsr.Agent({"alpha": 0.1}, ibsr.StateSpace([4]))  # not a complete config
    with pytest.raises(TypeError, match="name_or_config"):
        ibsr.Agent(3, ibsr.StateSpace([4]))
    with pytest.raises(TypeError, match="ibsr environment"):
        ibsr.Agent("q-sr", "not an env")
    with pytest.raises(ibsr.InvalidParameterError, match="n_actions"):
        ibsr.Agent("q-sr", ibsr.StateSpace([4]), n_actions=-1)


def test_act_and_learn_validate_their_arguments():
    agent = ibsr.Agent("tosl-ibsr", ibsr.StateSpace([4]), n_actions=3)
    with pytest.raises(ibsr.StateOutOfRangeError, match="state 4"):
        agent.act(4, [0.0, 0.0, 0.0])
    with pytest.raises(ibsr.ShapeMismatchError, match="heuristic"):
        agent.act(0, [0.0, 0.0])
    with pytest.raises(ibsr.ShapeMismatchError, match="heuristic"):
        agent.act(0)
    with pytest.raises(ibsr.InvalidParameterError):
        agent.act(0, [0.0, math.nan, 0.0])
    with pytest.raises(ibsr.ActionOutOfRangeError, match="action 3"):
        agent.learn(0, 3, 0.0, 1, 0, False)
    with pytest.raises(ibsr.StateOutOfRangeError, match="next_state -2"):
        agent.learn(0, 0, 0.0, -2, 0, False)
    with pytest.raises(ibsr.ActionOutOfRangeError, match="next_action 7"):
        agent.learn(0, 0, 0.0, 1, 7, False)
    with pytest.raises(ibsr.InvalidParameterError, match="reward"):
        agent.learn(0, 0, math.inf, 1, 0, False)
    # The q-sr selector needs no heuristic.
    assert 0 <= ibsr.Agent("q-sr", ibsr.StateSpace([4]), n_actions=3).act(1) < 3


def test_informed_argmax_follows_the_heuristic_on_an_untrained_table():
    agent = ibsr.Agent(
        "tosl-ibsr", ibsr.StateSpace([5]), n_actions=4, selection="argmax", heuristic_weight=1.0
    )
    for best in range(4):
        heuristic = np.full(4, 3.0)
        heuristic[best] = 1.0  # the nearest predicted position: lowest cost
        assert agent.act(2, heuristic) == best


def test_learn_moves_q_like_a_q_learning_update():
    agent = ibsr.Agent("q-sr", ibsr.StateSpace([3]), n_actions=2, alpha=0.5)
    agent.learn(0, 1, 4.0, 1, 0, True)
    expected = np.zeros((3, 2))
    expected[0, 1] = 2.0
    np.testing.assert_array_equal(agent.q, expected)


def test_step_by_step_learning_reaches_the_goal(grid_task):
    agent = ibsr.Agent("tosl-ibsr", grid_task, seed=5)
    _, rewards = step_by_step(agent, grid_task, 2000, seed=0, stop_at_terminal=True)
    assert rewards[-1] == 10.0
    assert np.abs(agent.q).sum() > 0


def test_train_returns_documented_arrays(grid_task):
    agent = ibsr.Agent("tosl-ibsr", grid_task, seed=1)
    run = agent.train(grid_task, episodes=4, steps=300, seed=2, record_trajectory=True)
    assert run["rewards"].shape == run["average_reward"].shape == (4, 300)
    assert run["rewards"].dtype == np.float64
    for key in ["reached_goal", "first_goal_step", "collisions", "path_length", "traps"]:
        assert run[key].shape == (4,)
    assert run["reached_goal"].dtype == np.bool_
    assert run["first_goal_step"].dtype == np.int64
    assert run["trajectory"].shape == (4, 301, 2)
    # The running mean is the cumulative mean of the logged rewards, per episode.
    steps = np.arange(1, 301)
    np.testing.assert_allclose(
        run["average_reward"], np.cumsum(run["rewards"], axis=1) / steps, rtol=1e-12, atol=1e-12
    )
    reached = run["reached_goal"]
    assert (run["first_goal_step"][~reached] == -1).all()
    assert (run["first_goal_step"][reached] >= 0).all()
    assert reached.all(), "TOSL-iBSR must find the goal of this small maze"
    # Every trajectory starts at the start cell's centre (0.25, 0.25).
    np.testing.assert_allclose(run["trajectory"][:, 0], 0.25)
    for key in [
        "cpu_learner_s",
        "cpu_env_s",
        "cpu_total_s",
        "wall_learner_s",
        "wall_env_s",
        "wall_total_s",
    ]:
        assert run[key] >= 0.0
    assert run["steps"] > 0


def test_training_learns_first_goal_step_falls():
    # Averaged over seeds, a learner without the heuristic finds the goal sooner after
    # training (TOSL-QBIASSR: ~180 steps in episode 1, well under 120 by episodes 5-6).
    first = []
    for seed in range(10):
        task = ibsr.Task.gridworld(MAZE)
        agent = ibsr.Agent("tosl-qbiassr", task, seed=seed)
        run = agent.train(task, episodes=6, steps=600, seed=seed)
        first.append(np.where(run["reached_goal"], run["first_goal_step"], 600))
    mean = np.mean(first, axis=0)
    assert mean[-2:].mean() < 0.6 * mean[0]


def test_train_is_deterministic():
    runs = []
    for _ in range(2):
        task = ibsr.Task.gridworld(MAZE)
        agent = ibsr.Agent("tosl-qbiassr", task, seed=9)
        runs.append((agent.train(task, episodes=2, steps=400, seed=1), agent.q))
    (a, qa), (b, qb) = runs
    np.testing.assert_array_equal(a["rewards"], b["rewards"])
    np.testing.assert_array_equal(qa, qb)


def test_train_takes_its_documented_arguments_by_position(grid_task):
    a = ibsr.Agent("q-sr", grid_task, seed=1)
    b = ibsr.Agent("q-sr", grid_task, seed=1)
    by_position = a.train(grid_task, 2, 100, 3, "restart")
    by_keyword = b.train(grid_task, episodes=2, steps=100, seed=3, goal_mode="restart")
    np.testing.assert_array_equal(by_position["rewards"], by_keyword["rewards"])
    assert by_position["rewards"].shape == (2, 100)


def test_train_validates_its_arguments(grid_task):
    agent = ibsr.Agent("q-sr", grid_task)
    with pytest.raises(ibsr.InvalidParameterError, match="goal_mode"):
        agent.train(grid_task, goal_mode="stop")
    with pytest.raises(ibsr.InvalidParameterError, match="episodes"):
        agent.train(grid_task, episodes=0)
    with pytest.raises(ibsr.InvalidParameterError, match="steps"):
        agent.train(grid_task, steps=-5)
    with pytest.raises(TypeError, match="ibsr environment"):
        agent.train(object())
    other = ibsr.Task.gridworld("S.G")
    with pytest.raises(ibsr.ShapeMismatchError, match="env"):
        agent.train(other)


@pytest.mark.parametrize("goal_mode", ["latch", "restart", "continue"])
def test_goal_modes_run(grid_task, goal_mode):
    agent = ibsr.Agent("tosl-ibsr", grid_task, seed=2)
    run = agent.train(grid_task, episodes=2, steps=300, seed=0, goal_mode=goal_mode)
    assert run["reached_goal"].any()
    if goal_mode == "latch":
        # Once latched, the rest of the episode is logged at the goal reward.
        e = int(np.argmax(run["reached_goal"]))
        assert run["rewards"][e, -1] == 10.0


def test_evaluate_leaves_the_agent_unchanged(grid_task):
    agent = ibsr.Agent("tosl-ibsr", grid_task, seed=1)
    agent.train(grid_task, episodes=3, steps=400, seed=0)
    q, temperature = agent.q, agent.temperature
    result = agent.evaluate(grid_task, episodes=3, steps=200, seed=5)
    np.testing.assert_array_equal(agent.q, q)
    assert agent.temperature == temperature
    assert result["reached_goal"].shape == (3,)
    assert len(result["trajectories"]) == 3
    for steps, trajectory in zip(result["steps"], result["trajectories"], strict=True):
        assert trajectory.shape == (steps + 1, 2)
    reached = result["reached_goal"]
    assert (result["steps"][~reached] == 200).all()
    greedy = agent.evaluate(grid_task, episodes=1, steps=50, policy="greedy")
    assert greedy["steps"].shape == (1,)
    with pytest.raises(ibsr.InvalidParameterError, match="policy"):
        agent.evaluate(grid_task, policy="random")


def test_act_reads_any_array_like_heuristic_the_same_way(grid_task):
    heuristic = np.linspace(3.0, 1.0, 9)
    forms = [
        heuristic,  # contiguous float64: read in place
        heuristic.tolist(),
        np.repeat(heuristic, 2)[::2],  # strided view
        heuristic.astype(np.float32).astype(np.float64),
        np.asfortranarray(heuristic),
    ]
    actions = []
    for form in forms:
        agent = ibsr.Agent("tosl-ibsr", grid_task, seed=8)
        actions.append([agent.act(3, form) for _ in range(30)])
    assert all(a == actions[0] for a in actions)
    agent = ibsr.Agent("tosl-ibsr", grid_task, seed=8)
    with pytest.raises(ibsr.ShapeMismatchError, match="heuristic"):
        agent.act(3, np.zeros((3, 3)))
    with pytest.raises(ibsr.ShapeMismatchError, match="heuristic"):
        agent.act(3, np.zeros(10))


def test_issue_restart_trajectories_were_misaligned_with_steps(grid_task):
    # Row k of `trajectory` is the position after k steps. With restarts the rows used to be
    # shifted by one per restart (and the tail cut off).
    agent = ibsr.Agent("tosl-ibsr", grid_task, seed=2)
    run = agent.train(grid_task, 1, 300, 4, "restart", record_trajectory=True)
    traj, rewards = run["trajectory"][0], run["rewards"][0]
    goal_steps = np.flatnonzero(rewards == 10.0)
    assert len(goal_steps) >= 2  # the test needs restarts to mean anything
    for k in goal_steps:
        np.testing.assert_array_equal(traj[k + 1], traj[0])  # back at the start
    # Every other step is one grid move: 0, one cell, or one diagonal cell.
    moves = np.delete(np.linalg.norm(np.diff(traj, axis=0), axis=1), goal_steps)
    cell = moves[moves > 0].min()
    for d in moves:
        assert min(abs(d), abs(d - cell), abs(d - cell * np.sqrt(2))) < 1e-9
