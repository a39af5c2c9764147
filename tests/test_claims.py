"""The claims' predicates and verdicts on synthetic runs whose answers are known by
construction (curves built to bottom out and cross zero at chosen steps, learners built to
differ by a chosen margin), independently of the simulator."""

import math

import numpy as np
import pytest

import ibsr
from ibsr.experiment import claim_measures as measures
from ibsr.experiment import claims as cl
from ibsr.experiment.claims_study import match_levels, runnable_match
from ibsr.experiment.config import learner_config
from ibsr.experiment.reconstructions import (
    DEFAULT_LEVELS,
    FACTORS,
    PAPER_SELECTOR,
    SIGNFIX_SELECTOR,
    Reconstruction,
    one_factor_products,
    unavailable,
)
from ibsr.experiment.records import RunArrays

RUNS, EPISODES, STEPS = 8, 6, 1200


def arrays(curves, reached=None, cpu_per_step=1e-6):
    """RunArrays whose average-reward curves are ``curves`` (runs, episodes, steps)."""
    curves = np.asarray(curves, dtype=np.float64)
    n, e, s = curves.shape
    reached = np.ones((n, e), bool) if reached is None else np.asarray(reached, bool)
    first = np.where(reached, 10.0, np.nan)
    zeros = np.zeros((n, e))
    steps = np.full(n, float(e * s))
    return RunArrays(
        rewards=curves.copy(),
        average_reward=curves,
        reached_goal=reached,
        first_goal_step=first,
        collisions=zeros,
        path_length=zeros,
        traps=None,
        trajectory=None,
        cpu_learner_s=np.zeros(n),
        cpu_env_s=np.zeros(n),
        cpu_total_s=np.asarray(cpu_per_step, float) * steps,
        wall_learner_s=np.zeros(n),
        wall_env_s=np.zeros(n),
        wall_total_s=np.asarray(cpu_per_step, float) * steps,
        steps=steps,
    )


def v_curve(minimum_at, zero_at, depth=-5.0, top=5.0, steps=STEPS):
    """A curve falling linearly to ``depth`` at ``minimum_at``, back to 0 at ``zero_at``,
    then on up to ``top`` at the end: bottom and zero crossing known by construction."""
    t = np.arange(steps, dtype=float)
    down = depth * t / minimum_at
    up = depth + (t - minimum_at) * (-depth) / (zero_at - minimum_at)
    return np.where(t <= minimum_at, down, np.minimum(up, top))


def flat(level):
    return np.full((RUNS, EPISODES, STEPS), float(level))


def with_noise(base, scale, seed):
    rng = np.random.default_rng(seed)
    return base + scale * rng.standard_normal(base.shape)


def paper_like():
    """Runs that satisfy the paper's every claim, by construction."""
    rng = np.random.default_rng(7)
    mins = rng.integers(450, 550, RUNS)
    curve = np.stack([np.stack([v_curve(m, m + 200)] * EPISODES) for m in mins])
    # TOSL-iBSR's curve climbs twice as fast after its minimum: it converges first.
    fast = np.stack([np.stack([v_curve(m, m + 100)] * EPISODES) for m in mins])
    improving = np.arange(EPISODES, dtype=float)[None, :, None]  # episode e is e higher
    s1 = {
        "q-sr": cl_arrays(curve - 1.0, late_failures=True, cpu=2e-6),
        "tosl-qbiassr": cl_arrays(curve - 0.5 + (2.0 - improving) * 0.5, cpu=3e-6),
        "tosl-ibsr": cl_arrays(fast + improving * 0.1, cpu=1e-6),
    }
    never = np.zeros((RUNS, EPISODES), bool)
    some = np.zeros((RUNS, EPISODES), bool)
    some[:, 4:] = rng.random((RUNS, 2)) < 0.6
    some[0, 5], some[1, 5] = True, False
    s2 = {
        "q-sr": arrays(with_noise(flat(-2.0), 0.1, 1), never, 4e-6),
        "tosl-qbiassr": arrays(with_noise(flat(-1.0), 0.1, 2), some, 5e-6),
        "tosl-ibsr": arrays(flat(3.0) + improving * 0.2, None, 3e-6),
    }
    return {cl.SCENE_1: s1, cl.SCENE_2: s2}


