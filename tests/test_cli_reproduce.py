"""``ibsr reproduce`` / ``ibsr sweep`` / ``ibsr scenes`` end to end, in subprocesses."""

import csv
import json
import math

import matplotlib.image as mpimg
import pytest
from cli_helpers import ibsr

LEARNERS = ["q-sr", "tosl-qbiassr", "tosl-ibsr"]
SCENES = ["maze4x4", "scatter6x6"]
TASK: list[str] = []  # the default task (grid, with physics)


def read_png(path):
    assert path.stat().st_size > 5000, path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200
    # Not a blank canvas: something was drawn.
    assert (img[..., :3].min(axis=2) < 0.9).mean() > 0.01
    return img


def finite(x):
    return x is not None and math.isfinite(x)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    r = ibsr("reproduce", "--quick", *TASK, "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out, r


def test_reproduce_quick_writes_every_promised_file(quick_run):
    out, r = quick_run
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["results"]) == set(SCENES)
    for scene in SCENES:
        assert set(summary["results"][scene]) == set(LEARNERS)
        for learner in LEARNERS:
            s = summary["results"][scene][learner]
            mar = s["mean_average_reward"]
            assert finite(mar["mean"]) and len(mar["ci95"]) == 2
            assert mar["ci95"][0] <= mar["mean"] <= mar["ci95"][1]
            # Rewards of the paper's Eq. 6 lie in [-R, R], R = 10.
            assert -10.0 <= mar["ci95"][0] and mar["ci95"][1] <= 10.0
            assert 0.0 <= s["success_rate"]["mean"] <= 1.0
            for part in ("learner", "simulator", "total"):
                for clock in ("cpu", "wall"):
                    spent = s[f"{clock}_time_per_step_s"][part]
                    assert finite(spent["mean"]) and spent["mean"] > 0.0
            assert (
                s["cpu_time_per_step_s"]["total"]["mean"]
                >= (s["cpu_time_per_step_s"]["simulator"]["mean"])
            )
            assert finite(s["collisions"]["mean"]) and finite(s["path_length"]["mean"])
            fg = s["first_goal_step"]
            assert fg["mean"] is None or 0 <= fg["mean"] < s["steps_per_episode"]
            assert len(s["per_episode"]["final_average_reward"]) == s["episodes"]
    cfg = summary["config"]
    assert cfg["seed"] == 1 and cfg["arguments"]["quick"] is True
    assert summary["environment"]["ibsr"]

    rows = list(csv.DictReader((out / "curves.csv").open()))
    s0 = summary["results"]["maze4x4"]["q-sr"]
    assert len(rows) == len(SCENES) * len(LEARNERS) * s0["episodes"] * s0["steps_per_episode"]
    assert all(math.isfinite(float(row["mean_average_reward"])) for row in rows)
    last = [
        row
        for row in rows
        if row["scene"] == "maze4x4"
        and row["learner"] == "q-sr"
        and int(row["step"]) == s0["steps_per_episode"] - 1
    ]
    # The final point of each episode's curve, averaged over episodes, is the summary figure.
    mean_final = sum(float(row["mean_average_reward"]) for row in last) / len(last)
    assert mean_final == pytest.approx(s0["mean_average_reward"]["mean"], rel=1e-4, abs=1e-4)

    episodes = list(csv.DictReader((out / "episodes.csv").open()))
    assert len(episodes) == len(SCENES) * len(LEARNERS) * s0["n_runs"] * s0["episodes"]

    table = (out / "table.md").read_text()
    assert table.count("\n") == 2 + len(SCENES) * len(LEARNERS)
    assert table in r.stdout  # printed when done

    for scene in SCENES:
        read_png(out / f"fig_mean_average_reward_{scene}.png")
        read_png(out / f"fig_episode_summary_{scene}.png")
        read_png(out / f"fig_trajectory_{scene}.png")
        for learner in LEARNERS:
            read_png(out / f"fig_episodes_{scene}_{learner}.png")


def test_reproduce_progress_goes_to_stderr(quick_run):
    _, r = quick_run
    assert "runs" in r.stderr and "[" in r.stderr
    assert "Traceback" not in r.stderr


