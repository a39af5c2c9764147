"""ibsr.experiment's aggregation and output files, on run records built in the test.

The records here have the layout ``ibsr._core.run_experiment`` documents; their values are
chosen so every metric has a hand-computable answer. The end-to-end path through the real
runner is tested in test_cli.py.
"""

import csv
import doctest
import importlib
import inspect
import json
import math
import pkgutil

import numpy as np
import pytest

import ibsr
from ibsr import experiment


def make_record(
    rewards, first_goal, collisions, path, cpu=(1.0, 2.0, 3.5), wall=(2.0, 4.0, 8.0), traps=None
):
    rewards = np.asarray(rewards, dtype=np.float64)
    episodes, steps = rewards.shape
    rec = {
        "rewards": rewards,
        "average_reward": np.cumsum(rewards, axis=1) / np.arange(1, steps + 1),
        "reached_goal": np.asarray(first_goal) >= 0,
        "first_goal_step": np.asarray(first_goal, dtype=np.int64),
        "collisions": np.asarray(collisions, dtype=np.int64),
        "path_length": np.asarray(path, dtype=np.float64),
        "trajectory": np.zeros((episodes, steps + 1, 2)),
        "cpu_learner_s": cpu[0],
        "cpu_env_s": cpu[1],
        "cpu_total_s": cpu[2],
        "wall_learner_s": wall[0],
        "wall_env_s": wall[1],
        "wall_total_s": wall[2],
        "steps": episodes * steps,
    }
    if traps is not None:
        rec["traps"] = np.asarray(traps, dtype=np.int64)
    return rec


def two_runs():
    # Run 0: episode means 1.0 and 3.0; reaches the goal in episode 1 at step 2.
    r0 = make_record([[1, 1, 1, 1], [3, 3, 3, 3]], [-1, 2], [1, 0], [2.0, 4.0], traps=[0, 2])
    # Run 1: episode means -1.0 and 0.0; reaches at steps 1 and 3.
    r1 = make_record([[-1, -1, -1, -1], [0, 0, 0, 0]], [1, 3], [3, 5], [1.0, 1.0], traps=[1, 1])
    return [r0, r1]


def test_stack_runs_shapes_and_never_reached_is_nan():
    a = experiment.stack_runs(two_runs())
    assert (a.n_runs, a.n_episodes, a.steps_per_episode) == (2, 2, 4)
    assert math.isnan(a.first_goal_step[0, 0]) and a.first_goal_step[0, 1] == 2
    assert a.trajectory.shape == (2, 2, 5, 2)


def test_per_run_metrics_by_hand():
    m = experiment.per_run_metrics(experiment.stack_runs(two_runs()))
    assert m["mean_average_reward"].tolist() == [2.0, -0.5]
    assert m["final_episode_average_reward"].tolist() == [3.0, 0.0]
    assert m["success_rate"].tolist() == [0.5, 1.0]
    assert m["first_goal_step"].tolist() == [2.0, 2.0]
    assert m["collisions"].tolist() == [0.5, 4.0]
    assert m["path_length"].tolist() == [3.0, 1.0]
    assert m["traps"].tolist() == [1.0, 1.0]
    # CPU seconds per simulated step: 8 steps per run.
    assert m["cpu_learner"].tolist() == [1.0 / 8] * 2
    assert m["cpu_total"].tolist() == [3.5 / 8] * 2
    # Wall seconds apart from the CPU seconds.
    assert m["wall_learner"].tolist() == [2.0 / 8] * 2
    assert m["wall_total"].tolist() == [8.0 / 8] * 2


def test_summary_means_cis_and_per_episode():
    s = experiment.summarize_condition(experiment.stack_runs(two_runs()), seed=0, n_resamples=500)
    mar = s["mean_average_reward"]
    assert mar["mean"] == pytest.approx(0.75) and mar["n"] == 2
    # Two runs: every resample mean is one of -0.5, 0.75, 2.0.
    assert mar["ci95"][0] == pytest.approx(-0.5) and mar["ci95"][1] == pytest.approx(2.0)
    assert s["success_rate"]["mean"] == 0.75
    assert s["runs_reaching_goal"] == 2
    assert s["trap_events_total"] == 4
    assert s["cpu_time_per_step_s"]["simulator"]["mean"] == pytest.approx(2.0 / 8)
    assert s["wall_time_per_step_s"]["simulator"]["mean"] == pytest.approx(4.0 / 8)
    pe = s["per_episode"]
    assert [e["mean"] for e in pe["final_average_reward"]] == [0.0, 1.5]
    assert [e["mean"] for e in pe["success_rate"]] == [0.5, 1.0]
    # Episode 0: only run 1 reached the goal (step 1).
    assert pe["first_goal_step"][0] == {"mean": 1.0, "ci95": [1.0, 1.0], "n": 1}


