"""ibsr.Scene: built-in scenes, TOML round trip, validation errors naming file and field."""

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
