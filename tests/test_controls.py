"""The named controls and selector readings (docs/design.md §12) from Python, and the goal
latch's ``latch_steps`` through ``run_experiment``, ``reproduce`` and the sweep arguments."""

import dataclasses

import numpy as np
import pytest

import ibsr
from ibsr import _core, experiment
from ibsr.experiment import ReproduceArgs, SweepArgs

CONTROLS = (
    "tosl-ibsr-paper",
    "tosl-ibsr-signfix",
    "tosl-ibsr-alpha0",
    "tosl-ibsr-alpha0-argmax",
    "q-ibsr",
    "tosl-sr",
    "tosl-ibsr-noqbias",
    "tosl-ibsr-noanneal",
)


def test_every_control_is_a_preset_with_its_documented_selector():
    assert set(CONTROLS) <= set(ibsr.Agent.presets())
    expected = {
        # name: (learner, selector, alpha, heuristic_weight, heuristic_sign, selection)
        "tosl-ibsr-paper": ("true_online_sarsa", "informed", 0.1, 1.0, "paper_literal", "argmax"),
        "tosl-ibsr-signfix": ("true_online_sarsa", "informed", 0.1, 1.0, "subtract", "argmax"),
        "tosl-ibsr-alpha0": ("true_online_sarsa", "informed", 0.0, 5.0, "subtract", "sample"),
        "tosl-ibsr-alpha0-argmax": (
            "true_online_sarsa",
            "informed",
            0.0,
            5.0,
            "subtract",
            "argmax",
        ),
        "q-ibsr": ("q_learning", "informed", 0.1, 5.0, "subtract", "sample"),
        "tosl-ibsr-noqbias": ("true_online_sarsa", "informed", 0.1, 5.0, "subtract", "sample"),
        "tosl-ibsr-noanneal": ("true_online_sarsa", "informed", 0.1, 5.0, "subtract", "sample"),
    }
    for name, want in expected.items():
        c = ibsr.Agent.preset_config(name)
        got = (
            c["learner"],
            c["selector"],
            c["alpha"],
            c["heuristic_weight"],
            c["heuristic_sign"],
            c["selection"],
        )
        assert got == want, name
        # q_bias is written only when off (saved agents from before it stay byte-identical).
        assert c.get("q_bias", True) is (name != "tosl-ibsr-noqbias"), name
        assert (c["epsilon"] == 0.0 and c["t_min"] == c["t_max"]) is (
            name == "tosl-ibsr-noanneal"
        ), name
    sr = ibsr.Agent.preset_config("tosl-sr")
    assert (sr["learner"], sr["selector"], sr["lrle"]) == ("true_online_sarsa", "boltzmann", False)


def test_q_bias_off_outside_the_informed_selector_is_a_config_error():
    with pytest.raises(ValueError, match="q_bias"):
        _core.Agent("q-sr", ibsr.StateSpace([4]), n_actions=9, q_bias=False)


def test_latch_zero_stops_at_the_first_arrival():
    (run,) = _core.run_experiment(
        "maze4x4", "gridworld", "tosl-ibsr", n_runs=1, seed=3, episodes=3, steps=400, latch_steps=0
    )
    reached = run["reached_goal"]
    assert reached.any()
    first = run["first_goal_step"]
    # One goal step per episode that reached it, and nothing simulated after it.
    np.testing.assert_array_equal(run["goal_steps"], reached.astype(np.int64))
    np.testing.assert_array_equal(run["learning_steps"][reached], first[reached] + 1)


def test_latch_steps_is_an_option_of_both_experiments(tmp_path):
    for cls in (ReproduceArgs, SweepArgs):
        assert {f.name: f.default for f in dataclasses.fields(cls)}["latch_steps"] == 5
    with pytest.raises(ValueError, match="--latch-steps"):
        experiment.reproduce(ReproduceArgs(latch_steps=-1, out=str(tmp_path / "bad")))


def test_reproduce_runs_the_controls_by_name(tmp_path):
    args = ReproduceArgs(
        task="gridworld",
        quick=True,
        scenes=("maze4x4",),
        learners=("tosl-ibsr-alpha0", "q-ibsr", "tosl-sr"),
        latch_steps=0,
        no_figures=True,
        out=str(tmp_path),
        bootstrap=20,
    )
    result = experiment.reproduce(args)
    assert [c.learner for c in result.conditions] == list(args.learners)
    for c in result.conditions:
        a = c.arrays
        # Latched at the first arrival: from the first goal step on, every step logs +R.
        for run, episode in zip(*np.nonzero(a.reached_goal), strict=True):
            first = int(a.first_goal_step[run, episode])
            assert (a.rewards[run, episode, first:] == 10.0).all(), c.learner