def test_first_goal_step_is_null_when_no_run_reaches_the_goal():
    recs = [make_record([[0, 0]], [-1], [0], [0.0]) for _ in range(3)]
    s = experiment.summarize_condition(experiment.stack_runs(recs), n_resamples=100)
    assert s["first_goal_step"] == {"mean": None, "ci95": [None, None], "n": 0}
    assert s["success_rate"]["mean"] == 0.0
    assert "traps" not in s


def test_curve_bands_mean_is_the_mean_of_running_means():
    a = experiment.stack_runs(two_runs())
    b = experiment.curve_bands(a, n_resamples=200)
    assert b["mean_average_reward"].shape == (2, 4)
    assert np.allclose(b["mean_average_reward"], [[0.0] * 4, [1.5] * 4])
    assert np.all(b["ci95_lo"] <= b["mean_average_reward"])
    assert np.all(b["mean_average_reward"] <= b["ci95_hi"])


def test_stack_runs_rejects_missing_fields_and_ragged_runs():
    recs = two_runs()
    del recs[1]["collisions"]
    with pytest.raises(ValueError, match="collisions"):
        experiment.stack_runs(recs)
    recs = two_runs()
    recs[1] = make_record([[1, 1, 1]] * 2, [1, 1], [0, 0], [0.0, 0.0])
    with pytest.raises(ValueError, match="rewards"):
        experiment.stack_runs(recs)
    with pytest.raises(ValueError, match="no run records"):
        experiment.stack_runs([])


def condition(scene, learner, records):
    a = experiment.stack_runs(records)
    summary = experiment.summarize_condition(a, n_resamples=200)
    return experiment.ConditionResult(scene, "grid", learner, {}, 0, a, 0.1, summary)


def test_markdown_table_has_one_row_per_condition_with_cis():
    conditions = [
        condition("maze4x4", "q-sr", two_runs()),
        condition("scatter6x6", "tosl-ibsr", two_runs()),
    ]
    table = experiment.markdown_table(conditions)
    lines = table.strip().splitlines()
    assert len(lines) == 4
    assert lines[2].startswith("| maze4x4 | q-sr | 2 | 0.750 [")
    assert "traps" in lines[0]
    # CPU µs per step, learner: 1 s / 8 steps = 125000 µs; wall, total: 8 s / 8 steps.
    assert "125000.00" in lines[2]
    assert lines[0].endswith("| CPU µs/step total | wall µs/step total | traps / episode |")
    assert "1000000.0 [1000000.0, 1000000.0]" in lines[2]


def test_curves_and_episodes_csv_are_tidy(tmp_path):
    conditions = [condition("maze4x4", "q-sr", two_runs())]
    bands = [experiment.curve_bands(conditions[0].arrays, n_resamples=100)]
    experiment.write_curves_csv(tmp_path / "curves.csv", conditions, bands)
    rows = list(csv.DictReader((tmp_path / "curves.csv").open()))
    assert len(rows) == 2 * 4
    assert rows[5] == {
        "scene": "maze4x4",
        "learner": "q-sr",
        "episode": "1",
        "step": "1",
        "mean_reward": "1.5",
        "mean_average_reward": "1.5",
        "ci95_lo": rows[5]["ci95_lo"],
        "ci95_hi": rows[5]["ci95_hi"],
    }
    ep = list(experiment.episodes_rows(conditions[0].arrays, {"scene": "maze4x4"}))
    assert len(ep) == 4
    assert ep[0]["first_goal_step"] == -1 and ep[1]["first_goal_step"] == 2
    assert ep[3]["collisions"] == 5 and ep[3]["traps"] == 1


def test_write_json_turns_non_finite_numbers_into_null(tmp_path):
    p = experiment.write_json(tmp_path / "x.json", {"a": float("nan"), "b": np.float64(2.5)})
    text = p.read_text()
    assert json.loads(text) == {"a": None, "b": 2.5}
    assert "NaN" not in text


