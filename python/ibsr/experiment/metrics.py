"""The metrics of a condition's runs: per run, then mean and 95 % CI over runs.

The metrics are defined in the documentation of :mod:`ibsr.experiment`; the bootstrap is
:mod:`ibsr.stats`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ibsr import stats
from ibsr.experiment.records import RunArrays

__all__ = [
    "CURVE_RESAMPLES",
    "best_run",
    "curve_bands",
    "per_run_metrics",
    "summarize_condition",
]

#: Bootstrap resamples of the pointwise curve bands (the scalar CIs use ``bootstrap``):
#: enough for a smooth band, and it keeps the bands of 130 000 points to about a second.
CURVE_RESAMPLES = 500


def per_run_metrics(arrays: RunArrays) -> dict[str, NDArray[np.float64]]:
    """Each metric's per-run value (shape (runs,)), as defined in :mod:`ibsr.experiment`."""
    final = arrays.average_reward[:, :, -1]
    reached_any = np.isfinite(arrays.first_goal_step).any(axis=1)
    first = np.full(arrays.n_runs, np.nan)
    if reached_any.any():
        first[reached_any] = np.nanmean(arrays.first_goal_step[reached_any], axis=1)
    steps = np.maximum(arrays.steps, 1.0)
    out = {
        "mean_average_reward": final.mean(axis=1),
        "final_episode_average_reward": final[:, -1],
        "success_rate": arrays.reached_goal.mean(axis=1, dtype=np.float64),
        "first_goal_step": first,
        "collisions": arrays.collisions.mean(axis=1),
        "path_length": arrays.path_length.mean(axis=1),
        "cpu_learner": arrays.cpu_learner_s / steps,
        "cpu_simulator": arrays.cpu_env_s / steps,
        "cpu_total": arrays.cpu_total_s / steps,
        "wall_learner": arrays.wall_learner_s / steps,
        "wall_simulator": arrays.wall_env_s / steps,
        "wall_total": arrays.wall_total_s / steps,
    }
    if arrays.traps is not None:
        out["traps"] = arrays.traps.mean(axis=1)
    return out


def summarize_condition(
    arrays: RunArrays, *, seed: int = 0, n_resamples: int = stats.DEFAULT_RESAMPLES
) -> dict[str, Any]:
    """The JSON summary of one condition: every metric's mean and 95 % CI over runs.

    The bootstrap of each metric uses ``seed`` plus a fixed per-metric offset, so adding a
    metric never changes the intervals of the others.
    """
    runs = per_run_metrics(arrays)

    def summ(values: NDArray[np.float64], offset: int) -> dict[str, Any]:
        return stats.summarize(values, seed=seed + offset, n_resamples=n_resamples)

    out: dict[str, Any] = {
        "n_runs": arrays.n_runs,
        "episodes": arrays.n_episodes,
        "steps_per_episode": arrays.steps_per_episode,
        "mean_average_reward": summ(runs["mean_average_reward"], 1),
        "final_episode_average_reward": summ(runs["final_episode_average_reward"], 2),
        "success_rate": summ(runs["success_rate"], 3),
        "first_goal_step": summ(runs["first_goal_step"], 4),
        "collisions": summ(runs["collisions"], 5),
        "path_length": summ(runs["path_length"], 6),
        "cpu_time_per_step_s": {
            "learner": summ(runs["cpu_learner"], 7),
            "simulator": summ(runs["cpu_simulator"], 8),
            "total": summ(runs["cpu_total"], 9),
        },
        "wall_time_per_step_s": {
            "learner": summ(runs["wall_learner"], 20),
            "simulator": summ(runs["wall_simulator"], 21),
            "total": summ(runs["wall_total"], 22),
        },
        "runs_reaching_goal": int(np.isfinite(arrays.first_goal_step).any(axis=1).sum()),
        "run_seeds": list(arrays.seeds),
    }
    if "traps" in runs:
        out["traps"] = summ(runs["traps"], 10)
        out["trap_events_total"] = int(np.asarray(arrays.traps).sum())
    # Episode by episode: how a learner improves, or gets worse (docs/design.md §6.1).
    final = arrays.average_reward[:, :, -1]
    per_episode: dict[str, list[dict[str, Any]]] = {
        "final_average_reward": [],
        "success_rate": [],
        "first_goal_step": [],
        "collisions": [],
    }
    for e in range(arrays.n_episodes):
        base = 100 + 10 * e
        per_episode["final_average_reward"].append(summ(final[:, e], base))
        per_episode["success_rate"].append(
            summ(arrays.reached_goal[:, e].astype(np.float64), base + 1)
        )
        per_episode["first_goal_step"].append(summ(arrays.first_goal_step[:, e], base + 2))
        per_episode["collisions"].append(summ(arrays.collisions[:, e], base + 3))
    out["per_episode"] = per_episode
    return out


def curve_bands(
    arrays: RunArrays, *, seed: int = 0, n_resamples: int = 1000
) -> dict[str, NDArray[np.float64]]:
    """Mean-average-reward curve over runs with its pointwise 95 % band, (episodes, steps)."""
    lo, hi = stats.bootstrap_curve_ci(arrays.average_reward, n_resamples=n_resamples, seed=seed)
    return {
        "mean_average_reward": arrays.average_reward.mean(axis=0),
        "ci95_lo": lo,
        "ci95_hi": hi,
        "mean_reward": arrays.rewards.mean(axis=0),
    }


def best_run(arrays: RunArrays) -> int:
    """Index of the run with the highest mean-average reward (first one on ties)."""
    return int(np.argmax(per_run_metrics(arrays)["mean_average_reward"]))
