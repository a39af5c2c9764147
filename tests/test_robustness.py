"""``ibsr.experiment.robustness``: the plan against a hand-written one, a tiny study end to
end against the native core run directly, resume after an interruption, determinism, and
bad input."""

from __future__ import annotations

import io
import json
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ibsr
from ibsr import _core, experiment
from ibsr.experiment import RobustnessArgs, RunStore
from ibsr.experiment.robustness_plan import (
    BASE,
    LEARNERS,
    MOVERS_LEVELS,
    plan,
)

# A study of 3 points (the base, MCL, the densest scene) x 4 learners x 4 runs of 2 x 40
# steps: a few seconds.
TINY: dict[str, Any] = {
    "factors": ("pose_source", "density"),
    "level": ("pose_source=truth,mcl", "density=0.3"),
    "runs": 4,
    "episodes": 2,
    "steps": 40,
    "bootstrap": 200,
    "threads": 2,
}
TINY_POINTS = ("truth_a0_d0.1_m0", "mcl_a0.005_d0.1_m0", "truth_a0_d0.3_m0")


def tiny(out: Path, **changes: Any) -> RobustnessArgs:
    return RobustnessArgs(**{**TINY, **changes, "out": str(out)})


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("robustness")
    result = experiment.robustness(tiny(out), stream=io.StringIO())
    return out, result


def test_the_plan_is_one_factor_at_a_time_around_the_base():
    # Written out by hand from docs/robustness.md, not from the module's tables.
    base = {"pose_source": "truth", "alpha": 0.0, "density": 0.1, "movers": 0}

    def at(**changes):
        return {**base, **changes}

    expected = [
        *(
            ("odometry_noise", a, at(pose_source="odometry", alpha=a))
            for a in (0.0, 0.001, 0.005, 0.02, 0.05)
        ),
        ("pose_source", "truth", base),
        ("pose_source", "odometry", at(pose_source="odometry", alpha=0.005)),
        ("pose_source", "mcl", at(pose_source="mcl", alpha=0.005)),
        *(("density", d, at(density=d)) for d in (0.05, 0.1, 0.2, 0.3)),
        *(("movers", n, at(movers=n)) for n in (0, 2, 5, 10)),
    ]
    got = [(p.factor, p.level, p.point.describe()) for p in plan()]
    assert got == expected
    assert BASE.describe() == base
    # The movers levels are the issue's.
    assert MOVERS_LEVELS == (0, 2, 5, 10)
    # Shared points run once: the base is the truth level and the density 0.1 level, the
    # odometry at 0.005 is shared by two factors.
    distinct = {p.point.key for p in plan()}
    assert len(distinct) == 5 + 1 + 3 + 3 + 1
    assert LEARNERS == ("q-sr", "tosl-qbiassr", "tosl-ibsr", "tosl-ibsr-alpha0")


def test_each_point_configures_the_task_as_its_levels_say():
    points = {(p.factor, p.level): p.point for p in plan()}
    assert points[("pose_source", "truth")].task_params() == {}
    assert points[("pose_source", "mcl")].task_params() == {
        "pose_source": "mcl",
        "odometry": {"alpha": [0.005] * 4},
    }
    assert points[("odometry_noise", 0.02)].task_params() == {
        "pose_source": "odometry",
        "odometry": {"alpha": [0.02] * 4},
    }
    # The native core accepts each configuration as it is.
    for point in points.values():
        config = ibsr.Task("maze4x4", "grid", point.task_params() or None).config
        assert config["pose_source"] == point.pose_source
        assert config["odometry"]["alpha"] == [point.alpha] * 4


