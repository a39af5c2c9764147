"""``ibsr report DIR``: an experiment's files rebuilt from its run store, nothing rerun.

Each experiment command registers the function that writes its files from a store
(:func:`register_report`); :func:`report` opens the store of a directory and calls the one
of the experiment recorded in it. A study of several stores (``ibsr robustness``) registers
instead the file that marks its directory and the function that writes its files from its
stores (:func:`register_directory_report`). The helpers here are what those functions share: the
arguments and conditions as stored, and the versions on record.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any, TypeVar

from ibsr.experiment.condition import ConditionResult
from ibsr.experiment.metrics import summarize_condition
from ibsr.experiment.outdir import being_written
from ibsr.experiment.scenes import scene_label
from ibsr.experiment.store import STORE_FILE, RunStore

__all__ = [
    "arguments_from_config",
    "done_line",
    "load_conditions",
    "recorded_environment",
    "register_directory_report",
    "register_report",
    "report",
]

_Report = Callable[..., Any]
_REPORTS: dict[str, _Report] = {}
_DIRECTORY_REPORTS: dict[str, _Report] = {}
_Args = TypeVar("_Args")


def register_report(experiment: str, write: _Report) -> None:
    """Make ``write(store, *, figures, stream)`` the report of ``experiment`` stores."""
    _REPORTS[experiment] = write


def register_directory_report(marker: str, write: _Report) -> None:
    """Make ``write(directory, *, figures, stream)`` the report of a directory that holds
    the file ``marker`` and no run store of its own (a study of several stores)."""
    _DIRECTORY_REPORTS[marker] = write


def report(out: str | Path, *, figures: bool = True, stream: IO[str] | None = None) -> Any:
    """Rebuild the files of the experiment stored in directory ``out`` from its store (or,
    for a study of several stores, from those: :func:`register_directory_report`), and
    return what its report function returns (e.g. a ``ReproduceResult``).

    ``FileNotFoundError`` if ``out`` has no store; ``ValueError`` if the store is of an
    unknown experiment or not complete (``--resume`` finishes it).
    """
    path = Path(out)
    if not (path / STORE_FILE).exists():
        for marker, write_directory in _DIRECTORY_REPORTS.items():
            if (path / marker).is_file():
                with being_written(path):
                    return write_directory(path, figures=figures, stream=stream)
    with RunStore.open(Path(out)) as store:
        write = _REPORTS.get(store.experiment)
        if write is None:
            raise ValueError(f"{out}: no report for experiment {store.experiment!r}")
        with being_written(Path(out)):
            return write(store, figures=figures, stream=stream)


def arguments_from_config(cls: type[_Args], config: dict[str, Any]) -> _Args:
    """The arguments dataclass ``cls`` as recorded in a stored configuration (JSON lists
    back to tuples; the options left out of the record at their defaults)."""
    recorded = config["arguments"]
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in recorded.items() if k in names}
    return cls(**values)


def load_conditions(
    store: RunStore, n_runs: int, *, seed: int, n_resamples: int
) -> list[ConditionResult]:
    """Every condition of the store in plan order, its runs stacked and summarised;
    ``wall_time_s`` is the worker time its units took."""
    out = []
    for condition_id, spec in store.conditions():
        arrays, worker_s = store.load_arrays(condition_id, n_runs)
        out.append(
            ConditionResult(
                scene=scene_label(spec.scene),
                task=spec.task,
                learner=spec.learner,
                params=dict(spec.params),
                seed=seed,
                arrays=arrays,
                wall_time_s=worker_s,
                summary=summarize_condition(arrays, seed=seed, n_resamples=n_resamples),
            )
        )
    return out


def recorded_environment(store: RunStore) -> dict[str, Any]:
    """The versions and machine of the store's first session. The command lines of every
    session, with their times and backends, stay in the store's ``sessions`` table."""
    env = store.environment()
    env.pop("command", None)
    return env


def done_line(n_runs: int, run_wall: float | None, out: Path) -> str:
    """The last line an experiment prints: its runs, and how long this session ran them
    (``None``: a report, nothing was run).

    >>> done_line(4, 1.25, Path("runs/x")), done_line(4, None, Path("runs/x"))
    ('4 runs in 1.2 s; results in runs/x', '4 runs from the run store; results in runs/x')
    """
    when = "from the run store" if run_wall is None else f"in {run_wall:.1f} s"
    return f"{n_runs} runs {when}; results in {out}"
