"""Moving obstacles from Python: ``[[movers]]`` in scene files, ``Scene.movers`` and
``Scene.mover_positions``, ``Scene.generate(..., movers=N)`` and ``ibsr scenes generate
--movers``, collisions with a mover in a task, and the Gymnasium envs on a scene with movers
(docs/design.md §5.1)."""

import math
import re

import gymnasium
import numpy as np
import pytest
from cli_helpers import ibsr as run_ibsr
from gymnasium.utils.env_checker import check_env

import ibsr

OPEN = """
name = "open"
width = 6.0
height = 4.0
cell_size = 0.5
enclosed = true

[start]
x = 2.0
y = 2.0

[goal]
x = 5.5
y = 3.5
radius = 0.3
"""

DISK = """
[[movers]]
shape = "disk"
radius = 0.2
waypoints = [[4.0, 2.0], [0.5, 2.0]]
speed = 0.5
mode = "bounce"
"""

BOX = """
[[movers]]
shape = "box"
size = [0.4, 0.2]
angle_deg = 30.0
waypoints = [[1.0, 3.5], [3.0, 3.5], [3.0, 2.9]]
speed = 0.25
phase = 2.0
"""


def test_movers_are_read_and_their_positions_follow_the_clock():
    scene = ibsr.Scene.from_toml(OPEN + DISK + BOX)
    disk, box = scene.movers
    assert disk == {
        "shape": "disk",
        "radius": 0.2,
        "waypoints": [(4.0, 2.0), (0.5, 2.0)],
        "speed": 0.5,
        "mode": "bounce",
        "phase": 0.0,
    }
    assert (box["shape"], box["size"], box["angle_deg"]) == ("box", (0.4, 0.2), 30.0)
    assert (box["mode"], box["phase"]) == ("loop", 2.0)
    assert ibsr.Scene.from_toml(scene.to_toml()) == scene
    assert "2 movers" in repr(scene)
    # The disk bounces over 3.5 m at 0.5 m/s (period 14 s); the box loops round a 2 + 0.6 m
    # path closed by its 2.088 m diagonal, 2 s ahead of the clock.
    closing = math.hypot(2.0, 0.6)
    for t in np.linspace(0.0, 30.0, 61):
        u = (0.5 * t) % 7.0
        s = u if u <= 3.5 else 7.0 - u
        expected_disk = (4.0 - s, 2.0)
        b = (0.25 * (t + 2.0)) % (2.6 + closing)
        if b <= 2.0:
            expected_box = (1.0 + b, 3.5)
        elif b <= 2.6:
            expected_box = (3.0, 3.5 - (b - 2.0))
        else:
            f = (b - 2.6) / closing
            expected_box = (3.0 - 2.0 * f, 2.9 + 0.6 * f)
        got_disk, got_box = scene.mover_positions(float(t))
        assert got_disk == pytest.approx(expected_disk, abs=1e-12)
        assert got_box == pytest.approx(expected_box, abs=1e-12)


@pytest.mark.parametrize("t", [-1.0, math.nan, math.inf])
def test_mover_positions_rejects_a_bad_time(t):
    scene = ibsr.Scene.from_toml(OPEN + DISK)
    with pytest.raises(ibsr.InvalidParameterError, match="`t`"):
        scene.mover_positions(t)


@pytest.mark.parametrize(
    ("line", "replacement", "field"),
    [
        ("speed = 0.25", "speed = 0.0", "movers[1].speed"),
        ("speed = 0.25", "speed = 3.0", "movers[1].speed"),
        ("phase = 2.0", "phase = -1.0", "movers[1].phase"),
        ("size = [0.4, 0.2]", "size = [0.4, 1e-9]", "movers[1].size"),
        ("angle_deg = 30.0", "angle_deg = nan", "movers[1].angle_deg"),
        ("waypoints = [[1.0, 3.5], [3.0, 3.5], [3.0, 2.9]]", "waypoints = [[1.0, 3.5]]",
         "movers[1].waypoints"),
        ("waypoints = [[1.0, 3.5], [3.0, 3.5], [3.0, 2.9]]", "waypoints = [[1.0, 3.5], [7.0, 3.5]]",
         "movers[1].waypoints[1]"),
        ("waypoints = [[1.0, 3.5], [3.0, 3.5], [3.0, 2.9]]", "waypoints = [[1.0, 3.5], [1.0, 3.5]]",
         "movers[1].waypoints"),
    ],
)  # fmt: skip
def test_bad_mover_values_are_scene_errors_naming_file_and_field(line, replacement, field):
    assert line in BOX
    with pytest.raises(ibsr.SceneError, match=r"bad\.toml: field `" + re.escape(field) + "`"):
        ibsr.Scene.from_toml(OPEN + DISK + BOX.replace(line, replacement), "bad.toml")