def test_the_tiny_study_writes_every_file(study):
    out, result = study
    for name in ("study.json", "robustness.json", "robustness.md", "robustness.csv"):
        assert (out / name).is_file(), name
    for metric in ("success_rate", "first_goal_step", "collisions", "localisation_error"):
        assert (out / "figures" / f"fig_{metric}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "INCOMPLETE").exists()
    assert sorted(p.name for p in (out / "stores").iterdir()) == sorted(TINY_POINTS)
    assert sorted(p.name for p in (out / "scenes").iterdir()) == [
        "scatter_d0.1_m0.toml",
        "scatter_d0.3_m0.toml",
    ]
    assert set(result.document["points"]) == set(TINY_POINTS)


def test_the_scene_of_a_level_is_the_generators_with_the_fixed_seed(study):
    out, _ = study
    for density in (0.1, 0.3):
        expected = ibsr.Scene.generate("scatter", 6.0, 6.0, density, 7)
        written = ibsr.Scene.load(out / "scenes" / f"scatter_d{density:g}_m0.toml")
        assert written.to_toml() == expected.to_toml()
    denser = ibsr.Scene.load(out / "scenes" / "scatter_d0.3_m0.toml")
    base = ibsr.Scene.load(out / "scenes" / "scatter_d0.1_m0.toml")
    assert len(denser.obstacles) > len(base.obstacles)


def _stored_episodes(store_dir: Path) -> dict[str, list[dict[str, Any]]]:
    """Every learner's per-episode lists, read from the store with sqlite3 alone."""
    db = sqlite3.connect(store_dir / "runs.sqlite")
    rows = db.execute(
        "SELECT c.learner, u.episodes FROM units u JOIN conditions c ON c.id = u.condition "
        "ORDER BY c.id, u.run"
    ).fetchall()
    db.close()
    out: dict[str, list[dict[str, Any]]] = {}
    for learner, episodes in rows:
        out.setdefault(learner, []).append(json.loads(episodes))
    return out


def test_the_metrics_are_those_of_the_stored_episodes_within_their_bounds(study):
    out, _ = study
    doc = json.loads((out / "robustness.json").read_text())
    for name in TINY_POINTS:
        stored = _stored_episodes(out / "stores" / name)
        assert set(stored) == set(LEARNERS)
        for learner, runs in stored.items():
            m = doc["points"][name]["learners"][learner]
            success = np.mean([np.mean(r["reached_goal"]) for r in runs])
            assert m["success_rate"]["mean"] == pytest.approx(success, abs=1e-12)
            collisions = np.mean([np.mean(r["collisions"]) for r in runs])
            assert m["collisions"]["mean"] == pytest.approx(collisions, abs=1e-12)
            for metric in ("success_rate", "collisions", "first_goal_step"):
                s = m[metric]
                if s["mean"] is None:
                    continue
                lo, hi = s["ci95"]
                assert lo <= s["mean"] <= hi
            assert 0.0 <= m["success_rate"]["ci95"][0] <= m["success_rate"]["ci95"][1] <= 1.0
            if m["first_goal_step"]["mean"] is not None:
                assert 0 <= m["first_goal_step"]["mean"] < TINY["steps"]
            estimated = name.startswith("mcl")
            assert ("localisation_error" in m) == estimated
            if estimated:
                errors = np.mean([np.mean(r["localisation_error"]) for r in runs])
                assert m["localisation_error"]["mean"] == pytest.approx(errors, abs=1e-12)
                assert m["localisation_error"]["mean"] > 0.0
        # The advantages, run by run from the same stored episodes.
        rate = {lr: np.array([np.mean(r["reached_goal"]) for r in stored[lr]]) for lr in stored}
        adv = doc["points"][name]["advantage"]
        control = adv["over_alpha0"]["success_rate"]
        assert control["against"] == "tosl-ibsr-alpha0"
        expected = np.mean(rate["tosl-ibsr"] - rate["tosl-ibsr-alpha0"])
        assert control["mean"] == pytest.approx(expected, abs=1e-12)
        assert -1.0 <= control["ci95"][0] <= control["mean"] <= control["ci95"][1] <= 1.0
        best = max(("q-sr", "tosl-qbiassr"), key=lambda lr: rate[lr].mean())
        if rate["q-sr"].mean() != rate["tosl-qbiassr"].mean():
            assert adv["over_best_baseline"]["success_rate"]["against"] == best
        worse = adv["over_best_baseline"]["success_rate"]["against"]
        expected = np.mean(rate["tosl-ibsr"] - rate[worse])
        assert adv["over_best_baseline"]["success_rate"]["mean"] == pytest.approx(expected)
        # Collisions: positive when TOSL-iBSR collides less.
        hits = {lr: np.array([np.mean(r["collisions"]) for r in stored[lr]]) for lr in stored}
        expected = np.mean(hits["tosl-ibsr-alpha0"] - hits["tosl-ibsr"])
        assert adv["over_alpha0"]["collisions"]["mean"] == pytest.approx(expected, abs=1e-12)


def test_the_stored_runs_are_the_native_cores_runs_of_the_points_configuration(study):
    out, _ = study
    config = json.loads((out / "study.json").read_text())
    mcl = config["points"]["mcl_a0.005_d0.1_m0"]
    records = _core.run_experiment(
        str(out / "scenes" / "scatter_d0.1_m0.toml"),
        "grid",
        "tosl-ibsr",
        n_runs=TINY["runs"],
        seed=1,
        episodes=TINY["episodes"],
        steps=TINY["steps"],
        task_params={"pose_source": "mcl", "odometry": {"alpha": [0.005] * 4}},
        record_trajectory=False,
    )
    stored = _stored_episodes(out / "stores" / "mcl_a0.005_d0.1_m0")["tosl-ibsr"]
    for record, episodes in zip(records, stored, strict=True):
        assert episodes["reached_goal"] == [bool(v) for v in record["reached_goal"]]
        assert episodes["localisation_error"] == [float(v) for v in record["localisation_error"]]
    assert mcl["task_config"]["pose_source"] == "mcl"


def test_the_csv_holds_every_metric_of_every_level_and_learner(study):
    out, _ = study
    lines = (out / "robustness.csv").read_text().splitlines()
    assert lines[0] == "factor,level,point,learner,metric,mean,ci95_lo,ci95_hi,n"
    rows = [line.split(",") for line in lines[1:]]
    # 3 levels (2 of pose_source, 1 of density) x 4 learners x 3 metrics, the localisation
    # error of the MCL level's 4 learners, and 2 advantages of 3 metrics per level.
    assert len(rows) == 3 * 4 * 3 + 4 + 3 * 2 * 3
    assert {r[0] for r in rows} == {"pose_source", "density"}
    text = (out / "robustness.md").read_text()
    for learner in LEARNERS:
        assert f"| {learner} |" in text


def test_report_rebuilds_the_same_files_from_the_stores(study):
    out, _ = study
    before = {n: (out / n).read_bytes() for n in ("robustness.json", "robustness.csv")}
    experiment.report(out, figures=False, stream=io.StringIO())
    assert {n: (out / n).read_bytes() for n in before} == before
    assert not (out / "INCOMPLETE").exists()


def _results(out: Path) -> dict[str, list[tuple[Any, ...]]]:
    """Every store's results, its conditions' scene named by file name (the stores name
    the scene files of their own directory)."""
    results = {}
    for store_dir in sorted((out / "stores").iterdir()):
        with RunStore.open(store_dir) as store:
            rows = []
            for key, *rest in store.results():
                condition = json.loads(key)
                condition["scene"] = Path(condition["scene"]).name
                rows.append((json.dumps(condition, sort_keys=True), *rest))
            results[store_dir.name] = rows
    return results


def test_same_seed_same_results_bit_for_bit_and_another_seed_differs(study, tmp_path):
    out, _ = study
    again = tmp_path / "again"
    experiment.robustness(tiny(again, no_figures=True), stream=io.StringIO())
    for name in ("robustness.json", "robustness.csv"):
        assert (again / name).read_bytes() == (out / name).read_bytes(), name
    assert _results(again) == _results(out)
    other = tmp_path / "other"
    experiment.robustness(tiny(other, seed=2, no_figures=True), stream=io.StringIO())
    assert _results(other) != _results(out)


def test_a_second_run_on_the_directory_resumes_and_runs_nothing(study):
    out, _ = study
    before = _results(out)
    units = {d.name: RunStore.open(d).count_units() for d in (out / "stores").iterdir()}
    experiment.robustness(tiny(out, no_figures=True), stream=io.StringIO())
    assert _results(out) == before
    for d in (out / "stores").iterdir():
        with RunStore.open(d) as store:
            assert store.count_units() == units[d.name]


def test_an_interrupted_study_resumes_to_the_same_stores(study, tmp_path):
    out, _ = study
    resumed = tmp_path / "interrupted"
    # One run per chunk on one thread, so that the study is still running when interrupted.
    options = [
        "robustness", "--factors", "pose_source", "density", "--level",
        "pose_source=truth,mcl", "--level", "density=0.3", "--runs", str(TINY["runs"]),
        "--episodes", "2", "--steps", "40", "--bootstrap", "200", "--threads", "1",
        "--chunk-runs", "1", "--out", str(resumed),
    ]  # fmt: skip
    proc = subprocess.Popen(
        [sys.executable, "-m", "ibsr", *options],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 600
        # Interrupt once the second point's store exists (a store appears whole, tables and
        # configuration at once): the first point is complete, and all 16 of the second's
        # units are still to run, the margin for this poll on a busy machine.
        second = resumed / "stores" / TINY_POINTS[1] / "runs.sqlite"
        while not second.exists():
            assert proc.poll() is None, "the study ended before it was interrupted"
            assert time.monotonic() < deadline, "the second point never started"
            time.sleep(0.005)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130 and "interrupted" in err
    assert (resumed / "INCOMPLETE").exists()
    assert not (resumed / "robustness.json").exists()
    assert _count(second) < TINY["runs"] * len(LEARNERS), "the interrupt came too late"
    experiment.robustness(tiny(resumed, threads=1, chunk_runs=1), stream=io.StringIO())
    assert not (resumed / "INCOMPLETE").exists()
    assert _results(resumed) == _results(out)
    assert (resumed / "robustness.json").read_bytes() == (out / "robustness.json").read_bytes()


def _count(db_path: Path) -> int:
    try:
        db = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True, timeout=5)
        try:
            return int(db.execute("SELECT COUNT(*) FROM units").fetchone()[0])
        finally:
            db.close()
    except sqlite3.OperationalError:
        return 0  # the store is being created


def test_resuming_after_a_scene_file_was_edited_is_refused(tmp_path):
    out = tmp_path / "edited"
    args = tiny(out, factors=("density",), level=("density=0.05",), runs=1, no_figures=True)
    experiment.robustness(args, stream=io.StringIO())
    scene = out / "scenes" / "scatter_d0.05_m0.toml"
    scene.write_text(scene.read_text() + "\n# moved a stick\n")
    with pytest.raises(ValueError, match="not the scene the study generated"):
        experiment.robustness(args, stream=io.StringIO())


def test_resuming_with_other_options_names_what_differs(study):
    out, _ = study
    with pytest.raises(experiment.ConfigMismatchError, match=r"arguments\.episodes"):
        experiment.robustness(tiny(out, episodes=3), stream=io.StringIO())


@pytest.mark.parametrize(
    ("changes", "error", "message"),
    [
        ({"factors": ("wind",)}, ibsr.ConfigError, "unknown factor 'wind'"),
        ({"factors": ()}, ibsr.ConfigError, "at least one factor"),
        ({"factors": ("density", "density")}, ibsr.ConfigError, "twice"),
        ({"level": ("density=0.15",)}, ibsr.ConfigError, "no level '0.15'"),
        ({"level": ("pose_source=gps",)}, ibsr.ConfigError, "no level 'gps'"),
        ({"level": ("density",)}, ibsr.ConfigError, "expected FACTOR=LEVEL"),
        ({"level": ("density=0.1,0.1",)}, ibsr.ConfigError, "twice"),
        (
            {"factors": ("density",), "level": ("pose_source=mcl",)},
            ibsr.ConfigError,
            "not in --factors",
        ),
        ({"runs": -1}, ibsr.InvalidParameterError, "--runs must be at least 1, got -1"),
        ({"runs": 0}, ibsr.InvalidParameterError, "--runs must be at least 1, got 0"),
        ({"runs": 1.5}, ibsr.InvalidTypeError, "--runs must be an integer"),
        ({"steps": 0}, ibsr.InvalidParameterError, "--steps must be at least 1"),
        (
            {"episodes": 10**9},
            ibsr.InvalidParameterError,
            "`--episodes` = 1000000000: must be at most",
        ),
        ({"seed": -1}, ibsr.ConfigError, "--seed must be in"),
        ({"backend": "slurm"}, ibsr.ConfigError, "unknown backend 'slurm'"),
        ({"threads": 0}, ibsr.InvalidParameterError, "--threads must be at least 1"),
    ],
)
def test_bad_input_is_an_ibsr_error_naming_it_and_creates_nothing(
    changes, error, message, tmp_path
):
    out = tmp_path / "never"
    with pytest.raises(error, match=message.replace("(", r"\(").replace("*", r"\*")) as e:
        experiment.robustness(tiny(out, **changes), stream=io.StringIO())
    assert isinstance(e.value, ibsr.IbsrError)
    assert not out.exists()


def test_a_movers_level_outside_the_list_is_refused_by_name(tmp_path):
    with pytest.raises(ibsr.ConfigError, match="no level '3'"):
        experiment.robustness(tiny(tmp_path, level=("movers=3",)), stream=io.StringIO())
    assert not tmp_path.joinpath("robustness.json").exists()