def cl_arrays(curves, *, late_failures=False, cpu=1e-6):
    reached = np.ones(curves.shape[:2], bool)
    if late_failures:
        reached[:, 5] = False
    return arrays(curves, reached, cpu)


def by_id(results):
    return {r["id"]: r for r in results}


@pytest.mark.parametrize(
    ("test", "interval", "verdict"),
    [
        (cl.Test(">", 0.0), (0.1, 0.4), "holds"),
        (cl.Test(">", 0.0), (-0.1, 0.4), "inconclusive"),
        (cl.Test(">", 0.0), (0.0, 0.0), "fails"),
        (cl.Test(">", 0.0), (-3.0, -1.0), "fails"),
        (cl.Test("<", 0.0), (-3.0, -1.0), "holds"),
        (cl.Test("<", 0.0), (0.0, 2.0), "fails"),
        (cl.Test("<", 0.0), (-1.0, 2.0), "inconclusive"),
        (cl.Test("between", (250, 1000)), (400, 600), "holds"),
        (cl.Test("between", (250, 1000)), (200, 600), "inconclusive"),
        (cl.Test("between", (250, 1000)), (1000, 1200), "fails"),
        (cl.Test("between", (0, 1)), (1.0, 1.0), "fails"),
        (cl.Test("between", (0, 1)), (0.2, 0.7), "holds"),
    ],
)
def test_a_verdict_is_decided_only_by_the_whole_interval(test, interval, verdict):
    assert test.verdict(*interval) == verdict


def test_a_verdict_needs_an_interval():
    with pytest.raises(ValueError, match="not an interval"):
        cl.Test(">", 0.0).verdict(1.0, 0.0)
    with pytest.raises(ValueError, match="not an interval"):
        cl.Test(">", 0.0).verdict(math.nan, 0.0)


def test_minimum_and_zero_crossing_are_found_where_the_curve_was_built_to_have_them():
    cases = [(100, 300), (499, 500), (700, 1150), (5, 6)]
    curves = np.stack([v_curve(m, z) for m, z in cases])
    assert measures.curve_min_step(curves).tolist() == [m for m, _ in cases]
    assert measures.zero_crossing_step(curves).tolist() == [z for _, z in cases]


def test_a_curve_that_never_gets_back_to_zero_crosses_at_the_episode_end():
    never = v_curve(300, 5000)  # would cross at 5000, beyond the 1200 steps
    assert measures.zero_crossing_step(never[None]).tolist() == [STEPS]
    # A positive start before the dip does not count as a crossing: it is before the minimum.
    dip = np.concatenate([[1.0, 1.0], v_curve(50, 80, steps=100)])
    assert measures.zero_crossing_step(dip[None]).tolist() == [2 + 80]


def test_convergence_is_the_first_step_staying_within_five_percent_of_the_range():
    t = np.arange(1000, dtype=float)
    # Rises to 10 at step 400 and stays: within 5 % of the range (0.5) from step 380 on.
    curve = np.minimum(t / 40.0, 10.0)
    expected = int(np.ceil((10.0 - 0.5) * 40.0))
    assert measures.convergence_step(curve[None]).tolist() == [expected]
    assert measures.convergence_step(np.ones((1, 50))).tolist() == [0]


def test_the_episode_slope_is_the_least_squares_slope():
    rng = np.random.default_rng(3)
    values = rng.normal(size=(5, 6))
    expected = [np.polyfit(np.arange(6), row, 1)[0] for row in values]
    np.testing.assert_allclose(measures.episode_slope(values), expected, rtol=1e-12)


def test_late_episodes_are_five_and_six_of_six_and_the_second_half_of_shorter_runs():
    early, late = measures.late_episodes(6)
    assert list(range(6))[early] == [0, 1, 2, 3] and list(range(6))[late] == [4, 5]
    early, late = measures.late_episodes(4)
    assert list(range(4))[early] == [0, 1] and list(range(4))[late] == [2, 3]
    with pytest.raises(ValueError, match="at least 2 episodes"):
        measures.late_episodes(1)


