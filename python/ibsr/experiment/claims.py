"""The paper's claims (§V, Figs. 5-14, Table 1) as named predicates over stored runs.

Each claim is a :class:`ClaimSpec`: a per-run measure computed from the runs of one
reconstruction (:class:`~ibsr.experiment.records.RunArrays` per paper scene and learner), a
:class:`Test` of the mean of that measure against a threshold, and the paper's words. The
mean over runs gets a 95 % percentile-bootstrap interval (:func:`ibsr.stats.bootstrap_mean_ci`)
and the verdict is decided by the interval alone (:meth:`Test.verdict`): ``holds`` when the
whole interval satisfies the test, ``fails`` when none of it does, ``inconclusive``
otherwise. Comparisons between learners are paired: run ``i`` of every condition of a scene
uses the same seeds (docs/design.md §7), so the per-run difference is the measure.

Every predicate is documented in ``docs/claims.md`` (what is measured, over which runs and
episodes, the threshold); the command that runs them is :mod:`ibsr.experiment.claims_study`.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ibsr import stats
from ibsr.experiment.records import RunArrays

__all__ = [
    "CLAIMS",
    "KINDS",
    "SCENE_1",
    "SCENE_2",
    "VERDICTS",
    "ClaimSpec",
    "Runs",
    "Test",
    "convergence_step",
    "curve_min_step",
    "episode_mean_curve",
    "episode_slope",
    "episode_values",
    "evaluate_claim",
    "evaluate_claims",
    "late_episodes",
    "shape_score",
    "zero_crossing_step",
]

#: The paper's scene 1 (the maze) and scene 2 (the scattered obstacles), as ibsr names them.
SCENE_1 = "maze4x4"
SCENE_2 = "scatter6x6"
#: The verdicts, in the order the matrix explains them.
VERDICTS = ("holds", "fails", "inconclusive")
#: What a claim is about: the shape of curves and episode trends the paper describes
#: (``shape``, which picks the reconstruction that best matches the paper), a ranking of
#: the learners (``ranking``), or the CPU cost (``cost``).
KINDS = ("shape", "ranking", "cost")

#: The runs of one reconstruction: ``runs[paper scene][learner]``.
Runs = Mapping[str, Mapping[str, RunArrays]]
Q_SR, QBIAS, IBSR = "q-sr", "tosl-qbiassr", "tosl-ibsr"


@dataclass(frozen=True)
class Test:
    """``mean op threshold`` decided by a 95 % interval ``[lo, hi]`` of the mean.

    ``op`` is ``">"``, ``"<"`` or ``"between"`` (``threshold`` then is ``(a, b)``, open at
    both ends). A test holds when every value of the interval passes it and fails when none
    does, so ``> 0`` fails on ``[0, 0]`` (nothing above 0) and ``between (0, 1)`` fails on
    ``[1, 1]``.

    >>> Test(">", 0.0).verdict(0.1, 0.4), Test(">", 0.0).verdict(-0.1, 0.4)
    ('holds', 'inconclusive')
    >>> Test(">", 0.0).verdict(0.0, 0.0), Test("between", (250, 1000)).verdict(1200, 1300)
    ('fails', 'fails')
    """

    op: Literal[">", "<", "between"]
    threshold: float | tuple[float, float]

    def verdict(self, lo: float, hi: float) -> str:
        """``holds``, ``fails`` or ``inconclusive`` for the interval ``[lo, hi]``."""
        if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
            raise ValueError(f"not an interval: [{lo}, {hi}]")
        if self.op == "between":
            a, b = self.threshold  # type: ignore[misc]
            if a < lo and hi < b:
                return "holds"
            return "fails" if hi <= a or lo >= b else "inconclusive"
        t = float(self.threshold)  # type: ignore[arg-type]
        if self.op == ">":
            return "holds" if lo > t else "fails" if hi <= t else "inconclusive"
        if self.op == "<":
            return "holds" if hi < t else "fails" if lo >= t else "inconclusive"
        raise ValueError(f"unknown test {self.op!r}")

    def describe(self) -> str:
        """The test in words for the tables: ``> 0``, ``in (250, 1000)``."""
        if self.op == "between":
            a, b = self.threshold  # type: ignore[misc]
            return f"in ({a:g}, {b:g})"
        return f"{self.op} {float(self.threshold):g}"  # type: ignore[arg-type]


@dataclass(frozen=True)
class ClaimSpec:
    """One claim of the paper: its id, the paper's words, the scene (``both`` for a claim of
    the two scenes together), what is measured per run, the test and the kind."""

    id: str
    text: str
    scene: str
    measure: str
    test: Test
    kind: str
    per_run: Callable[[Runs], NDArray[np.float64]]


# ---- per-run measures ------------------------------------------------------------------------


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


def _cpu_per_step(arrays: RunArrays) -> NDArray[np.float64]:
    """CPU microseconds per simulated step (learner and task, the run thread's CPU time)."""
    return 1e6 * arrays.cpu_total_s / np.maximum(arrays.steps, 1.0)


def _take(runs: Runs, scene: str, learner: str) -> RunArrays:
    try:
        return runs[scene][learner]
    except KeyError:
        raise ValueError(f"the claims need the runs of {learner} in {scene}") from None


def _paired(*values: NDArray[np.float64]) -> None:
    sizes = {v.shape[0] for v in values}
    if len(sizes) != 1:
        raise ValueError(f"paired measures need the same runs in every condition, got {sizes}")


def _curve(scene: str, learner: str, f: Callable[[NDArray[np.float64]], Any]) -> Any:
    return lambda runs: np.asarray(f(episode_mean_curve(_take(runs, scene, learner))), float)


def _difference(scene: str, a: str, b: str, measure: Callable[[RunArrays], Any]) -> Any:
    def per_run(runs: Runs) -> NDArray[np.float64]:
        va, vb = measure(_take(runs, scene, a)), measure(_take(runs, scene, b))
        _paired(va, vb)
        return np.asarray(va - vb, float)

    return per_run


def _final(arrays: RunArrays) -> NDArray[np.float64]:
    return episode_mean_curve(arrays)[:, -1]


def _qsr_late_failures(runs: Runs) -> NDArray[np.float64]:
    a = _take(runs, SCENE_1, Q_SR)
    _, late = late_episodes(a.n_episodes)
    return 1.0 - a.reached_goal[:, late].mean(axis=1)


def _lead(e: int) -> Callable[[Runs], NDArray[np.float64]]:
    """TOSL-QBIASSR's lead over Q-SR in episode value, episode ``e`` (-1: the last)."""
    return _difference(SCENE_1, QBIAS, Q_SR, lambda a: episode_values(a)[:, e])


def _lead_change(runs: Runs) -> NDArray[np.float64]:
    return _lead(-1)(runs) - _lead(0)(runs)


def _slope(scene: str, learner: str) -> Callable[[Runs], NDArray[np.float64]]:
    return lambda runs: episode_slope(episode_values(_take(runs, scene, learner)))


def _qsr_success(runs: Runs) -> NDArray[np.float64]:
    return _take(runs, SCENE_2, Q_SR).reached_goal.mean(axis=1, dtype=np.float64)


def _qsr_best_episode(runs: Runs) -> NDArray[np.float64]:
    return episode_values(_take(runs, SCENE_2, Q_SR)).max(axis=1)


def _qbias_success(runs: Runs) -> NDArray[np.float64]:
    return _take(runs, SCENE_2, QBIAS).reached_goal.mean(axis=1, dtype=np.float64)


def _qbias_later_success(runs: Runs) -> NDArray[np.float64]:
    a = _take(runs, SCENE_2, QBIAS)
    early, late = late_episodes(a.n_episodes)
    goal = a.reached_goal.astype(np.float64)
    return goal[:, late].mean(axis=1) - goal[:, early].mean(axis=1)


def _ibsr_first_episode_margin(runs: Runs) -> NDArray[np.float64]:
    first = {lr: episode_values(_take(runs, SCENE_2, lr))[:, 0] for lr in (Q_SR, QBIAS, IBSR)}
    _paired(*first.values())
    return first[IBSR] - np.maximum(first[Q_SR], first[QBIAS])


def _worst_scene_margin(margin: Callable[[Runs, str], NDArray[np.float64]]) -> Any:
    """The smaller of a per-run margin in the two scenes: > 0 only where both are."""

    def per_run(runs: Runs) -> NDArray[np.float64]:
        m1, m2 = margin(runs, SCENE_1), margin(runs, SCENE_2)
        _paired(m1, m2)
        return np.minimum(m1, m2)

    return per_run


def _best_reward_margin(runs: Runs, scene: str) -> NDArray[np.float64]:
    v = {lr: _final(_take(runs, scene, lr)) for lr in (Q_SR, QBIAS, IBSR)}
    _paired(*v.values())
    return v[IBSR] - np.maximum(v[Q_SR], v[QBIAS])


def _fastest_margin(runs: Runs, scene: str) -> NDArray[np.float64]:
    v = {
        lr: convergence_step(episode_mean_curve(_take(runs, scene, lr)))
        for lr in (Q_SR, QBIAS, IBSR)
    }
    _paired(*v.values())
    return np.minimum(v[Q_SR], v[QBIAS]) - v[IBSR]


def _cpu_margin(slower: str, faster: str) -> Any:
    def margin(runs: Runs, scene: str) -> NDArray[np.float64]:
        return _difference(scene, slower, faster, _cpu_per_step)(runs)

    return _worst_scene_margin(margin)


def _scene_2_costlier(runs: Runs) -> NDArray[np.float64]:
    diffs = []
    for lr in (Q_SR, QBIAS, IBSR):
        d1, d2 = _cpu_per_step(_take(runs, SCENE_1, lr)), _cpu_per_step(_take(runs, SCENE_2, lr))
        _paired(d1, d2)
        diffs.append(d2 - d1)
    return np.mean(diffs, axis=0)


def _curve_claims(learner: str) -> list[ClaimSpec]:
    name = {Q_SR: "Q-SR", QBIAS: "TOSL-QBIASSR", IBSR: "TOSL-iBSR"}[learner]
    fig5 = f"{name}'s mean-average reward averaged over the episodes (Fig. 5)"
    return [
        ClaimSpec(
            f"s1.curve_negative.{learner}",
            f"Scene 1: {name}'s curve starts negative (Fig. 5)",
            SCENE_1,
            f"minimum of {fig5}",
            Test("<", 0.0),
            "shape",
            _curve(SCENE_1, learner, lambda c: c.min(axis=1)),
        ),
        ClaimSpec(
            f"s1.curve_min_step.{learner}",
            f"Scene 1: {name}'s curve bottoms out at about 500 steps (Fig. 5)",
            SCENE_1,
            f"step of the minimum of {fig5}",
            Test("between", (250.0, 1000.0)),
            "shape",
            _curve(SCENE_1, learner, curve_min_step),
        ),
        ClaimSpec(
            f"s1.curve_zero_step.{learner}",
            f"Scene 1: {name}'s curve pulls up to 0 only after about 500 steps (Fig. 5)",
            SCENE_1,
            f"first step after the minimum where {fig5} is >= 0 (the episode's length if never)",
            # Crossing after 500 steps, but within the paper's 3600: a curve that never gets
            # back to 0 (censored at the episode's length) does not pull up.
            Test("between", (500.0, 3600.0)),
            "shape",
            _curve(SCENE_1, learner, zero_crossing_step),
        ),
    ]


#: The claims, in the order of the paper's §V.
CLAIMS: tuple[ClaimSpec, ...] = (
    *_curve_claims(Q_SR),
    *_curve_claims(QBIAS),
    *_curve_claims(IBSR),
    ClaimSpec(
        "s1.final_ibsr_gt_qbias",
        "Scene 1: at step 3600 TOSL-iBSR > TOSL-QBIASSR (Fig. 5)",
        SCENE_1,
        "TOSL-iBSR's minus TOSL-QBIASSR's Fig. 5 curve at its last step, paired by run",
        Test(">", 0.0),
        "ranking",
        _difference(SCENE_1, IBSR, QBIAS, _final),
    ),
    ClaimSpec(
        "s1.final_qbias_gt_qsr",
        "Scene 1: at step 3600 TOSL-QBIASSR > Q-SR (Fig. 5)",
        SCENE_1,
        "TOSL-QBIASSR's minus Q-SR's Fig. 5 curve at its last step, paired by run",
        Test(">", 0.0),
        "ranking",
        _difference(SCENE_1, QBIAS, Q_SR, _final),
    ),
    ClaimSpec(
        "s1.qsr_fails_late",
        "Scene 1: Q-SR does not complete the task in every episode after episode 4",
        SCENE_1,
        "Q-SR's fraction of episodes 5-6 without reaching the goal",
        Test(">", 0.0),
        "shape",
        _qsr_late_failures,
    ),
    ClaimSpec(
        "s1.qbias_early_lead",
        "Scene 1: TOSL-QBIASSR starts with a higher episode reward (Fig. 9)",
        SCENE_1,
        "TOSL-QBIASSR's minus Q-SR's episode-1 final average reward, paired by run",
        Test(">", 0.0),
        "shape",
        _lead(0),
    ),
    ClaimSpec(
        "s1.qbias_lead_lost",
        "Scene 1: TOSL-QBIASSR does not keep that lead (Fig. 9)",
        SCENE_1,
        "TOSL-QBIASSR's lead over Q-SR in the last episode minus its lead in episode 1",
        Test("<", 0.0),
        "shape",
        _lead_change,
    ),
    ClaimSpec(
        "s1.ibsr_improves",
        "Scene 1: TOSL-iBSR improves from episode to episode (Fig. 9)",
        SCENE_1,
        "least-squares slope of TOSL-iBSR's final average reward over the episodes",
        Test(">", 0.0),
        "ranking",
        _slope(SCENE_1, IBSR),
    ),
    ClaimSpec(
        "s2.qsr_never_reaches_goal",
        "Scene 2: Q-SR never reaches the goal",
        SCENE_2,
        "Q-SR's fraction of episodes that reached the goal",
        Test("<", 1e-9),
        "shape",
        _qsr_success,
    ),
    ClaimSpec(
        "s2.qsr_negative_every_episode",
        "Scene 2: Q-SR's average reward is negative in every episode (Fig. 14)",
        SCENE_2,
        "Q-SR's best episode's final average reward",
        Test("<", 0.0),
        "shape",
        _qsr_best_episode,
    ),
    ClaimSpec(
        "s2.qbias_steady_some",
        "Scene 2: TOSL-QBIASSR reaches a steady value only in some episodes",
        SCENE_2,
        "TOSL-QBIASSR's fraction of episodes that reached the goal (and so latched)",
        Test("between", (0.0, 1.0)),
        "shape",
        _qbias_success,
    ),
    ClaimSpec(
        "s2.qbias_steady_late",
        "Scene 2: ... and those come after about episode 4",
        SCENE_2,
        "TOSL-QBIASSR's success rate in episodes 5-6 minus in episodes 1-4",
        Test(">", 0.0),
        "shape",
        _qbias_later_success,
    ),
    ClaimSpec(
        "s2.ibsr_starts_highest",
        "Scene 2: TOSL-iBSR starts with the highest value (Fig. 14)",
        SCENE_2,
        "TOSL-iBSR's minus the better baseline's episode-1 final average reward, paired",
        Test(">", 0.0),
        "ranking",
        _ibsr_first_episode_margin,
    ),
    ClaimSpec(
        "s2.ibsr_improves",
        "Scene 2: TOSL-iBSR keeps improving (Fig. 14)",
        SCENE_2,
        "least-squares slope of TOSL-iBSR's final average reward over the episodes",
        Test(">", 0.0),
        "ranking",
        _slope(SCENE_2, IBSR),
    ),
    ClaimSpec(
        "both.ibsr_best_reward",
        "Both scenes: TOSL-iBSR has the best mean-average reward",
        "both",
        "TOSL-iBSR's minus the better baseline's mean-average reward, the smaller of the "
        "two scenes, paired",
        Test(">", 0.0),
        "ranking",
        _worst_scene_margin(_best_reward_margin),
    ),
    ClaimSpec(
        "both.ibsr_fastest",
        "Both scenes: TOSL-iBSR converges fastest",
        "both",
        "the faster baseline's minus TOSL-iBSR's convergence step of the Fig. 5/10 curve "
        "(within 5 % of its range of its final value), the smaller of the two scenes",
        Test(">", 0.0),
        "ranking",
        _worst_scene_margin(_fastest_margin),
    ),
    ClaimSpec(
        "both.cpu_ibsr_lt_qsr",
        "Both scenes: CPU time per step TOSL-iBSR < Q-SR (Table 1)",
        "both",
        "Q-SR's minus TOSL-iBSR's CPU µs per simulated step, the smaller of the scenes",
        Test(">", 0.0),
        "cost",
        _cpu_margin(Q_SR, IBSR),
    ),
    ClaimSpec(
        "both.cpu_qsr_lt_qbias",
        "Both scenes: CPU time per step Q-SR < TOSL-QBIASSR (Table 1)",
        "both",
        "TOSL-QBIASSR's minus Q-SR's CPU µs per simulated step, the smaller of the scenes",
        Test(">", 0.0),
        "cost",
        _cpu_margin(QBIAS, Q_SR),
    ),
    ClaimSpec(
        "both.cpu_scene2_costlier",
        "Scene 2 costs more CPU time per step than scene 1 (Table 1)",
        "both",
        "scene 2's minus scene 1's CPU µs per simulated step, mean of the 3 learners",
        Test(">", 0.0),
        "cost",
        _scene_2_costlier,
    ),
)


def shape_score(results: Sequence[Mapping[str, Any]]) -> int:
    """How well one reconstruction's claims match the paper's described shapes: the
    ``shape`` claims that hold minus those that fail (the rankings of learners and the CPU
    costs do not count).

    >>> shape_score([{"kind": "shape", "verdict": "holds"}, {"kind": "ranking",
    ...     "verdict": "holds"}, {"kind": "shape", "verdict": "fails"}])
    0
    """
    verdicts = [r["verdict"] for r in results if r["kind"] == "shape"]
    return verdicts.count("holds") - verdicts.count("fails")


def evaluate_claim(
    claim: ClaimSpec, runs: Runs, *, seed: int = 0, n_resamples: int = stats.DEFAULT_RESAMPLES
) -> dict[str, Any]:
    """One claim on one reconstruction's runs: ``{"id", "text", "scene", "measure", "test",
    "kind", "value", "ci95", "n", "verdict"}``.

    ``value`` is the mean of the per-run measure and ``ci95`` its percentile-bootstrap
    interval, drawn with ``seed`` plus a fixed offset of the claim's id (so adding a claim
    never changes another's interval).
    """
    values = np.asarray(claim.per_run(runs), dtype=np.float64)
    if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
        raise ValueError(f"claim {claim.id}: the per-run measure must be finite, got {values}")
    offset = zlib.crc32(claim.id.encode())
    lo, hi = stats.bootstrap_mean_ci(values, seed=seed + offset, n_resamples=n_resamples)
    return {
        "id": claim.id,
        "text": claim.text,
        "scene": claim.scene,
        "measure": claim.measure,
        "test": claim.test.describe(),
        "kind": claim.kind,
        "value": float(values.mean()),
        "ci95": [lo, hi],
        "n": int(values.size),
        "verdict": claim.test.verdict(lo, hi),
    }


def evaluate_claims(
    runs: Runs,
    *,
    claims: tuple[ClaimSpec, ...] = CLAIMS,
    seed: int = 0,
    n_resamples: int = stats.DEFAULT_RESAMPLES,
) -> list[dict[str, Any]]:
    """Every claim (:data:`CLAIMS` by default) on one reconstruction's runs, in order."""
    return [evaluate_claim(c, runs, seed=seed, n_resamples=n_resamples) for c in claims]
