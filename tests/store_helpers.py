"""What the run-store, resume and Ray tests share: small studies and store comparisons."""

from __future__ import annotations

import importlib.util
import json
import sqlite3
from pathlib import Path
from typing import Any

from ibsr.experiment import ReproduceArgs, RunStore

#: Whether this environment has the optional ``parquet`` extra: the experiments then write a
#: Parquet twin of each CSV table, and without it none.
HAS_PYARROW = importlib.util.find_spec("pyarrow") is not None


#: The time fields of a run record (CPU time of the run's thread, then wall time), seconds.
RUN_TIME_KEYS = (
    "cpu_learner_s",
    "cpu_env_s",
    "cpu_total_s",
    "wall_learner_s",
    "wall_env_s",
    "wall_total_s",
)


def export_files(*names: str) -> set[str]:
    """The files of an experiment whose own files are ``names``: with the Parquet twin of
    each ``.csv`` name exactly when pyarrow is importable."""
    twins = {n.removesuffix(".csv") + ".parquet" for n in names if n.endswith(".csv")}
    return set(names) | (twins if HAS_PYARROW else set())


def tiny_args(out: Path | None, **changes: Any) -> ReproduceArgs:
    """A study of 2 scenes x 2 learners x 5 runs of 2 x 300 gridworld steps (a second)."""
    base: dict[str, Any] = {
        "task": "gridworld",
        "runs": 5,
        "episodes": 2,
        "steps": 300,
        "learners": ("q-sr", "tosl-ibsr"),
        "bootstrap": 50,
        "no_figures": True,
        "out": None if out is None else str(out),
    }
    base.update(changes)
    return ReproduceArgs(**base)


def unit_results(out: Path) -> list[tuple[Any, ...]]:
    """The results of the store in ``out`` (:meth:`ibsr.experiment.RunStore.results`)."""
    with RunStore.open(out) as store:
        return store.results()


def stored_units(out: Path) -> tuple[int, int]:
    """How many units the store in ``out`` holds, and how many worker processes ran them,
    read while another process may be writing it (0, 0 before it exists)."""
    try:
        db = sqlite3.connect(f"file:{out / 'runs.sqlite'}?mode=ro", uri=True)
        try:
            row = db.execute("SELECT COUNT(*), COUNT(DISTINCT worker) FROM units").fetchone()
            return int(row[0]), int(row[1])
        finally:
            db.close()
    except sqlite3.Error:  # not created yet (or, before it existed whole, being created)
        return 0, 0


def without_timing(summary_json: Path) -> Any:
    """``summary.json`` without the CPU-, wall- and worker-time fields (measurements) and the
    run name (it holds the time the study started)."""

    def strip(value: Any) -> Any:
        if isinstance(value, dict):
            return {
                k: strip(v)
                for k, v in value.items()
                if k not in ("cpu_time_per_step_s", "wall_time_per_step_s", "worker_time_s")
            }
        if isinstance(value, list):
            return [strip(v) for v in value]
        return value

    summary = strip(json.loads(summary_json.read_text()))
    summary.pop("name")
    return summary


def table_without_timing(table_md: Path) -> list[list[str]]:
    """``table.md``'s cells without its CPU- and wall-time columns."""
    rows = [line.split("|") for line in table_md.read_text().splitlines()]
    head = rows[0]
    keep = [i for i, h in enumerate(head) if "CPU" not in h and "wall" not in h]
    return [[r[i] for i in keep] for r in rows]


def same_files(a: Path, b: Path) -> None:
    """The files of two reproduce studies agree: the CSV (and Parquet) files byte for byte,
    the summary and the table apart from their timing fields."""
    for name in sorted(export_files("curves.csv", "episodes.csv")):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert without_timing(a / "summary.json") == without_timing(b / "summary.json")
    assert table_without_timing(a / "table.md") == table_without_timing(b / "table.md")