def test_runs_built_to_match_the_paper_satisfy_every_claim():
    results = cl.evaluate_claims(paper_like(), seed=1, n_resamples=2000)
    assert [r["id"] for r in results] == [c.id for c in cl.CLAIMS]
    failing = {r["id"]: (r["value"], r["ci95"]) for r in results if r["verdict"] != "holds"}
    assert not failing
    r = by_id(results)
    # The constructed minima lie in 450..549; Q-SR's curve is the V shifted down by 1, and
    # the V climbs 5 in 200 steps, so it crosses 0 200 + 40 steps after its minimum.
    assert 450 <= r["s1.curve_min_step.q-sr"]["value"] < 550
    assert r["s1.curve_zero_step.q-sr"]["value"] == pytest.approx(
        r["s1.curve_min_step.q-sr"]["value"] + 240
    )
    # Q-SR fails in episode 6 of every run: half of episodes 5-6.
    assert r["s1.qsr_fails_late"]["value"] == 0.5
    assert r["s1.final_ibsr_gt_qbias"]["ci95"][0] > 0


def test_runs_built_against_the_paper_fail_its_claims():
    good = paper_like()
    s1, s2 = dict(good[cl.SCENE_1]), dict(good[cl.SCENE_2])
    curve = np.stack([np.stack([v_curve(50, 100)] * EPISODES)] * RUNS)  # bottoms out early
    s1["q-sr"] = cl_arrays(curve + 3.0, cpu=0.5e-6)  # higher than TOSL-QBIASSR, cheaper
    s2["q-sr"] = arrays(flat(2.0), None, 4e-6)  # reaches the goal, positive
    s2["tosl-ibsr"] = arrays(flat(3.0) - np.arange(EPISODES)[None, :, None], None, 3e-6)
    r = by_id(cl.evaluate_claims({cl.SCENE_1: s1, cl.SCENE_2: s2}, seed=1, n_resamples=2000))
    for claim in (
        "s1.curve_min_step.q-sr",
        "s1.curve_zero_step.q-sr",
        "s1.final_qbias_gt_qsr",
        "s1.qsr_fails_late",
        "s2.qsr_never_reaches_goal",
        "s2.qsr_negative_every_episode",
        "s2.ibsr_improves",
        "both.cpu_ibsr_lt_qsr",
    ):
        assert r[claim]["verdict"] == "fails", (claim, r[claim])
    assert r["s1.curve_min_step.q-sr"]["value"] == 50
    # The V shifted up by 3 climbs 0.1 per step after its minimum: 0 is 30 steps early.
    assert r["s1.curve_zero_step.q-sr"]["value"] == 100 - 30


