"""The records of a condition's runs as arrays (:class:`RunArrays`), and as tidy rows.

``ibsr._core.run_experiment`` returns one dict per run; :func:`stack_runs` stacks them into
arrays with a leading run axis, which the metrics, the figures and the CSV files read.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["EPISODE_COLUMNS", "RunArrays", "episode_columns", "episodes_rows", "stack_runs"]

#: The columns of :func:`episodes_rows` after its labels (``traps`` follows, when recorded).
EPISODE_COLUMNS = (
    "run",
    "seed",
    "episode",
    "final_average_reward",
    "reached_goal",
    "first_goal_step",
    "collisions",
    "path_length",
)


@dataclass(frozen=True)
class RunArrays:
    """The records of a condition's runs stacked into arrays, one leading axis entry per run."""

    rewards: NDArray[np.float64]  # (runs, episodes, steps)
    average_reward: NDArray[np.float64]  # (runs, episodes, steps)
    reached_goal: NDArray[np.bool_]  # (runs, episodes)
    first_goal_step: NDArray[np.float64]  # (runs, episodes), NaN = never reached
    collisions: NDArray[np.float64]  # (runs, episodes)
    path_length: NDArray[np.float64]  # (runs, episodes)
    traps: NDArray[np.float64] | None  # (runs, episodes) when recorded
    trajectory: NDArray[np.float64] | None  # (runs, episodes, steps + 1, 2) when recorded
    cpu_learner_s: NDArray[np.float64]  # (runs,)
    cpu_env_s: NDArray[np.float64]  # (runs,)
    cpu_total_s: NDArray[np.float64]  # (runs,)
    wall_learner_s: NDArray[np.float64]  # (runs,)
    wall_env_s: NDArray[np.float64]  # (runs,)
    wall_total_s: NDArray[np.float64]  # (runs,)
    steps: NDArray[np.float64]  # (runs,) steps simulated per run
    seeds: tuple[int, ...] = ()  # the seed each run was trained with, when recorded

    @property
    def n_runs(self) -> int:
        """Number of runs."""
        return int(self.rewards.shape[0])

    @property
    def n_episodes(self) -> int:
        """Episodes per run."""
        return int(self.rewards.shape[1])

    @property
    def steps_per_episode(self) -> int:
        """Steps per episode."""
        return int(self.rewards.shape[2])


def stack_runs(records: Sequence[Mapping[str, Any]]) -> RunArrays:
    """Stack the run dicts of ``run_experiment`` into :class:`RunArrays`.

    Raises ``ValueError`` naming the field when a record lacks one or the shapes of the runs
    disagree, so a changed record layout fails loudly here rather than in a figure.
    """
    if not records:
        raise ValueError("no run records to stack")

    def take(name: str, dtype: Any) -> NDArray[Any]:
        try:
            return np.stack([np.asarray(r[name], dtype=dtype) for r in records])
        except KeyError:
            raise ValueError(f"run record has no field {name!r}") from None
        except ValueError as e:
            raise ValueError(f"run records disagree in the shape of {name!r}: {e}") from None

    rewards = take("rewards", np.float64)
    if rewards.ndim != 3:
        raise ValueError(f"'rewards' must be (episodes, steps) per run, got {rewards.shape[1:]}")
    average = take("average_reward", np.float64)
    if average.shape != rewards.shape:
        raise ValueError("'average_reward' and 'rewards' differ in shape")
    first = take("first_goal_step", np.float64)
    first[first < 0] = np.nan
    traps = take("traps", np.float64) if all("traps" in r for r in records) else None
    trajectory = None
    if all(r.get("trajectory") is not None for r in records):
        trajectory = take("trajectory", np.float64)
    return RunArrays(
        rewards=rewards,
        average_reward=average,
        reached_goal=take("reached_goal", np.bool_),
        first_goal_step=first,
        collisions=take("collisions", np.float64),
        path_length=take("path_length", np.float64),
        traps=traps,
        trajectory=trajectory,
        cpu_learner_s=take("cpu_learner_s", np.float64),
        cpu_env_s=take("cpu_env_s", np.float64),
        cpu_total_s=take("cpu_total_s", np.float64),
        wall_learner_s=take("wall_learner_s", np.float64),
        wall_env_s=take("wall_env_s", np.float64),
        wall_total_s=take("wall_total_s", np.float64),
        steps=take("steps", np.float64),
        seeds=tuple(int(r["seed"]) for r in records) if all("seed" in r for r in records) else (),
    )


def episode_columns(labels: Sequence[str], *, traps: bool) -> list[str]:
    """The CSV columns of :func:`episodes_rows` with these label columns in front.

    >>> episode_columns(["scene"], traps=True)[:4], episode_columns([], traps=True)[-1]
    (['scene', 'run', 'seed', 'episode'], 'traps')
    """
    return [*labels, *EPISODE_COLUMNS, *(("traps",) if traps else ())]


def episodes_rows(arrays: RunArrays, labels: Mapping[str, Any]) -> Iterable[dict[str, Any]]:
    """Tidy rows, one per run x episode, each starting with ``labels`` (scene, learner...).

    The columns are :func:`episode_columns` (``traps`` when the runs recorded them); a run
    that never reached the goal in an episode has ``first_goal_step`` -1.
    """
    final = arrays.average_reward[:, :, -1]
    for r in range(arrays.n_runs):
        for e in range(arrays.n_episodes):
            fg = arrays.first_goal_step[r, e]
            row = dict(labels)
            row.update(
                run=r,
                seed=arrays.seeds[r] if arrays.seeds else "",
                episode=e,
                final_average_reward=float(final[r, e]),
                reached_goal=bool(arrays.reached_goal[r, e]),
                first_goal_step=int(fg) if math.isfinite(fg) else -1,
                collisions=int(arrays.collisions[r, e]),
                path_length=float(arrays.path_length[r, e]),
            )
            if arrays.traps is not None:
                row["traps"] = int(arrays.traps[r, e])
            yield row
