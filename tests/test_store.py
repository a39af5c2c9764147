"""The run store: exact round trip of run records, config checks, chunking, reports, errors."""

from __future__ import annotations

import dataclasses
import io
import sqlite3
import sys

import numpy as np
import pytest
from store_helpers import export_files, same_files, tiny_args, unit_results

import ibsr
from ibsr import _core, experiment
from ibsr.cli import main
from ibsr.experiment import (
    Chunk,
    ConditionSpec,
    ConfigMismatchError,
    LocalBackend,
    Protocol,
    RunProgress,
    RunStore,
    StudyError,
    UnitError,
    plan_chunks,
)
from ibsr.experiment.store import config_differences, decode_run, encode_run


def test_first_run_gives_that_part_of_the_whole_batch():
    whole = _core.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=6, seed=9, steps=200)
    part = _core.run_experiment(
        "maze4x4", "gridworld", "q-sr", n_runs=2, first_run=4, seed=9, steps=200
    )
    for a, b in zip(whole[4:], part, strict=True):
        assert a["seed"] == b["seed"]
        np.testing.assert_array_equal(a["rewards"], b["rewards"])
    with pytest.raises(ibsr.InvalidParameterError, match="first_run"):
        _core.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=1, first_run=-1, seed=1)


@pytest.mark.parametrize("trajectory", [True, False])
def test_a_stored_run_decodes_to_exactly_the_native_record(trajectory):
    (record,) = _core.run_experiment(
        "scatter6x6", "grid", "tosl-ibsr", n_runs=1, seed=3, episodes=2, steps=400,
        record_trajectory=trajectory,
    )  # fmt: skip
    decoded = decode_run(encode_run(0, record))
    for name in ("rewards", "average_reward", "reached_goal", "first_goal_step", "collisions",
                 "path_length", "traps"):  # fmt: skip
        np.testing.assert_array_equal(decoded[name], record[name], err_msg=name)
        assert np.asarray(decoded[name]).dtype.kind == np.asarray(record[name]).dtype.kind
    times = ("cpu_learner_s", "cpu_env_s", "cpu_total_s", "wall_learner_s", "wall_env_s")
    for name in ("seed", "steps", *times, "wall_total_s"):
        assert decoded[name] == record[name], name
    if trajectory:
        # Only the last episode is kept: the figure draws it.
        np.testing.assert_array_equal(decoded["trajectory"][0], record["trajectory"][-1])
    else:
        assert decoded["trajectory"] is None


def test_a_record_whose_curve_is_not_the_running_mean_is_refused():
    (record,) = _core.run_experiment("maze4x4", "gridworld", "q-sr", n_runs=1, seed=1, steps=50)
    record = dict(record, average_reward=record["average_reward"] + 1e-12)
    with pytest.raises(ValueError, match="running mean"):
        encode_run(0, record)


def test_config_differences_name_every_changed_leaf():
    old = {"arguments": {"seed": 1, "scenes": ["a"]}, "task_config": {"reward": {"k": 1}}}
    new = {"arguments": {"seed": 2, "scenes": ["a"]}, "task_config": {"reward": {"k": 1}}}
    assert config_differences(old, new) == ["arguments.seed"]
    assert config_differences(old, {**new, "extra": 0}) == ["arguments.seed", "extra"]


def test_results_do_not_depend_on_chunking_or_threads(tmp_path):
    runs = {}
    for chunk, threads in ((1, 2), (3, 1), (5, 2)):
        out = tmp_path / f"c{chunk}t{threads}"
        experiment.reproduce(
            tiny_args(out, chunk_runs=chunk, threads=threads), stream=io.StringIO()
        )
        runs[out] = unit_results(out)
    (first, rows), *others = runs.items()
    assert len(rows) == 2 * 2 * 5
    for out, other in others:
        assert other == rows
        same_files(first, out)


def test_report_rebuilds_identical_files_from_the_store(tmp_path):
    experiment.reproduce(tiny_args(tmp_path), stream=io.StringIO())

    def files():
        return {p.name: p for p in tmp_path.iterdir() if not p.name.startswith("runs.sqlite")}

    before = {name: p.read_bytes() for name, p in files().items()}
    assert set(before) == export_files("summary.json", "table.md", "curves.csv", "episodes.csv")
    for p in files().values():
        p.unlink()
    assert main(["report", str(tmp_path), "--no-figures"]) == 0
    after = {name: p.read_bytes() for name, p in files().items()}
    assert after == before  # CPU times included: they are read from the store too


def test_a_store_is_never_overwritten_and_resume_checks_the_configuration(tmp_path, capsys):
    args = tiny_args(tmp_path)
    experiment.reproduce(args, stream=io.StringIO())
    with pytest.raises(ValueError, match=r"already holds a run store.*--resume"):
        experiment.reproduce(args, stream=io.StringIO())
    changed = dataclasses.replace(args, out=None, resume=str(tmp_path), seed=2, steps=200)
    with pytest.raises(ConfigMismatchError) as e:
        experiment.reproduce(changed, stream=io.StringIO())
    assert e.value.keys == ["arguments.seed", "arguments.steps", "seed"]
    assert "arguments.seed, arguments.steps, seed" in str(e.value)
    # The command line reports it in one line, naming the keys.
    code = main(["reproduce", "--resume", str(tmp_path), "--task", "gridworld", "--seed", "2"])
    assert code == 2
    err = capsys.readouterr().err
    assert "cannot resume" in err and "differs in arguments.bootstrap" in err
    # Resuming a complete store runs nothing and rewrites the same files.
    again = experiment.reproduce(
        dataclasses.replace(args, out=None, resume=str(tmp_path)), stream=io.StringIO()
    )
    assert len(again.conditions) == 4
    with pytest.raises(FileNotFoundError, match="no run store"):
        experiment.report(tmp_path / "nowhere")


