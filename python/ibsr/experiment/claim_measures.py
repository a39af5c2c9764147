"""The per-run measures of the paper's claims (:mod:`ibsr.experiment.claims`): the curves of
its figures, where they bottom out, cross zero and converge, episode trends and CPU cost.

Each takes the runs of one condition (:class:`~ibsr.experiment.records.RunArrays`) or curves
of shape (runs, steps) and returns one value per run; docs/claims.md says which claim uses
which.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ibsr.experiment.records import RunArrays

__all__ = [
    "IBSR",
    "QBIAS",
    "Q_SR",
    "SCENE_1",
    "SCENE_2",
    "Runs",
    "convergence_step",
    "cpu_us_per_step",
    "curve_min_step",
    "episode_mean_curve",
    "episode_slope",
    "episode_values",
    "late_episodes",
    "zero_crossing_step",
]

#: The paper's scene 1 (the maze) and scene 2 (the scattered obstacles), as ibsr names them.
SCENE_1 = "maze4x4"
SCENE_2 = "scatter6x6"
#: The paper's learners.
Q_SR, QBIAS, IBSR = "q-sr", "tosl-qbiassr", "tosl-ibsr"
#: The runs of one reconstruction: ``runs[paper scene][learner]``.
Runs = Mapping[str, Mapping[str, RunArrays]]


def episode_mean_curve(arrays: RunArrays) -> NDArray[np.float64]:
    """The paper's Fig. 5/10 curve per run: the mean-average reward averaged over the run's
    episodes, shape (runs, steps)."""
    return arrays.average_reward.mean(axis=1)


def episode_values(arrays: RunArrays) -> NDArray[np.float64]:
    """The paper's Figs. 9/14 values per run: each episode's final average reward (its mean
    reward per step), shape (runs, episodes)."""
    return arrays.average_reward[:, :, -1]


def curve_min_step(curves: NDArray[np.float64]) -> NDArray[np.float64]:
    """The step of each curve's minimum (its first one), shape (runs,).

    >>> curve_min_step(np.array([[0.0, -1.0, -2.0, 1.0]])).tolist()
    [2.0]
    """
    return np.argmin(curves, axis=1).astype(np.float64)


def zero_crossing_step(curves: NDArray[np.float64]) -> NDArray[np.float64]:
    """The first step at or after each curve's minimum where it is >= 0; a curve that never
    gets back to 0 counts as crossing at its length (censored at the end of the episode).

    >>> zero_crossing_step(np.array([[-1.0, -2.0, -0.5, 0.5], [-1.0, -2.0, -1.0, -0.5]]))
    array([3., 4.])
    """
    n = curves.shape[1]
    steps = np.arange(n)
    after_min = steps[None, :] >= np.argmin(curves, axis=1)[:, None]
    up = after_min & (curves >= 0.0)
    return np.where(up.any(axis=1), np.argmax(up, axis=1), n).astype(np.float64)


def convergence_step(curves: NDArray[np.float64], tolerance: float = 0.05) -> NDArray[np.float64]:
    """The first step from which each curve stays within ``tolerance`` of its range
    (max - min) of its final value; a flat curve converges at step 0.

    >>> convergence_step(np.array([[0.0, 5.0, 9.0, 10.0, 10.0]]))
    array([3.])
    """
    final = curves[:, -1:]
    band = tolerance * (curves.max(axis=1, keepdims=True) - curves.min(axis=1, keepdims=True))
    outside = np.abs(curves - final) > band
    n = curves.shape[1]
    # The last step outside the band, + 1 (0 when the curve never leaves it).
    last_out = n - np.argmax(outside[:, ::-1], axis=1)
    return np.where(outside.any(axis=1), last_out, 0).astype(np.float64)


def late_episodes(n_episodes: int) -> tuple[slice, slice]:
    """The episodes "up to episode 4" and "after episode 4" of a run of ``n_episodes``
    (episodes 1-4 and 5-6 of the paper's 6); a run of 4 episodes or fewer is split in half.

    >>> late_episodes(6), late_episodes(2)
    ((slice(0, 4, None), slice(4, None, None)), (slice(0, 1, None), slice(1, None, None)))
    """
    if n_episodes < 2:
        raise ValueError(f"the episode-trend claims need at least 2 episodes, got {n_episodes}")
    split = 4 if n_episodes > 4 else n_episodes // 2
    return slice(0, split), slice(split, None)


def episode_slope(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """The least-squares slope of each row over the episode index (value per episode).

    >>> episode_slope(np.array([[1.0, 2.0, 3.0], [3.0, 3.0, 3.0]])).tolist()
    [1.0, 0.0]
    """
    x = np.arange(values.shape[1], dtype=np.float64)
    x -= x.mean()
    return ((values - values.mean(axis=1, keepdims=True)) @ x) / float(x @ x)


def cpu_us_per_step(arrays: RunArrays) -> NDArray[np.float64]:
    """CPU microseconds per simulated step (learner and task, the run thread's CPU time)."""
    return 1e6 * arrays.cpu_total_s / np.maximum(arrays.steps, 1.0)


# ---- the measures of the claims, over one reconstruction's runs --------------------------


def take(runs: Runs, scene: str, learner: str) -> RunArrays:
    """The runs of ``learner`` in ``scene``; a ``ValueError`` naming them if missing."""
    try:
        return runs[scene][learner]
    except KeyError:
        raise ValueError(f"the claims need the runs of {learner} in {scene}") from None


def paired(*values: NDArray[np.float64]) -> None:
    """Check that per-run measures come from the same runs (paired by run index)."""
    sizes = {v.shape[0] for v in values}
    if len(sizes) != 1:
        raise ValueError(f"paired measures need the same runs in every condition, got {sizes}")


def curve(scene: str, learner: str, f: Callable[[NDArray[np.float64]], Any]) -> Any:
    """``f`` of the learner's Fig. 5 curves in ``scene``, per run."""
    return lambda runs: np.asarray(f(episode_mean_curve(take(runs, scene, learner))), float)


def difference(scene: str, a: str, b: str, measure: Callable[[RunArrays], Any]) -> Any:
    """``a``'s minus ``b``'s ``measure`` in ``scene``, paired by run."""

    def per_run(runs: Runs) -> NDArray[np.float64]:
        va, vb = measure(take(runs, scene, a)), measure(take(runs, scene, b))
        paired(va, vb)
        return np.asarray(va - vb, float)

    return per_run


def final(arrays: RunArrays) -> NDArray[np.float64]:
    """The Fig. 5 curve at its last step (the run's mean reward per step)."""
    return episode_mean_curve(arrays)[:, -1]


def qsr_late_failures(runs: Runs) -> NDArray[np.float64]:
    """Q-SR's fraction of scene-1 episodes after episode 4 without the goal."""
    a = take(runs, SCENE_1, Q_SR)
    _, late = late_episodes(a.n_episodes)
    return 1.0 - a.reached_goal[:, late].mean(axis=1)


def lead(e: int) -> Callable[[Runs], NDArray[np.float64]]:
    """TOSL-QBIASSR's lead over Q-SR in episode value, episode ``e`` (-1: the last)."""
    return difference(SCENE_1, QBIAS, Q_SR, lambda a: episode_values(a)[:, e])


def lead_change(runs: Runs) -> NDArray[np.float64]:
    """TOSL-QBIASSR's lead over Q-SR in the last episode minus in the first."""
    return lead(-1)(runs) - lead(0)(runs)


def slope(scene: str, learner: str) -> Callable[[Runs], NDArray[np.float64]]:
    """The slope of the learner's episode values in ``scene``, per run."""
    return lambda runs: episode_slope(episode_values(take(runs, scene, learner)))


def qsr_success(runs: Runs) -> NDArray[np.float64]:
    """Q-SR's scene-2 success rate."""
    return take(runs, SCENE_2, Q_SR).reached_goal.mean(axis=1, dtype=np.float64)


def qsr_best_episode(runs: Runs) -> NDArray[np.float64]:
    """Q-SR's best scene-2 episode value."""
    return episode_values(take(runs, SCENE_2, Q_SR)).max(axis=1)


def qbias_success(runs: Runs) -> NDArray[np.float64]:
    """TOSL-QBIASSR's scene-2 success rate."""
    return take(runs, SCENE_2, QBIAS).reached_goal.mean(axis=1, dtype=np.float64)


def qbias_later_success(runs: Runs) -> NDArray[np.float64]:
    """TOSL-QBIASSR's scene-2 success rate after episode 4 minus before."""
    a = take(runs, SCENE_2, QBIAS)
    early, late = late_episodes(a.n_episodes)
    goal = a.reached_goal.astype(np.float64)
    return goal[:, late].mean(axis=1) - goal[:, early].mean(axis=1)


def ibsr_first_episode_margin(runs: Runs) -> NDArray[np.float64]:
    """TOSL-iBSR's scene-2 episode-1 value minus the better baseline's."""
    first = {lr: episode_values(take(runs, SCENE_2, lr))[:, 0] for lr in (Q_SR, QBIAS, IBSR)}
    paired(*first.values())
    return first[IBSR] - np.maximum(first[Q_SR], first[QBIAS])


def worst_scene_margin(margin: Callable[[Runs, str], NDArray[np.float64]]) -> Any:
    """The smaller of a per-run margin in the two scenes: > 0 only where both are."""

    def per_run(runs: Runs) -> NDArray[np.float64]:
        m1, m2 = margin(runs, SCENE_1), margin(runs, SCENE_2)
        paired(m1, m2)
        return np.minimum(m1, m2)

    return per_run


def best_reward_margin(runs: Runs, scene: str) -> NDArray[np.float64]:
    """TOSL-iBSR's mean-average reward minus the better baseline's in ``scene``."""
    v = {lr: final(take(runs, scene, lr)) for lr in (Q_SR, QBIAS, IBSR)}
    paired(*v.values())
    return v[IBSR] - np.maximum(v[Q_SR], v[QBIAS])


def fastest_margin(runs: Runs, scene: str) -> NDArray[np.float64]:
    """The faster baseline's convergence step minus TOSL-iBSR's in ``scene``."""
    v = {
        lr: convergence_step(episode_mean_curve(take(runs, scene, lr)))
        for lr in (Q_SR, QBIAS, IBSR)
    }
    paired(*v.values())
    return np.minimum(v[Q_SR], v[QBIAS]) - v[IBSR]


def cpu_margin(slower: str, faster: str) -> Any:
    """``slower``'s minus ``faster``'s CPU µs per step, the smaller of the scenes."""

    def margin(runs: Runs, scene: str) -> NDArray[np.float64]:
        return difference(scene, slower, faster, cpu_us_per_step)(runs)

    return worst_scene_margin(margin)


def scene_2_costlier(runs: Runs) -> NDArray[np.float64]:
    """Scene 2's minus scene 1's CPU µs per step, mean of the paper's learners."""
    diffs = []
    for lr in (Q_SR, QBIAS, IBSR):
        d1, d2 = cpu_us_per_step(take(runs, SCENE_1, lr)), cpu_us_per_step(take(runs, SCENE_2, lr))
        paired(d1, d2)
        diffs.append(d2 - d1)
    return np.mean(diffs, axis=0)
