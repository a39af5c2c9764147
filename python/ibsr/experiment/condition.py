"""One experimental condition (scene x task x learner x parameters) run ``n_runs`` times.

The runs execute in Rust, in parallel, with the GIL released
(``ibsr._core.run_experiment``); :func:`run_condition` stacks their records and summarises
them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ibsr import _core, stats
from ibsr.experiment.metrics import summarize_condition
from ibsr.experiment.records import RunArrays, stack_runs
from ibsr.experiment.scenes import scene_label

__all__ = ["ConditionResult", "run_condition"]


@dataclass
class ConditionResult:
    """One condition of an experiment: what was run and what came out.

    ``scene`` is the scene's label (:func:`ibsr.experiment.scene_label`); ``summary`` is
    :func:`ibsr.experiment.summarize_condition` of ``arrays``.
    """

    scene: str
    task: str
    learner: str
    params: dict[str, Any]
    seed: int
    arrays: RunArrays
    wall_time_s: float
    summary: dict[str, Any] = field(default_factory=dict)


def run_condition(
    scene: str,
    task: str,
    learner: str,
    params: Mapping[str, Any] | None = None,
    *,
    n_runs: int,
    seed: int,
    episodes: int = 6,
    steps: int = 3600,
    goal_mode: str = "latch",
    latch_steps: int = 5,
    task_params: Mapping[str, Any] | None = None,
    threads: int | None = None,
    record_trajectory: bool = True,
    progress: Callable[[int], object] | None = None,
    n_resamples: int = stats.DEFAULT_RESAMPLES,
) -> ConditionResult:
    """Run one condition (``n_runs`` seeded runs, in parallel in Rust) and summarise it.

    Run ``i`` uses the seed derived from (``seed``, ``i``) in Rust, whatever ``threads`` is;
    ``progress`` is called from the worker threads each time a run finishes.
    """
    t0 = time.perf_counter()
    records = _core.run_experiment(
        scene,
        task,
        learner,
        dict(params) if params else None,
        n_runs=n_runs,
        seed=seed,
        episodes=episodes,
        steps=steps,
        goal_mode=goal_mode,
        latch_steps=latch_steps,
        task_params=dict(task_params) if task_params else None,
        threads=threads,
        record_trajectory=record_trajectory,
        progress=progress,
    )
    wall = time.perf_counter() - t0
    arrays = stack_runs(records)
    return ConditionResult(
        scene=scene_label(scene),
        task=task,
        learner=learner,
        params=dict(params or {}),
        seed=seed,
        arrays=arrays,
        wall_time_s=wall,
        summary=summarize_condition(arrays, seed=seed, n_resamples=n_resamples),
    )
