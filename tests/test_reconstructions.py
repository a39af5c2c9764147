"""The readings of the paper's gaps as task options from Python (docs/design.md §12.1): the
one-cell goal region and the collision count of Eq. 6 as task parameters, the fine scenes,
and ``Task.optimal_moves``."""

import pytest

import ibsr
from ibsr import _core

# Action indices of the grid task, by name.
A = {name: i for i, name in enumerate(ibsr.Task("maze4x4", "grid").action_names)}


def test_one_cell_goal_region_terminates_in_the_goal_cell_only():
    task = ibsr.Task("maze4x4", "grid", {"goal_region": "cell"})
    task.reset(0)
    # Hand-computed route; N into (5, 6) ends 0.5 m from the goal point (inside the default
    # radius) but outside the goal cell [3.0, 3.5]^2.
    route = ["E", "NE", "E", "N", "N", "NE", "N", "E"]
    for k, name in enumerate(route):
        _, reward, terminated, _, _ = task.step(A[name])
        assert terminated is (k == len(route) - 1), name
        assert (reward == 10.0) is terminated
        x, y = task.position
        assert (3.0 <= x < 3.5 and 3.0 <= y < 3.5) is terminated
    assert task.optimal_moves() == len(route)
    assert ibsr.Task("maze4x4", "grid").optimal_moves() == 7


def test_collision_count_reward_on_a_scripted_bump_sequence():
    task = ibsr.Task("maze4x4", "grid", {"reward": {"penalty_count": "collisions"}})
    task.reset(0)
    contacts = 0
    for name in ["S", "S", "W", "W", "SW", "N", "E", "S", "S"]:
        _, reward, _, _, collision = task.step(A[name])
        contacts += collision
        expected = 0.0 if not collision else (-2.0 if contacts == 1 else -10.0)
        assert reward == expected, (name, contacts)
    assert contacts >= 2


def test_unknown_readings_are_config_errors_naming_the_field():
    with pytest.raises(ibsr.ConfigError, match=r"penalty_count|unknown variant"):
        ibsr.Task("maze4x4", "grid", {"reward": {"penalty_count": "bumps"}})
    with pytest.raises(ValueError, match="goal_radius"):
        ibsr.Task("maze4x4", "grid", {"goal_region": "cell", "goal_radius": 0.3})


def test_optimal_moves_of_every_task_kind():
    # The grid world's own rules, its goal the goal cell: the grid task's hand-computed
    # route to the goal cell (the diagonal from (5, 5) cuts the corner of blocked (6, 5)).
    assert ibsr.Task("maze4x4", "gridworld").optimal_moves() == 8
    assert ibsr.Task.gridworld("S.G").optimal_moves() == 2
    assert ibsr.Task.gridworld("S#G").optimal_moves() is None
    with pytest.raises(ibsr.InvalidParameterError, match="wheels"):
        ibsr.Task("maze4x4", "wheels").optimal_moves()


def test_fine_scenes_have_quarter_metre_cells_and_longer_routes():
    for scene, coarse in (("maze4x4-fine", "maze4x4"), ("scatter6x6-fine", "scatter6x6")):
        assert ibsr.Scene.builtin(scene).cell_size == 0.25
        fine = ibsr.Task(scene, "grid").optimal_moves()
        assert fine is not None and fine > ibsr.Task(coarse, "grid").optimal_moves()
    (run,) = _core.run_experiment(
        "maze4x4-fine",
        "grid",
        "tosl-ibsr",
        n_runs=1,
        seed=1,
        episodes=1,
        steps=200,
        task_params={"goal_region": "cell", "reward": {"penalty_count": "collisions"}},
    )
    assert run["rewards"].shape == (1, 200)
