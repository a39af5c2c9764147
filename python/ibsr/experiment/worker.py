"""What a worker executes: one chunk of units, in the driver's threads or on a Ray worker.

:func:`run_chunk` calls the native core for runs ``first .. first + count`` of one condition
and returns the store rows of those runs (:func:`ibsr.experiment.store.encode_run`), so that
only compact rows travel back to the driver, which writes the store. A cancelled chunk
(Ctrl-C) raises :class:`ChunkCancelled` with the rows of the runs it finished, which the
driver keeps too.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from ibsr import _core
from ibsr.experiment.store import encode_run
from ibsr.experiment.units import Chunk, Protocol

__all__ = ["ChunkCancelled", "run_chunk"]


def run_chunk(
    protocol: Protocol,
    chunk: Chunk,
    threads: int = 1,
    cancel: _core.CancelToken | None = None,
    on_run: Callable[[], object] | None = None,
) -> list[dict[str, Any]]:
    """Run ``chunk`` in Rust on ``threads`` threads (GIL released) and return its store rows,
    in run order. Errors of the native core propagate unchanged; setting ``cancel`` stops
    the chunk at its next simulated step: :class:`ChunkCancelled`, holding the rows of the
    runs that had finished. ``on_run()`` is called (on this thread) as each run finishes."""
    c = chunk.condition
    t0 = time.perf_counter()
    try:
        records = _core.run_experiment(
            c.scene,
            c.task,
            c.learner,
            dict(c.params) if c.params else None,
            n_runs=chunk.count,
            first_run=chunk.first,
            seed=protocol.seed,
            episodes=protocol.episodes,
            steps=protocol.steps,
            goal_mode=protocol.goal_mode,
            latch_steps=protocol.latch_steps,
            task_params=dict(protocol.task_params) if protocol.task_params else None,
            threads=threads,
            record_trajectory=protocol.record_trajectory,
            progress=None if on_run is None else (lambda _finished: on_run()),
            cancel=cancel,
        )
    except _core.CancelledError as e:
        finished = getattr(e, "finished_runs", [])
        wall = (time.perf_counter() - t0) / max(len(finished), 1)
        rows = [encode_run(run, r, wall) for run, r in finished]
        raise ChunkCancelled(chunk, rows) from e
    wall = (time.perf_counter() - t0) / max(len(records), 1)
    return [encode_run(chunk.first + j, r, wall) for j, r in enumerate(records)]


class ChunkCancelled(_core.CancelledError):
    """A chunk stopped by its cancel token; ``rows`` are the store rows of the runs it had
    finished (each the row it has in an uninterrupted study: a run's seeds depend on the
    study's seed, its condition and its index only)."""

    def __init__(self, chunk: Chunk, rows: list[dict[str, Any]]) -> None:
        super().__init__(f"{chunk.describe()} cancelled after {len(rows)} of its runs")
        self.chunk = chunk
        self.rows = rows
