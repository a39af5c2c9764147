"""What a worker executes: one chunk of units, in the driver's threads or on a Ray worker.

:func:`run_chunk` calls the native core for runs ``first .. first + count`` of one condition
and returns the store rows of those runs (:func:`ibsr.experiment.store.encode_run`), so that
only compact rows travel back to the driver, which writes the store.
"""

from __future__ import annotations

import time
from typing import Any

from ibsr import _core
from ibsr.experiment.store import encode_run
from ibsr.experiment.units import Chunk, Protocol

__all__ = ["run_chunk"]


def run_chunk(protocol: Protocol, chunk: Chunk, threads: int = 1) -> list[dict[str, Any]]:
    """Run ``chunk`` in Rust on ``threads`` threads (GIL released) and return its store rows,
    in run order. Errors of the native core propagate unchanged."""
    c = chunk.condition
    t0 = time.perf_counter()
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
    )
    wall = (time.perf_counter() - t0) / max(len(records), 1)
    return [encode_run(chunk.first + j, r, wall) for j, r in enumerate(records)]
