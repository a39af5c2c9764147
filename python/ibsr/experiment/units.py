"""The units of work of an experiment: conditions, chunks of their runs, and their errors.

A *unit* is one seeded run of one condition (scene x task x learner x parameters). Run ``i``
of a condition takes its seeds from (the experiment's seed, ``i``) in Rust, never from when
or where it runs, so any backend may run any chunk of runs of a condition, in any order, on
any number of workers, and the units come out the same (docs/design.md §7.1). What a worker
does with a chunk is :func:`ibsr.experiment.worker.run_chunk`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "Chunk",
    "ConditionSpec",
    "Protocol",
    "StudyError",
    "UnitError",
    "canonical_json",
]


def canonical_json(value: Any) -> str:
    """``value`` as JSON with sorted keys and no spaces: equal values give equal text.

    >>> canonical_json({"b": 1, "a": [0.5, "x"]})
    '{"a":[0.5,"x"],"b":1}'
    """
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True)
class ConditionSpec:
    """One condition of an experiment: the scene as given (a builtin name or a scene file),
    the task, the learner and its parameter overrides."""

    scene: str
    task: str
    learner: str
    params: Mapping[str, Any] = field(default_factory=dict)

    @property
    def key(self) -> str:
        """The condition's identity in the store: canonical JSON of its four fields."""
        return canonical_json(
            {
                "scene": self.scene,
                "task": self.task,
                "learner": self.learner,
                "params": dict(self.params),
            }
        )


@dataclass(frozen=True)
class Protocol:
    """How every condition of an experiment is run: runs per condition and their length,
    the base seed, the goal mode and its latch, the task's overrides and whether
    trajectories are kept."""

    n_runs: int
    seed: int
    episodes: int
    steps: int
    goal_mode: str
    task_params: Mapping[str, Any]
    record_trajectory: bool
    #: Consecutive goal steps before the latch closes (``goal_mode="latch"``; 0: at once).
    latch_steps: int = 5


@dataclass(frozen=True)
class Chunk:
    """Runs ``first .. first + count`` of the condition stored as ``condition_id``."""

    condition_id: int
    condition: ConditionSpec
    first: int
    count: int

    def describe(self) -> str:
        """The chunk in words, for progress lines and error messages."""
        c = self.condition
        params = " ".join(f"{k}={v}" for k, v in c.params.items())
        last = self.first + self.count - 1
        runs = f"run {self.first}" if self.count == 1 else f"runs {self.first}-{last}"
        # The scene file's stem, as the scene's label (ibsr.experiment.scene_label).
        scene = Path(c.scene).stem
        return f"{scene} / {c.learner}{' ' + params if params else ''}, {runs}"


class StudyError(RuntimeError):
    """An experiment could not run its units: a backend that is not available, or a unit
    that failed (:class:`UnitError`)."""


class UnitError(StudyError):
    """A run of a chunk failed with an error of its own (a bad parameter, a bad scene):
    it is not retried; the message names the chunk, ``cause`` is the original error."""

    def __init__(self, chunk: Chunk, cause: BaseException) -> None:
        super().__init__(f"{chunk.describe()} failed: {type(cause).__name__}: {cause}")
        self.chunk = chunk
        self.cause = cause
