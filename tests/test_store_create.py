"""Creating a run store: all or nothing. Ctrl-C, an error or kill -9 while ``runs.sqlite`` is
being created leaves no store (never one that ``--resume`` cannot read); two processes
creating one at once never both own it; a study's point directory left without a store is
started afresh when the study runs again."""

from __future__ import annotations

import io
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from store_helpers import tiny_args

from ibsr import experiment
from ibsr.experiment import ConditionSpec, RunStore
from ibsr.experiment.outdir import INCOMPLETE_FILE, mark_incomplete
from ibsr.experiment.store_file import STORE_FILE, create_store_file
from ibsr.experiment.study import open_store, part_study_args

CONFIG = {"arguments": {"runs": 3}, "seed": 1}
CONDITIONS = [ConditionSpec("maze4x4", "gridworld", lr) for lr in ("q-sr", "tosl-ibsr")]


def _rows_then(error: BaseException) -> Iterator[tuple[object, ...]]:
    """Condition rows that raise ``error`` after the first: sqlite reads them one by one,
    inside the transaction that has made the tables and the ``meta`` rows."""
    yield ("k", "maze4x4", "maze4x4", "gridworld", "q-sr", "{}")
    raise error


def _create(out: Path, conditions=CONDITIONS) -> RunStore:
    return RunStore.create(
        out, experiment="reproduce", name="t", config=CONFIG, conditions=conditions
    )


def _left_files(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir())


@pytest.mark.parametrize("error", [KeyboardInterrupt(), sqlite3.OperationalError("disk")])
def test_a_creation_stopped_half_way_leaves_no_store_and_no_file(tmp_path, error):
    meta = [("schema", "2")]
    with pytest.raises(type(error)):
        create_store_file(tmp_path, meta, _rows_then(error))
    assert _left_files(tmp_path) == []
    # The directory can take a store at once.
    with _create(tmp_path) as store:
        assert [c.key for _, c in store.conditions()] == [c.key for c in CONDITIONS]


def test_bad_conditions_are_refused_before_any_file_is_made(tmp_path):
    unhashable = ConditionSpec("maze4x4", "gridworld", "q-sr", {"x": object()})
    with pytest.raises(TypeError):
        _create(tmp_path, [unhashable])
    assert _left_files(tmp_path) == []


def test_a_created_store_is_whole_and_in_wal_mode(tmp_path):
    with _create(tmp_path) as store:
        assert store.config == CONFIG and store.experiment == "reproduce"
    assert _left_files(tmp_path)[0] == STORE_FILE
    assert not [n for n in _left_files(tmp_path) if n.endswith((".tmp", "-journal"))]
    db = sqlite3.connect(tmp_path / STORE_FILE)
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
    assert set(meta) == {"schema", "experiment", "name", "config", "config_hash"}
    assert db.execute("SELECT COUNT(*) FROM conditions").fetchone()[0] == 2
    db.close()


def test_two_threads_creating_one_store_never_both_own_it(tmp_path):
    for round_ in range(20):
        out = tmp_path / str(round_)
        out.mkdir()
        barrier = threading.Barrier(2)
        outcomes: list[object] = []

        def create(out=out, barrier=barrier, outcomes=outcomes):
            barrier.wait()
            try:
                _create(out).close()
                outcomes.append("created")
            except ValueError as e:
                outcomes.append(str(e))

        threads = [threading.Thread(target=create) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert outcomes.count("created") == 1, outcomes
        (refused,) = [o for o in outcomes if o != "created"]
        assert "already holds a run store" in str(refused)
        assert not [n for n in _left_files(out) if n.endswith((".tmp", "-journal"))]
        with RunStore.open(out) as store:
            assert store.config == CONFIG


_CHILD = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    from ibsr.experiment.store_file import create_store_file

    def rows():
        # Read by sqlite inside the creating transaction: say so, then wait to be killed.
        yield ("k", "maze4x4", "maze4x4", "gridworld", "q-sr", "{}")
        Path(sys.argv[2]).write_text("inside")
        time.sleep(600)

    create_store_file(Path(sys.argv[1]), [("schema", "2")], rows())
    """
)


def test_kill_9_while_the_store_is_created_leaves_no_store(tmp_path):
    out, marker = tmp_path / "out", tmp_path / "marker"
    out.mkdir()
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(out), str(marker)])
    deadline = time.monotonic() + 600
    while not marker.exists():
        assert child.poll() is None, "the child stopped before creating the store"
        assert time.monotonic() < deadline, "the child never reached the store's creation"
        time.sleep(0.01)
    os.kill(child.pid, signal.SIGKILL)
    child.wait(timeout=60)
    # No store: a resume names the directory, and the half-made file is a hidden temporary
    # (with its rollback journal).
    assert not (out / STORE_FILE).exists()
    assert any(n.endswith(".tmp") for n in _left_files(out)), _left_files(out)
    with pytest.raises(FileNotFoundError, match="no run store"):
        RunStore.open(out)
    assert all(n.startswith(f".{STORE_FILE}.") for n in _left_files(out)), _left_files(out)
    # A new store in the same directory is unaffected by the stray file.
    with _create(out) as store:
        assert store.config == CONFIG


def _point_args(where: Path):
    return part_study_args(
        tiny_args(None), where, exp_name="robustness", seed=1, runs=2, task="gridworld",
        episodes=1, steps=50, scenes=("maze4x4",), learners=("q-sr",),
    )  # fmt: skip


def test_a_study_point_without_a_store_is_started_afresh(tmp_path):
    """A study stopped after marking a point's directory INCOMPLETE, or killed while its
    store was being created, left that directory without a store: running the study again
    clears those leftovers and creates the store there (a stand-alone experiment refuses a
    non-empty directory)."""
    where = tmp_path / "stores" / "point"
    mark_incomplete(where)
    (where / f".{STORE_FILE}.0123456789abcdef.tmp").write_bytes(b"half a store")
    (where / f".{STORE_FILE}.0123456789abcdef.tmp-journal").write_bytes(b"its journal")
    args = _point_args(where)
    assert args.resume is None and not args.overwrite
    assert _left_files(where) == []
    with open_store(args, experiment="robustness", config=CONFIG, conditions=CONDITIONS) as s:
        assert s.config == CONFIG
    assert (where / INCOMPLETE_FILE).is_file()
    # Once the store exists, the point is resumed, and nothing of it is cleared.
    again = _point_args(where)
    assert again.resume == str(where) and (where / INCOMPLETE_FILE).is_file()


def test_a_study_point_with_anything_else_in_it_is_refused_not_cleared(tmp_path):
    where = tmp_path / "point"
    mark_incomplete(where)
    (where / "notes.txt").write_text("mine")
    args = _point_args(where)
    with pytest.raises(ValueError, match="not empty"):
        open_store(args, experiment="robustness", config=CONFIG, conditions=CONDITIONS)
    assert (where / "notes.txt").read_text() == "mine"


def test_a_stand_alone_experiment_still_refuses_a_directory_without_a_store(tmp_path):
    mark_incomplete(tmp_path)
    with pytest.raises(ValueError, match="holds no run store"):
        experiment.reproduce(tiny_args(tmp_path), stream=io.StringIO())