def test_reproduce_same_seed_same_results(quick_run, tmp_path):
    out, _ = quick_run
    r = ibsr(
        "reproduce", "--quick", *TASK, "--scenes", "maze4x4", "--learners", "tosl-ibsr",
        "--no-figures", "--threads", "1", "--out", str(tmp_path),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    a = json.loads((out / "summary.json").read_text())["results"]["maze4x4"]["tosl-ibsr"]
    b = json.loads((tmp_path / "summary.json").read_text())["results"]["maze4x4"]["tosl-ibsr"]
    for key in ("mean_average_reward", "success_rate", "first_goal_step", "collisions"):
        assert a[key] == b[key]
    assert a["per_episode"] == b["per_episode"]


def test_reproduce_unknown_learner_or_scene_fails_clearly(tmp_path):
    r = ibsr("reproduce", "--quick", "--learners", "sarsa-x", "--out", str(tmp_path))
    assert r.returncode != 0 and "sarsa-x" in r.stderr and "Traceback" not in r.stderr
    r = ibsr("reproduce", "--quick", "--scenes", "nowhere", "--out", str(tmp_path))
    assert r.returncode != 0 and "nowhere" in r.stderr and "Traceback" not in r.stderr
    r = ibsr("reproduce", "--quick", "--task-param", "rewrd=1", "--out", str(tmp_path))
    assert r.returncode != 0 and "rewrd" in r.stderr and "Traceback" not in r.stderr
    # Nothing ran: the errors come before the first run, so no results were written.
    assert not (tmp_path / "summary.json").exists()


def test_sweep_quick_writes_table_and_figures(tmp_path):
    r = ibsr(
        "sweep", "--quick", *TASK, "--scenes", "maze4x4", "--param", "heuristic_weight=0,5",
        "--param", "selection=sample,argmax", "--set", "lambda=0.5", "--out", str(tmp_path),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "sweep.csv").open()))
    assert len(rows) == 4
    assert {(row["heuristic_weight"], row["selection"]) for row in rows} == {
        ("0", "sample"), ("0", "argmax"), ("5", "sample"), ("5", "argmax"),
    }  # fmt: skip
    for row in rows:
        lo, m, hi = (float(row[f"mean_average_reward_{k}"]) for k in ("ci95_lo", "mean", "ci95_hi"))
        assert lo <= m <= hi
    assert all(row["lambda"] == "0.5" for row in rows)
    data = json.loads((tmp_path / "sweep.json").read_text())
    assert len(data["rows"]) == 4
    assert data["config"]["learner"]["lambda"] == 0.5
    assert {r["params"]["heuristic_weight"] for r in data["rows"]} == {0, 5}
    runs = list(csv.DictReader((tmp_path / "sweep_episodes.csv").open()))
    assert len(runs) == 4 * 2 * 2  # combinations x runs x episodes (--quick)
    read_png(tmp_path / "sensitivity_heuristic_weight.png")
    read_png(tmp_path / "sensitivity_selection.png")


def test_sweep_unknown_parameter_fails_before_running(tmp_path):
    r = ibsr("sweep", "--quick", "--param", "heuristic_wieght=0,5", "--out", str(tmp_path))
    assert r.returncode != 0
    assert "heuristic_wieght" in r.stderr and "Traceback" not in r.stderr


def test_scenes_lists_and_draws(tmp_path):
    r = ibsr("scenes")
    assert r.returncode == 0
    for scene in SCENES:
        assert scene in r.stdout
    r = ibsr("scenes", "--show", "maze4x4")
    assert r.returncode == 0 and "[goal]" in r.stdout
    r = ibsr("scenes", "--draw", str(tmp_path))
    assert r.returncode == 0
    for scene in SCENES:
        read_png(tmp_path / f"scene_{scene}.png")


def reproduce_on_scene_file(tmp_path, file_name, *args):
    """``ibsr reproduce --quick`` on a copy of maze4x4 saved as ``file_name``."""
    import ibsr as pkg

    scene_file = tmp_path / file_name
    scene_file.write_text(pkg.Scene.builtin("maze4x4").to_toml())
    out = tmp_path / "out"
    r = ibsr("reproduce", "--quick", "--scenes", str(scene_file), *args, "--out", str(out))
    assert r.returncode == 0, r.stderr
    return scene_file, out


def test_reproduce_on_a_scene_file_labels_it_by_its_stem(tmp_path):
    scene_file, out = reproduce_on_scene_file(
        tmp_path, "office.toml", "--learners", "tosl-ibsr", "--runs", "3"
    )
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["results"]) == ["office"]
    # --runs given explicitly wins over --quick's 2 runs; --quick still shortens the rest.
    s = summary["results"]["office"]["tosl-ibsr"]
    assert (s["n_runs"], s["episodes"], s["steps_per_episode"]) == (3, 2, 300)
    assert len(s["run_seeds"]) == 3 and len(set(s["run_seeds"])) == 3
    assert summary["config"]["arguments"]["scenes"] == [str(scene_file)]
    read_png(out / "fig_trajectory_office.png")


def test_reproduce_on_a_scene_named_with_a_comma_keeps_every_csv_column(tmp_path):
    _, out = reproduce_on_scene_file(
        tmp_path, "my,scene.toml", "--learners", "q-sr", "--no-figures"
    )
    with (out / "curves.csv").open(newline="") as f:
        curves = list(csv.DictReader(f))
    assert len(curves) == 2 * 300  # --quick: 2 episodes x 300 steps
    assert {row["scene"] for row in curves} == {"my,scene"}
    assert {row["learner"] for row in curves} == {"q-sr"}
    assert [row["step"] for row in curves[:3]] == ["0", "1", "2"]
    assert all(None not in row and math.isfinite(float(row["ci95_hi"])) for row in curves)
    with (out / "episodes.csv").open(newline="") as f:
        episodes = list(csv.DictReader(f))
    assert {row["scene"] for row in episodes} == {"my,scene"}
    assert {row["episode"] for row in episodes} == {"0", "1"}
    # Every file the run wrote is complete: no temporary file is left next to them.
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]