def test_a_mover_on_the_start_at_time_zero_and_malformed_tables_are_scene_errors():
    on_start = DISK.replace("[[4.0, 2.0], [0.5, 2.0]]", "[[2.0, 2.0], [0.5, 2.0]]")
    with pytest.raises(ibsr.SceneError, match=r"field `movers\[0\]`.*start pose"):
        ibsr.Scene.from_toml(OPEN + on_start, "bad.toml")
    for mover, message in [
        (DISK.replace("radius = 0.2", "size = [0.2, 0.2]"), "`disk` mover takes `radius`"),
        (BOX.replace("size = [0.4, 0.2]", ""), "`box` mover needs `size`"),
        (DISK.replace('"disk"', '"cone"'), "unknown variant"),
        (DISK.replace('"bounce"', '"back"'), "unknown variant"),
        (DISK.replace("speed = 0.5", "speed = 0.5\nspin = 1.0"), "unknown field `spin`"),
    ]:
        with pytest.raises(ibsr.SceneError, match=r"bad\.toml: line \d+ column \d+: .*" + message):
            ibsr.Scene.from_toml(OPEN + mover, "bad.toml")


def test_generated_movers_are_deterministic_and_leave_the_layout_alone():
    scene = ibsr.Scene.generate("scatter", 12.0, 10.0, 0.3, 3, movers=8, mover_speed=0.6)
    assert scene == ibsr.Scene.generate("scatter", 12.0, 10.0, 0.3, 3, movers=8, mover_speed=0.6)
    assert scene != ibsr.Scene.generate("scatter", 12.0, 10.0, 0.3, 4, movers=8, mover_speed=0.6)
    plain = ibsr.Scene.generate("scatter", 12.0, 10.0, 0.3, 3)
    assert (scene.obstacles, scene.start, scene.goal) == (plain.obstacles, plain.start, plain.goal)
    assert plain.movers == [] and len(scene.movers) == 8
    assert ibsr.Scene.from_toml(scene.to_toml()) == scene
    start, goal = scene.start[:2], scene.goal[:2]
    for k, m in enumerate(scene.movers):
        assert m["speed"] == 0.6 and m["mode"] in ("loop", "bounce")
        assert all(0 <= x <= 12.0 and 0 <= y <= 10.0 for x, y in m["waypoints"])
        reach = m["radius"] if m["shape"] == "disk" else math.hypot(*m["size"]) / 2
        # Over a whole period, never within the clearance of the start or the goal.
        for t in np.linspace(0.0, 60.0, 601):
            x, y = scene.mover_positions(float(t))[k]
            assert math.hypot(x - start[0], y - start[1]) >= reach + 0.6 - 1e-9
            assert math.hypot(x - goal[0], y - goal[1]) >= reach + 0.6 - 1e-9


@pytest.mark.parametrize(
    ("kwargs", "error", "name"),
    [
        ({"movers": -1}, ibsr.InvalidParameterError, "movers"),
        ({"movers": 10_000}, ibsr.InvalidParameterError, "movers"),
        ({"movers": 2.0}, ibsr.InvalidTypeError, "movers"),
        ({"movers": True}, ibsr.InvalidTypeError, "movers"),
        ({"movers": 1, "mover_speed": 0.0}, ibsr.InvalidParameterError, "mover_speed"),
        ({"movers": 1, "mover_speed": math.nan}, ibsr.InvalidParameterError, "mover_speed"),
        ({"movers": 1, "mover_speed": 2.5}, ibsr.InvalidParameterError, "mover_speed"),
    ],
)
def test_bad_generator_mover_arguments_are_typed_errors_naming_them(kwargs, error, name):
    with pytest.raises(error, match=f"`{name}`"):
        ibsr.Scene.generate("scatter", 6.0, 6.0, 0.1, 0, **kwargs)


