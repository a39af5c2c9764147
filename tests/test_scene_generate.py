"""ibsr.Scene.generate and ``ibsr scenes generate``: generated scatter, maze and office scenes
from Python and the command line (docs/design.md §5)."""

import math

import pytest
from cli_helpers import ibsr as run_ibsr

import ibsr


@pytest.mark.parametrize("kind", ["scatter", "maze", "office"])
def test_same_arguments_same_scene_and_the_file_round_trips(kind, tmp_path):
    a = ibsr.Scene.generate(kind, 12.0, 8.0, 0.6, seed=5)
    assert a == ibsr.Scene.generate(kind, 12.0, 8.0, 0.6, seed=5)
    assert a != ibsr.Scene.generate(kind, 12.0, 8.0, 0.6, seed=6)
    assert (a.width, a.height, a.enclosed, a.cell_size) == (12.0, 8.0, True, 0.5)
    path = tmp_path / "g.toml"
    a.save(path)
    assert ibsr.Scene.load(path) == a
    # Start and goal lie in the area, the goal a disk of the paper's radius; the robot can
    # be put at the start (a task builds).
    (sx, sy, _), (gx, gy, gr) = a.start, a.goal
    assert 0 < sx < 12 and 0 < sy < 8 and 0 < gx < 12 and 0 < gy < 8 and gr == 0.5
    ibsr.Task(a, "grid").reset(0)


def test_scatter_density_is_sticks_per_square_metre():
    # Up to two sticks per m² (density 1): round(density * 2 * area).
    scene = ibsr.Scene.generate("scatter", 10.0, 5.0, 0.3, seed=1)
    assert len(scene.obstacles) == round(0.3 * 2 * 50)
    sizes = {tuple(sorted(o["size"])) for o in scene.obstacles}
    assert sizes <= {(0.1, 0.5), (0.1, 1.0)}


@pytest.mark.parametrize(
    ("args", "kwargs", "name"),
    [
        (("scatter", math.nan, 6.0, 0.1), {}, "width"),
        (("scatter", 6.0, -6.0, 0.1), {}, "height"),
        (("maze", 1e9, 6.0, 0.1), {}, "width"),
        (("office", 6.0, 6.0, 1.5), {}, "density"),
        (("office", 6.0, 6.0, math.inf), {}, "density"),
        (("maze", 6.0, 6.0, 0.5), {"cell_size": 0.0}, "cell_size"),
        (("forest", 6.0, 6.0, 0.5), {}, "kind"),
    ],
)
def test_bad_arguments_are_typed_errors_naming_them(args, kwargs, name):
    with pytest.raises(ibsr.InvalidParameterError, match=f"`{name}`"):
        ibsr.Scene.generate(*args, **kwargs)


def test_an_impassable_density_is_a_scene_error():
    with pytest.raises(ibsr.SceneError, match="no passable scatter"):
        ibsr.Scene.generate("scatter", 10.0, 10.0, 1.0, seed=0, reserve_route=False)
    # A negative seed is out of range (it was a bare OverflowError).
    with pytest.raises(ibsr.InvalidParameterError, match=r"`seed` = -1"):
        ibsr.Scene.generate("scatter", 6.0, 6.0, 0.1, seed=-1)
    assert ibsr.Scene.generated_kinds() == ["scatter", "maze", "office"]


def test_cli_writes_the_scene_the_api_generates(tmp_path):
    out = tmp_path / "office.toml"
    r = run_ibsr(
        "scenes", "generate", "office", "--width", "20", "--height", "12", "--density", "0.5",
        "--seed", "7", "--out", str(out),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    expected = ibsr.Scene.generate("office", 20.0, 12.0, 0.5, seed=7)
    assert ibsr.Scene.load(out) == expected
    assert str(out) in r.stdout and f"{len(expected.obstacles)} obstacles" in r.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["forest"], "invalid choice: 'forest'"),
        (["maze", "--width", "nan"], "`width`"),
        (["scatter", "--density", "-0.5"], "`density`"),
        (["scatter", "--width", "10", "--height", "10", "--density", "1", "--anywhere"],
         "lower the density"),
        (["maze", "--no-out"], "unrecognized arguments"),
    ],
)  # fmt: skip
def test_cli_bad_arguments_fail_clearly(args, message, tmp_path):
    r = run_ibsr("scenes", "generate", *args, "--out", str(tmp_path / "s.toml"))
    assert r.returncode == 2 and message in r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "s.toml").exists()


def test_cli_requires_an_output_file():
    r = run_ibsr("scenes", "generate", "maze")
    assert r.returncode == 2 and "--out FILE.toml is required" in r.stderr