def test_resume_runs_only_the_missing_units(tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    experiment.reproduce(tiny_args(full), stream=io.StringIO())
    experiment.reproduce(tiny_args(part), stream=io.StringIO())
    # Take out some units, as if the study had been interrupted.
    db = sqlite3.connect(part / "runs.sqlite")
    with db:
        db.execute("DELETE FROM units WHERE (condition = 1 AND run >= 2) OR condition = 4")
    db.close()
    with pytest.raises(ValueError, match=r"lacks runs \[2, 3, 4\].*--resume"):
        experiment.report(part)
    experiment.reproduce(
        dataclasses.replace(tiny_args(None), resume=str(part)), stream=io.StringIO()
    )
    assert unit_results(part) == unit_results(full)
    same_files(full, part)
    db = sqlite3.connect(part / "runs.sqlite")
    sessions = db.execute("SELECT backend, units FROM sessions ORDER BY id").fetchall()
    db.close()
    assert sessions == [("local", 20), ("local", 3 + 5)]


def test_sweep_writes_its_store_and_reports_from_it(tmp_path):
    args = experiment.SweepArgs(
        param=("heuristic_weight=0,5",), task="gridworld", runs=3, episodes=2, steps=200,
        scenes=("maze4x4",), bootstrap=50, no_figures=True, out=str(tmp_path),
    )  # fmt: skip
    result = experiment.sweep(args, stream=io.StringIO())
    assert [r["params"] for r in result.rows] == [{"heuristic_weight": 0}, {"heuristic_weight": 5}]
    before = (tmp_path / "sweep.csv").read_bytes()
    (tmp_path / "sweep.csv").unlink()
    experiment.report(tmp_path, figures=False, stream=io.StringIO())
    assert (tmp_path / "sweep.csv").read_bytes() == before
    with pytest.raises(ValueError, match="holds a 'sweep' experiment"):
        experiment.reproduce(
            dataclasses.replace(tiny_args(None), resume=str(tmp_path)), stream=io.StringIO()
        )


def test_an_error_inside_a_run_names_its_unit_and_keeps_the_finished_ones(tmp_path):
    good = ConditionSpec("maze4x4", "gridworld", "q-sr")
    # A parameter the learner rejects: the experiment commands check it before any run, so
    # here the chunk is made by hand to fail inside the native core.
    bad = ConditionSpec("maze4x4", "gridworld", "q-sr", {"lambda": 7.0})
    protocol = Protocol(4, 1, 1, 100, "latch", {}, False)
    chunks = [Chunk(1, good, 0, 2), Chunk(2, bad, 0, 2), Chunk(1, good, 2, 2)]
    done = []
    with RunProgress(6, None) as bar, pytest.raises(UnitError) as e:
        for chunk, rows in LocalBackend(threads=1).run(protocol, chunks, bar):
            done.append((chunk, [r["run"] for r in rows]))
    assert "maze4x4 / q-sr lambda=7.0, runs 0-1 failed" in str(e.value)
    assert isinstance(e.value.cause, ibsr.IbsrError)
    assert done == [(chunks[0], [0, 1])]  # one thread: the third chunk never started


def test_ray_backend_without_ray_names_the_extra(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(StudyError, match=r"pip install 'ibsr\[ray\]'"):
        experiment.reproduce(tiny_args(tmp_path, backend="ray"), stream=io.StringIO())
    assert not (tmp_path / "runs.sqlite").exists()  # it failed before anything was made


def test_a_progress_bar_counts_running_and_failed_units():
    log = io.StringIO()
    with RunProgress(10, log, done=4) as bar:
        bar.started(3)
        bar.finished(2)
        bar.failed(1)
    last = log.getvalue().splitlines()[-1]
    assert "6/10" in last and "running 0, failed 1" in last


def test_the_store_is_sqlite_in_wal_mode_with_its_configuration(tmp_path):
    experiment.reproduce(tiny_args(tmp_path), stream=io.StringIO())
    with RunStore.open(tmp_path) as store:
        assert store.experiment == "reproduce"
        assert store.config["arguments"]["runs"] == 5
        assert len(store.config_hash) == 64
        assert store.count_units() == 20
    db = sqlite3.connect(tmp_path / "runs.sqlite")
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    db.close()


def test_missing_runs_are_planned_as_chunks_of_consecutive_runs(tmp_path):
    experiment.reproduce(tiny_args(tmp_path, runs=8), stream=io.StringIO())
    db = sqlite3.connect(tmp_path / "runs.sqlite")
    with db:
        db.execute("DELETE FROM units WHERE condition = 2 AND run IN (0, 2, 3, 4, 5, 7)")
    db.close()
    with RunStore.open(tmp_path) as store:
        planned = [(c.condition_id, c.first, c.count) for c in plan_chunks(store, 8, 3)]
        assert planned == [(2, 0, 1), (2, 2, 3), (2, 5, 1), (2, 7, 1)]
        assert [(c.first, c.count) for c in plan_chunks(store, 8, 1)] == [
            (r, 1) for r in (0, 2, 3, 4, 5, 7)
        ]
        with pytest.raises(ValueError, match="--chunk-runs"):
            plan_chunks(store, 8, 0)