def test_parameter_grid_is_the_cartesian_product_with_fixed_values():
    grid = experiment.parameter_grid(
        ["heuristic_weight=0,1,5", "selection=sample,argmax"], ["lambda=0.5"]
    )
    assert len(grid) == 6
    assert grid[0] == {"lambda": 0.5, "heuristic_weight": 0, "selection": "sample"}
    assert grid[-1] == {"lambda": 0.5, "heuristic_weight": 5, "selection": "argmax"}
    assert experiment.parameter_grid([]) == [{}]


@pytest.mark.parametrize(
    ("specs", "fixed", "message"),
    [
        (["heuristic_weight"], [], "NAME=V1,V2"),
        (["=1,2"], [], "NAME=V1,V2"),
        (["w=1,,2"], [], "empty"),
        (["w=1,1"], [], "twice"),
        (["w=1", "w=2"], [], "swept twice"),
        (["w=1,2"], ["w=3"], "both swept and fixed"),
        ([], ["w=1,2"], "exactly one value"),
        (["w=[1]"], [], "scalars"),
    ],
)
def test_parameter_grid_rejects_bad_specs(specs, fixed, message):
    with pytest.raises(ValueError, match=message):
        experiment.parameter_grid(specs, fixed)


def test_task_params_nest_on_dots_and_reject_conflicts():
    got = experiment.parse_task_params(
        ["reward.kind=shaped", "reward.goal_reward=5", "move_time_limit=3"]
    )
    assert got == {"reward": {"kind": "shaped", "goal_reward": 5}, "move_time_limit": 3}
    for bad, message in [
        (["x"], "NAME=VALUE"),
        (["a..b=1"], "bad task parameter name"),
        (["a=1", "a=2"], "given twice"),
        (["a=1", "a.b=2"], "conflicts"),
    ]:
        with pytest.raises(ValueError, match=message):
            experiment.parse_task_params(bad)


def modules_of(names):
    """The modules named, with every submodule of a package among them."""
    for name in names:
        mod = importlib.import_module(name)
        yield mod
        for info in pkgutil.walk_packages(getattr(mod, "__path__", []), prefix=name + "."):
            yield importlib.import_module(info.name)


PUBLIC_MODULES = ["ibsr.experiment", "ibsr.stats", "ibsr.plots", "ibsr.cli", "ibsr.atomic"]


@pytest.mark.parametrize("mod", list(modules_of(PUBLIC_MODULES)), ids=lambda m: m.__name__)
def test_public_names_exist_and_are_documented(mod):
    assert mod.__doc__
    for name in mod.__all__:
        obj = getattr(mod, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert inspect.getdoc(obj), f"{mod.__name__}.{name} has no docstring"


def test_the_package_exports_each_submodules_public_names_it_lists():
    import ibsr.experiment as package

    assert len(package.__all__) == len(set(package.__all__))
    for name in package.__all__:
        obj = getattr(package, name)
        home = getattr(obj, "__module__", None)
        if home is not None and home.startswith("ibsr.experiment."):
            assert name in importlib.import_module(home).__all__, (name, home)


@pytest.mark.parametrize("module", ["ibsr.experiment", "ibsr.stats", "ibsr.atomic"])
def test_docstring_examples_run(module):
    attempted = 0
    for mod in modules_of([module]):
        result = doctest.testmod(mod)
        assert result.failed == 0, mod.__name__
        attempted += result.attempted
    assert attempted > 0


def _maze_copy(path):
    path.write_text(ibsr.Scene.builtin("maze4x4").to_toml())
    return str(path)


def test_check_scenes_rejects_two_files_whose_figures_would_share_a_name(tmp_path):
    (tmp_path / "a").mkdir()
    spaced = _maze_copy(tmp_path / "my office.toml")
    underscored = _maze_copy(tmp_path / "a" / "my_office.toml")
    with pytest.raises(ValueError, match=r"would both write their figures as '\*_my_office.png'"):
        experiment.check_scenes([spaced, underscored])
    # Stems that differ in a character the slug keeps stay apart; one file alone is fine.
    experiment.check_scenes([spaced, _maze_copy(tmp_path / "my-office.toml")])
    experiment.check_scenes([underscored, "maze4x4"])


def test_check_scenes_rejects_two_files_with_the_same_stem(tmp_path):
    (tmp_path / "a").mkdir()
    first = _maze_copy(tmp_path / "office.toml")
    second = _maze_copy(tmp_path / "a" / "office.toml")
    with pytest.raises(ValueError, match="would both be called 'office' in the results"):
        experiment.check_scenes([first, second])
