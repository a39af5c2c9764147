"""ibsr.Scene: built-in scenes, TOML round trip, validation errors naming file and field."""

import numpy as np
import pytest

import ibsr

VALID = """
name = "tiny"
width = 3.0
height = 2.0
cell_size = 0.5

[start]
x = 0.5
y = 0.5

[goal]
x = 2.5
y = 1.5
radius = 0.3

[[obstacles]]
center = [1.5, 1.0]
size = [0.1, 1.0]
"""


def test_builtin_scenes():
    assert set(ibsr.Scene.builtin_names()) >= {"maze4x4", "scatter6x6"}
    maze = ibsr.Scene.builtin("maze4x4")
    assert (maze.width, maze.height) == (4.0, 4.0)
    assert len(maze.obstacles) == 4
    sizes = sorted(max(o["size"]) for o in maze.obstacles)
    assert sizes == [1.0, 1.0, 1.0, 2.0]
    assert maze.enclosed
    assert len(maze.colliders) == len(maze.obstacles) + 4
    x, y, _ = maze.start
    gx, gy, radius = maze.goal
    assert x < 2.0 and y < 2.0 and gx > 2.0 and gy > 2.0
    assert radius > 0
    scatter = ibsr.Scene.builtin("scatter6x6")
    assert (scatter.width, scatter.height) == (6.0, 6.0)
    assert len(scatter.obstacles) == 5
    assert ibsr.Scene.resolve("maze4x4") == maze


def test_unknown_builtin_names_the_known_ones():
    with pytest.raises(ibsr.SceneError, match="maze4x4"):
        ibsr.Scene.builtin("maze5x5")


def test_toml_round_trip(tmp_path):
    scene = ibsr.Scene.from_toml(VALID)
    assert scene.name == "tiny"
    assert scene.grid_shape == (6, 4)
    assert scene.obstacles == [{"center": (1.5, 1.0), "size": (0.1, 1.0), "angle_deg": 0.0}]
    assert ibsr.Scene.from_toml(scene.to_toml()) == scene
    path = tmp_path / "tiny.toml"
    scene.save(path)
    assert ibsr.Scene.load(path) == scene
    assert ibsr.Scene.resolve(str(path)) == scene
    for name in ibsr.Scene.builtin_names():
        builtin = ibsr.Scene.builtin(name)
        assert ibsr.Scene.from_toml(builtin.to_toml()) == builtin


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (("width = 3.0", "width = -3.0"), "width"),
        (("cell_size = 0.5", "cell_size = 0.0"), "cell_size"),
        (("x = 2.5", "x = 9.5"), "goal"),
        (("size = [0.1, 1.0]", "size = [0.1, -1.0]"), r"obstacles\[0\]"),
        (("center = [1.5, 1.0]", "center = [0.5, 0.5]"), "start"),
        (("radius = 0.3", "radius = 0.3\ncolour = 'red'"), "colour"),
        (("[start]", "[start"), "line"),
    ],
)
def test_invalid_scenes_name_the_field(tmp_path, change, match):
    text = VALID.replace(*change)
    assert text != VALID
    with pytest.raises(ibsr.SceneError, match=match):
        ibsr.Scene.from_toml(text)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ibsr.SceneError, match=r"bad\.toml"):
        ibsr.Scene.load(path)
    with pytest.raises(ValueError):
        ibsr.Scene.load(path)


def test_missing_scene_file(tmp_path):
    with pytest.raises(ibsr.SceneError, match=r"nothing\.toml"):
        ibsr.Scene.load(tmp_path / "nothing.toml")
    with pytest.raises(ibsr.SceneError):
        ibsr.Scene.resolve(str(tmp_path / "nothing.toml"))


