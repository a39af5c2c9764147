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
from ibsr.experiment import claim_measures as m
from ibsr.experiment.claim_measures import IBSR, Q_SR, QBIAS, SCENE_1, SCENE_2, Runs

__all__ = [
    "CLAIMS",
    "KINDS",
    "SCENE_1",
    "SCENE_2",
    "VERDICTS",
    "ClaimSpec",
    "Runs",
    "Test",
    "evaluate_claim",
    "evaluate_claims",
    "shape_score",
]

#: The verdicts, in the order the matrix explains them.
VERDICTS = ("holds", "fails", "inconclusive")
#: What a claim is about: the shape of curves and episode trends the paper describes
#: (``shape``, which picks the reconstruction that best matches the paper), a ranking of
#: the learners (``ranking``), or the CPU cost (``cost``).
KINDS = ("shape", "ranking", "cost")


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
            m.curve(SCENE_1, learner, lambda c: c.min(axis=1)),
        ),
        ClaimSpec(
            f"s1.curve_min_step.{learner}",
            f"Scene 1: {name}'s curve bottoms out at about 500 steps (Fig. 5)",
            SCENE_1,
            f"step of the minimum of {fig5}",
            Test("between", (250.0, 1000.0)),
            "shape",
            m.curve(SCENE_1, learner, m.curve_min_step),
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
            m.curve(SCENE_1, learner, m.zero_crossing_step),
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
        m.difference(SCENE_1, IBSR, QBIAS, m.final),
    ),
    ClaimSpec(
        "s1.final_qbias_gt_qsr",
        "Scene 1: at step 3600 TOSL-QBIASSR > Q-SR (Fig. 5)",
        SCENE_1,
        "TOSL-QBIASSR's minus Q-SR's Fig. 5 curve at its last step, paired by run",
        Test(">", 0.0),
        "ranking",
        m.difference(SCENE_1, QBIAS, Q_SR, m.final),
    ),
    ClaimSpec(
        "s1.qsr_fails_late",
        "Scene 1: Q-SR does not complete the task in every episode after episode 4",
        SCENE_1,
        "Q-SR's fraction of episodes 5-6 without reaching the goal",
        Test(">", 0.0),
        "shape",
        m.qsr_late_failures,
    ),
    ClaimSpec(
        "s1.qbias_early_lead",
        "Scene 1: TOSL-QBIASSR starts with a higher episode reward (Fig. 9)",
        SCENE_1,
        "TOSL-QBIASSR's minus Q-SR's episode-1 final average reward, paired by run",
        Test(">", 0.0),
        "shape",
        m.lead(0),
    ),
    ClaimSpec(
        "s1.qbias_lead_lost",
        "Scene 1: TOSL-QBIASSR does not keep that lead (Fig. 9)",
        SCENE_1,
        "TOSL-QBIASSR's lead over Q-SR in the last episode minus its lead in episode 1",
        Test("<", 0.0),
        "shape",
        m.lead_change,
    ),
    ClaimSpec(
        "s1.ibsr_improves",
        "Scene 1: TOSL-iBSR improves from episode to episode (Fig. 9)",
        SCENE_1,
        "least-squares slope of TOSL-iBSR's final average reward over the episodes",
        Test(">", 0.0),
        "ranking",
        m.slope(SCENE_1, IBSR),
    ),
    ClaimSpec(
        "s2.qsr_never_reaches_goal",
        "Scene 2: Q-SR never reaches the goal",
        SCENE_2,
        "Q-SR's fraction of episodes that reached the goal",
        Test("<", 1e-9),
        "shape",
        m.qsr_success,
    ),
    ClaimSpec(
        "s2.qsr_negative_every_episode",
        "Scene 2: Q-SR's average reward is negative in every episode (Fig. 14)",
        SCENE_2,
        "Q-SR's best episode's final average reward",
        Test("<", 0.0),
        "shape",
        m.qsr_best_episode,
    ),
    ClaimSpec(
        "s2.qbias_steady_some",
        "Scene 2: TOSL-QBIASSR reaches a steady value only in some episodes",
        SCENE_2,
        "TOSL-QBIASSR's fraction of episodes that reached the goal (and so latched)",
        Test("between", (0.0, 1.0)),
        "shape",
        m.qbias_success,
    ),
    ClaimSpec(
        "s2.qbias_steady_late",
        "Scene 2: ... and those come after about episode 4",
        SCENE_2,
        "TOSL-QBIASSR's success rate in episodes 5-6 minus in episodes 1-4",
        Test(">", 0.0),
        "shape",
        m.qbias_later_success,
    ),
    ClaimSpec(
        "s2.ibsr_starts_highest",
        "Scene 2: TOSL-iBSR starts with the highest value (Fig. 14)",
        SCENE_2,
        "TOSL-iBSR's minus the better baseline's episode-1 final average reward, paired",
        Test(">", 0.0),
        "ranking",
        m.ibsr_first_episode_margin,
    ),
    ClaimSpec(
        "s2.ibsr_improves",
        "Scene 2: TOSL-iBSR keeps improving (Fig. 14)",
        SCENE_2,
        "least-squares slope of TOSL-iBSR's final average reward over the episodes",
        Test(">", 0.0),
        "ranking",
        m.slope(SCENE_2, IBSR),
    ),
    ClaimSpec(
        "both.ibsr_best_reward",
        "Both scenes: TOSL-iBSR has the best mean-average reward",
        "both",
        "TOSL-iBSR's minus the better baseline's mean-average reward, the smaller of the "
        "two scenes, paired",
        Test(">", 0.0),
        "ranking",
        m.worst_scene_margin(m.best_reward_margin),
    ),
    ClaimSpec(
        "both.ibsr_fastest",
        "Both scenes: TOSL-iBSR converges fastest",
        "both",
        "the faster baseline's minus TOSL-iBSR's convergence step of the Fig. 5/10 curve "
        "(within 5 % of its range of its final value), the smaller of the two scenes",
        Test(">", 0.0),
        "ranking",
        m.worst_scene_margin(m.fastest_margin),
    ),
    ClaimSpec(
        "both.cpu_ibsr_lt_qsr",
        "Both scenes: CPU time per step TOSL-iBSR < Q-SR (Table 1)",
        "both",
        "Q-SR's minus TOSL-iBSR's CPU µs per simulated step, the smaller of the scenes",
        Test(">", 0.0),
        "cost",
        m.cpu_margin(Q_SR, IBSR),
    ),
    ClaimSpec(
        "both.cpu_qsr_lt_qbias",
        "Both scenes: CPU time per step Q-SR < TOSL-QBIASSR (Table 1)",
        "both",
        "TOSL-QBIASSR's minus Q-SR's CPU µs per simulated step, the smaller of the scenes",
        Test(">", 0.0),
        "cost",
        m.cpu_margin(QBIAS, Q_SR),
    ),
    ClaimSpec(
        "both.cpu_scene2_costlier",
        "Scene 2 costs more CPU time per step than scene 1 (Table 1)",
        "both",
        "scene 2's minus scene 1's CPU µs per simulated step, mean of the 3 learners",
        Test(">", 0.0),
        "cost",
        m.scene_2_costlier,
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