def test_a_claim_the_runs_cannot_decide_is_inconclusive():
    runs = paper_like()
    s1 = dict(runs[cl.SCENE_1])
    # TOSL-iBSR equal to TOSL-QBIASSR at the end up to symmetric noise: the paired
    # difference's interval straddles 0.
    base = s1["tosl-qbiassr"].average_reward
    noise = np.zeros_like(base)
    noise[:, :, -1] = np.array([1.0, -1.0] * (RUNS // 2))[:, None]
    s1["tosl-ibsr"] = cl_arrays(base + noise)
    r = by_id(cl.evaluate_claims({**runs, cl.SCENE_1: s1}, seed=1, n_resamples=2000))
    assert r["s1.final_ibsr_gt_qbias"]["value"] == pytest.approx(0.0, abs=1e-12)
    assert r["s1.final_ibsr_gt_qbias"]["verdict"] == "inconclusive"


def test_paired_claims_need_the_same_runs_and_every_learner():
    runs = paper_like()
    s2 = dict(runs[cl.SCENE_2])
    del s2["tosl-qbiassr"]
    with pytest.raises(ValueError, match="tosl-qbiassr in scatter6x6"):
        cl.evaluate_claims({**runs, cl.SCENE_2: s2})
    s1 = dict(runs[cl.SCENE_1])
    s1["tosl-ibsr"] = cl_arrays(flat(1.0)[:3])
    with pytest.raises(ValueError, match="same runs"):
        cl.evaluate_claims({**runs, cl.SCENE_1: s1})


def test_intervals_do_not_depend_on_the_other_claims():
    runs = paper_like()
    one = cl.evaluate_claims(runs, claims=cl.CLAIMS[5:6], seed=3, n_resamples=500)
    every = by_id(cl.evaluate_claims(runs, seed=3, n_resamples=500))
    assert one[0] == every[one[0]["id"]]


def test_the_shape_score_counts_only_shape_claims():
    results = cl.evaluate_claims(paper_like(), seed=1, n_resamples=500)
    shapes = sum(c.kind == "shape" for c in cl.CLAIMS)
    assert cl.shape_score(results) == shapes
    flipped = [{**r, "verdict": "fails"} if r["kind"] != "shape" else r for r in results]
    assert cl.shape_score(flipped) == shapes


def test_the_match_takes_per_factor_the_level_that_scored_best_above_the_default():
    centre = Reconstruction("default", DEFAULT_LEVELS)
    products = one_factor_products(centre)
    scores = {r.name: 0 for r in products}
    scores["default+goal=cell"] = 3
    scores["default+selector=signfix"] = 2
    scores["default+selector=paper"] = 5
    scores["default+task=wheels"] = -1
    levels = match_levels(centre, scores, products)
    assert levels == {**DEFAULT_LEVELS, "goal": "cell", "selector": "paper"}
    # Products that were not run (absent from the scores) are never chosen.
    del scores["default+selector=paper"]
    assert match_levels(centre, scores, products)["selector"] == "signfix"


def test_one_factor_products_change_exactly_one_factor():
    centre = Reconstruction("c", DEFAULT_LEVELS)
    products = one_factor_products(centre)
    assert products[0] is centre
    for p in products[1:]:
        changed = [f for f in DEFAULT_LEVELS if p.levels[f] != centre.levels[f]]
        assert len(changed) == 1 and p.name == f"c+{changed[0]}={p.levels[changed[0]]}"
    with pytest.raises(ValueError, match="no level"):
        Reconstruction("x", {**DEFAULT_LEVELS, "cell": "0.3"})


@pytest.mark.parametrize(
    ("overrides", "preset"),
    [(PAPER_SELECTOR, "tosl-ibsr-paper"), (SIGNFIX_SELECTOR, "tosl-ibsr-signfix")],
)
def test_the_selector_levels_are_the_selector_presets(overrides, preset):
    mine = learner_config("tosl-ibsr", overrides)
    theirs = ibsr.Agent.preset_config(preset)
    assert {**mine, "name": preset} == theirs


def test_a_curve_that_never_pulls_up_fails_the_zero_crossing_claim():
    runs = paper_like()
    s1 = dict(runs[cl.SCENE_1])
    s1["tosl-ibsr"] = cl_arrays(-np.ones((RUNS, EPISODES, 3600)))
    for lr in ("q-sr", "tosl-qbiassr"):  # the same episode length for the paired claims
        s1[lr] = cl_arrays(np.ones((RUNS, EPISODES, 3600)))
    r = by_id(cl.evaluate_claims({**runs, cl.SCENE_1: s1}, seed=1, n_resamples=500))
    assert r["s1.curve_zero_step.tosl-ibsr"]["value"] == 3600
    assert r["s1.curve_zero_step.tosl-ibsr"]["verdict"] == "fails"


def test_every_level_of_every_factor_runs_on_this_build():
    for factor, levels in FACTORS.items():
        for level in levels:
            recon = Reconstruction("r", {**DEFAULT_LEVELS, factor: level})
            assert unavailable(recon) is None, (factor, level, unavailable(recon))


def test_a_match_this_build_cannot_run_drops_its_weakest_change_first():
    centre = Reconstruction("default", DEFAULT_LEVELS)
    products = one_factor_products(centre)
    scores = {r.name: 0 for r in products}
    # The goal cell is a grid-task option: with the wheels task the match could not run.
    scores["default+goal=cell"] = 2
    scores["default+task=wheels"] = 5
    scores["default+latch=first"] = 1
    levels = runnable_match(centre, scores, products)
    assert levels == {**DEFAULT_LEVELS, "task": "wheels", "latch": "first"}
    assert unavailable(Reconstruction("m", levels)) is None