def test_cli_generates_movers(tmp_path):
    out = tmp_path / "moving.toml"
    r = run_ibsr(
        "scenes", "generate", "maze", "--width", "8", "--height", "6", "--density", "0.8",
        "--seed", "2", "--movers", "3", "--mover-speed", "0.3", "--out", str(out),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    expected = ibsr.Scene.generate("maze", 8.0, 6.0, 0.8, 2, movers=3, mover_speed=0.3)
    assert ibsr.Scene.load(out) == expected
    assert "3 movers" in r.stdout
    r = run_ibsr("scenes", "generate", "maze", "--movers", "-2", "--out", str(tmp_path / "x.toml"))
    assert r.returncode == 2 and "`movers`" in r.stderr and "Traceback" not in r.stderr


def test_a_task_counts_a_collision_with_a_mover():
    # The disk comes from the east along the robot's axis at 0.5 m/s and meets the standing
    # robot's front (0.2105 m ahead of its centre) at t = 3.18 s, within the fourth 1 s step.
    scene = ibsr.Scene.from_toml(OPEN + DISK)
    task = ibsr.Task(scene, "wheels", {"reward": {"penalty_count": "collisions"}})
    task.reset(0)
    stop = 1
    steps = [task.step(stop) for _ in range(6)]
    collisions = [c for *_, c in steps]
    rewards = [r for _, r, *_ in steps]
    assert collisions == [False, False, False, True, True, True]
    assert rewards == [0.0, 0.0, 0.0, -2.0, -10.0, -10.0]
    # The robot was pushed west by the disk.
    assert task.pose[0] < 2.0 - 1.0


@pytest.mark.parametrize("task", ["grid", "wheels"])
def test_envs_on_a_scene_with_movers_pass_check_env(task):
    scene = ibsr.Scene.generate("scatter", 8.0, 8.0, 0.2, 1, movers=4)
    env = gymnasium.make("ibsr/Maze4x4-v0", scene=scene, task=task, render_mode="rgb_array")
    check_env(env.unwrapped)
    frame = env.unwrapped.render()
    assert frame.ndim == 3 and frame.shape[2] == 3


def test_scene_render_draws_movers_at_the_given_time():
    # The disk (radius 0.2 m) starts at (4, 2) and is 1 m west after 2 s.
    scene = ibsr.Scene.from_toml(OPEN + DISK)

    def pixel(frame, x, y):  # 100 px/m, 12 px margin, y up
        return tuple(frame[int(12 + (4.0 - y) * 100), int(12 + x * 100)])

    at_start, later = scene.render(show_cells=False), scene.render(show_cells=False, time=2.0)
    purple = (130, 60, 170)
    assert pixel(at_start, 4.0, 2.0) == purple and pixel(at_start, 3.0, 2.0) != purple
    assert pixel(later, 3.0, 2.0) == purple and pixel(later, 4.0, 2.0) != purple
    with pytest.raises(ibsr.InvalidParameterError, match="`time`"):
        scene.render(time=-1.0)


def test_env_rollouts_with_movers_are_identical_by_seed():
    scene = ibsr.Scene.generate("scatter", 8.0, 8.0, 0.2, 1, movers=4)
    actions = np.random.default_rng(0).integers(0, 9, size=200).tolist()

    def rollout(env, seed):
        obs, info = env.reset(seed=seed)
        trace = [(obs, info["pose"])]
        for a in actions:
            obs, reward, terminated, _truncated, info = env.step(a)
            trace.append((obs, reward, info["pose"], info["sonar"].tolist(), info["collision"]))
            if terminated:
                obs, info = env.reset(seed=seed + 1)
        return trace

    env = gymnasium.make("ibsr/Maze4x4Wheels-v0", scene=scene, noise={"range_std": 0.02})
    first = rollout(env, 5)
    rollout(env, 6)
    assert rollout(env, 5) == first
    fresh = gymnasium.make("ibsr/Maze4x4Wheels-v0", scene=scene, noise={"range_std": 0.02})
    assert rollout(fresh, 5) == first