def test_render_frame_and_png(tmp_path):
    scene = ibsr.Scene.builtin("maze4x4")
    plain = scene.render()
    assert plain.dtype == np.uint8 and plain.shape == (424, 424, 3)
    small = scene.render(pixels_per_metre=50.0, margin=0)
    assert small.shape == (200, 200, 3)
    trajectory = np.array([[0.75, 0.75], [1.75, 0.75], [1.75, 1.25]])
    drawn = scene.render(robot=(1.75, 1.25, 1.57), sonar=np.full(16, 0.5), trajectory=trajectory)
    assert drawn.shape == plain.shape and not np.array_equal(drawn, plain)
    path = tmp_path / "scene.png"
    scene.save_png(path, trajectory=trajectory)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image

    loaded = matplotlib.image.imread(path)
    assert loaded.shape[:2] == (424, 424)
    expected = scene.render(trajectory=trajectory)
    np.testing.assert_array_equal(np.round(loaded[..., :3] * 255).astype(np.uint8), expected)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"pixels_per_metre": 0.0}, ibsr.InvalidParameterError, "pixels_per_metre"),
        ({"pixels_per_metre": float("nan")}, ibsr.InvalidParameterError, "pixels_per_metre"),
        ({"margin": -1}, ibsr.InvalidParameterError, "margin"),
        ({"margin": 1001}, ibsr.InvalidParameterError, r"`margin` = 1001.*at most 1000"),
        ({"pixels_per_metre": 2000.5}, ibsr.InvalidParameterError, r"\(0, 2000\]"),
        # 4 m at 2000 px/m is 8024² px, beyond 2^24 px: the largest scale that fits is named.
        ({"pixels_per_metre": 2000.0}, ibsr.InvalidParameterError, r"at most 1017\.75"),
        ({"trajectory": np.zeros((4, 3))}, ibsr.ShapeMismatchError, "trajectory"),
        ({"robot": (1.0,)}, ibsr.ShapeMismatchError, "robot"),
        ({"robot": (1.0, 1.0), "sonar": np.ones(15)}, ibsr.ShapeMismatchError, "sonar"),
        ({"sonar": np.ones(16)}, ibsr.InvalidParameterError, "robot"),
    ],
)
def test_render_rejects_bad_arguments(kwargs, error, match):
    with pytest.raises(error, match=match):
        ibsr.Scene.builtin("maze4x4").render(**kwargs)


def test_render_draws_exactly_the_scale_asked_and_fits_only_by_default():
    scene = ibsr.Scene.builtin("maze4x4")
    # A scale given is drawn exactly (4 m x 1000 px/m + 2 x 12 px), as is the limit margin.
    assert scene.render(pixels_per_metre=1000.0).shape == (4024, 4024, 3)
    assert scene.render(pixels_per_metre=10.0, margin=1000).shape == (2040, 2040, 3)
    # The default on a scene too large for 100 px/m: the largest scale that fits 2^24 px.
    text = ibsr.Scene.builtin("maze4x4").to_toml()
    big = ibsr.Scene.from_toml(
        text.replace("width = 4.0", "width = 200.0").replace("height = 4.0", "height = 200.0")
    )
    assert big.width == big.height == 200.0
    frame = big.render(show_cells=False)
    side = frame.shape[0]
    assert frame.shape == (side, side, 3) and side * side <= 2**24
    assert (side + 1) ** 2 > 2**24 - 4 * side  # within a pixel row of the limit: fitted
    with pytest.raises(ibsr.InvalidParameterError, match=r"`pixels_per_metre` = 100.*at most"):
        big.render(pixels_per_metre=100.0, show_cells=False)


def write_ros_map(directory, rows, resolution=0.1):
    """A P5 PGM (0 = occupied, 254 = free) and its map_server YAML."""
    height, width = len(rows), len(rows[0])
    pixels = bytes(0 if ch == "#" else 254 for row in rows for ch in row)
    (directory / "map.pgm").write_bytes(f"P5\n{width} {height}\n255\n".encode() + pixels)
    (directory / "map.yaml").write_text(
        "image: map.pgm\n"
        f"resolution: {resolution}\n"
        "origin: [0.0, 0.0, 0.0]\n"
        "negate: 0\n"
        "occupied_thresh: 0.65\n"
        "free_thresh: 0.196\n"
    )
    return directory / "map.yaml"


def test_ros_map_becomes_a_scene(tmp_path):
    rows = ["." * 30] * 30
    rows = [row[:14] + "##" + row[16:] if 5 <= k < 25 else row for k, row in enumerate(rows)]
    yaml = write_ros_map(tmp_path, rows)
    scene = ibsr.Scene.from_ros_map(yaml, start=(0.5, 1.5, 0.0), goal=(2.5, 1.5))
    assert (scene.width, scene.height) == pytest.approx((3.0, 3.0))
    assert scene.obstacles, "the occupied column must become obstacles"
    # Every obstacle lies within the occupied column x in [1.4, 1.6], y in [0.5, 2.5].
    for o in scene.obstacles:
        (cx, cy), (sx, sy) = o["center"], o["size"]
        assert 1.4 - 1e-9 <= cx - sx / 2 and cx + sx / 2 <= 1.6 + 1e-9
        assert 0.5 - 1e-9 <= cy - sy / 2 and cy + sy / 2 <= 2.5 + 1e-9
    task = ibsr.Task(scene, "grid")
    assert task.n_states == 36
    with pytest.raises(ibsr.SceneError, match="start"):
        ibsr.Scene.from_ros_map(yaml, start=(1.5, 1.5), goal=(2.5, 1.5))
    (tmp_path / "map.yaml").write_text("image: map.pgm\nresolution: -1\n")
    with pytest.raises(ibsr.SceneError, match=r"map\.yaml"):
        ibsr.Scene.from_ros_map(yaml, start=(0.5, 1.5), goal=(2.5, 1.5))
