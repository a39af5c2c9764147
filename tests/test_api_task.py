"""ibsr.Task: the three task kinds stepped directly, against the scene's geometry."""

import math

import numpy as np
import pytest
from conftest import MAZE

import ibsr


@pytest.mark.parametrize(
    ("kind", "sizes"), [("grid", (8, 8)), ("wheels", (4, 4, 8, 2, 2, 2)), ("gridworld", (8, 8))]
)
def test_kinds_and_state_spaces(kind, sizes):
    task = ibsr.Task("maze4x4", kind)
    assert task.kind == kind
    assert task.state_space.sizes == sizes
    assert task.n_states == math.prod(sizes)
    assert task.n_actions == 9 == len(task.action_names)
    assert task.scene == ibsr.Scene.builtin("maze4x4")
    assert set(ibsr.Task.kinds()) == {"grid", "wheels", "gridworld"}


def test_grid_moves_go_to_the_neighbour_cell_centre():
    task = ibsr.Task("maze4x4", "grid")
    assert task.action_names == ["E", "NE", "N", "NW", "W", "SW", "S", "SE", "stay"]
    state = task.reset(0)
    space = task.state_space
    x0, y0 = space.features(state)
    # Move E: one cell east (0.5 m), the robot ends near the neighbour's centre.
    next_state, reward, terminated, truncated, collision = task.step(0)
    assert space.features(next_state) == (x0 + 1, y0)
    assert (reward, terminated, truncated, collision) == (0.0, False, False, False)
    x, y = task.position
    assert math.hypot(x - (x0 + 1.5) * 0.5, y - (y0 + 0.5) * 0.5) < 0.05
    # The heuristic is the distance from each neighbour cell centre to the goal.
    gx, gy, _ = task.scene.goal
    moves = [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (0, 0)]
    cx, cy = space.features(next_state)
    expected = [
        math.hypot((cx + dx + 0.5) * 0.5 - gx, (cy + dy + 0.5) * 0.5 - gy) for dx, dy in moves
    ]
    np.testing.assert_allclose(task.heuristic(), expected, atol=1e-9)
    trajectory = task.trajectory
    assert trajectory.shape[1] == 2 and len(trajectory) >= 2
    np.testing.assert_allclose(trajectory[0], task.scene.start[:2])


def test_wheels_actions_and_kinematics():
    task = ibsr.Task("maze4x4", "wheels")
    assert task.action_names[8] == "wheels(+1, +1)"
    task.reset(0)
    x0, y0, theta0 = task.pose
    task.step(8)  # both wheels +1 rad/s for 1 s: v = r * 1 = 0.0975 m straight ahead
    x1, y1, theta1 = task.pose
    assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(0.0975, abs=0.01)
    assert theta1 == pytest.approx(theta0, abs=1e-3)
    sonar = task.sonar()
    assert sonar.shape == (16,) and ((sonar > 0) & (sonar <= 1.0)).all()


def test_gridworld_from_text_and_from_a_scene():
    task = ibsr.Task.gridworld(MAZE)
    assert task.scene is None and task.pose is None and task.sonar() is None
    assert task.trajectory.shape == (0, 2)
    assert task.config == {}
    with pytest.raises(ibsr.EnvError, match="no scene"):
        task.render()
    state = task.reset(0)
    assert task.state_space.features(state) == (0, 0)
    _, reward, _, _, collision = task.step(4)  # W into the edge
    assert (reward, collision) == (-10.0, True)
    frame = ibsr.Task("maze4x4", "gridworld").render()
    assert frame.dtype == np.uint8 and frame.shape[2] == 3


def test_task_errors():
    with pytest.raises(ibsr.ConfigError, match="teleport"):
        ibsr.Task("maze4x4", "teleport")
    with pytest.raises(ibsr.ConfigError, match="gridworld"):
        ibsr.Task("maze4x4", "gridworld", {"reward": 1.0})
    with pytest.raises(ibsr.ConfigError, match="x_levls"):
        ibsr.Task("maze4x4", "wheels", {"x_levls": 2})
    with pytest.raises(ibsr.InvalidParameterError, match="step_duration"):
        ibsr.Task("maze4x4", "wheels", {"step_duration": 0.0})
    with pytest.raises(ibsr.ConfigError):
        ibsr.Task("maze4x4", "grid", {"reward": {"goal_reward": "ten"}})
    with pytest.raises(TypeError, match="scene"):
        ibsr.Task(42, "grid")
    with pytest.raises(ibsr.ConfigError, match="line 2"):
        ibsr.Task.gridworld("S.G\n.x.")
    task = ibsr.Task("maze4x4", "grid")
    task.reset(0)
    with pytest.raises(ibsr.ActionOutOfRangeError, match="action 9"):
        task.step(9)
