"""The files of an experiment: CSV that survives awkward labels, and atomic writes."""

import csv
import os
import stat

import numpy as np
import pytest

from ibsr import experiment, plots
from ibsr.atomic import atomic_write


def constant_condition(scene, learner, reward, runs=2, episodes=2, steps=3):
    """A condition whose runs all earn ``reward`` at every step."""
    records = []
    for _ in range(runs):
        rewards = np.full((episodes, steps), float(reward))
        records.append(
            {
                "rewards": rewards,
                "average_reward": rewards.copy(),
                "reached_goal": np.zeros(episodes, bool),
                "first_goal_step": np.full(episodes, -1),
                "collisions": np.zeros(episodes, np.int64),
                "path_length": np.zeros(episodes),
                "cpu_learner_s": 1.0,
                "cpu_env_s": 1.0,
                "cpu_total_s": 2.0,
                "wall_learner_s": 1.0,
                "wall_env_s": 1.0,
                "wall_total_s": 2.0,
                "steps": episodes * steps,
            }
        )
    arrays = experiment.stack_runs(records)
    summary = experiment.summarize_condition(arrays, n_resamples=50)
    return experiment.ConditionResult(scene, "grid", learner, {}, 0, arrays, 0.0, summary)


AWKWARD = ["my,scene", 'say "hi"', "two\nlines"]


@pytest.mark.parametrize("label", AWKWARD)
def test_curves_csv_keeps_a_label_with_a_comma_quote_or_newline_in_its_column(tmp_path, label):
    conditions = [
        constant_condition(label, "q-sr", 2.5),
        constant_condition("maze4x4", "tosl,ibsr", -1.0),
    ]
    bands = [experiment.curve_bands(c.arrays, n_resamples=20) for c in conditions]
    path = experiment.write_curves_csv(tmp_path / "curves.csv", conditions, bands)
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 2 * 3  # conditions x episodes x steps
    assert all(len(row) == 8 and None not in row for row in rows)
    first, last = rows[0], rows[-1]
    assert (first["scene"], first["learner"], first["episode"], first["step"]) == (
        label,
        "q-sr",
        "0",
        "0",
    )
    # Every run earned the same reward: the mean and both band ends are that reward.
    for key in ("mean_reward", "mean_average_reward", "ci95_lo", "ci95_hi"):
        assert float(first[key]) == 2.5 and float(last[key]) == -1.0
    assert (last["scene"], last["learner"], last["episode"], last["step"]) == (
        "maze4x4",
        "tosl,ibsr",
        "1",
        "2",
    )


def test_episodes_csv_columns_are_the_rows_keys_and_survive_a_comma(tmp_path):
    c = constant_condition("my,scene", "q-sr", 1.0)
    rows = list(experiment.episodes_rows(c.arrays, {"scene": c.scene, "learner": c.learner}))
    columns = experiment.episode_columns(["scene", "learner"], traps=False)
    assert all(list(row) == columns for row in rows)
    experiment.write_csv(tmp_path / "episodes.csv", rows, columns)
    with (tmp_path / "episodes.csv").open(newline="") as f:
        back = list(csv.DictReader(f))
    assert [r["scene"] for r in back] == ["my,scene"] * 4
    assert [r["run"] for r in back] == ["0", "0", "1", "1"]
    assert {r["first_goal_step"] for r in back} == {"-1"}


def test_atomic_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "sub" / "a.json"
    with atomic_write(target) as f:
        f.write("old")
    with atomic_write(target) as f:
        f.write("new")
        assert target.read_text() == "old"  # nothing visible before the block ends
    assert target.read_text() == "new"
    assert os.listdir(target.parent) == ["a.json"]


def test_atomic_write_failure_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    target = tmp_path / "table.md"
    target.write_text("complete table\n")

    class Boom(Exception):
        pass

    with pytest.raises(Boom), atomic_write(target) as f:
        f.write("half a tab")
        raise Boom
    assert target.read_text() == "complete table\n"
    assert os.listdir(tmp_path) == ["table.md"]


def test_atomic_write_is_binary_on_request_and_honours_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        with atomic_write(tmp_path / "b.bin", binary=True) as f:
            f.write(b"\x00\x01\r\n")
    finally:
        os.umask(old)
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01\r\n"
    # What a plain open() would give under that umask, not tempfile's private 0o600.
    assert stat.S_IMODE((tmp_path / "b.bin").stat().st_mode) == 0o640


def test_text_is_written_without_newline_translation(tmp_path):
    path = experiment.write_text(tmp_path / "t.md", "a\nb\r\n")
    assert path.read_bytes() == b"a\nb\r\n"


def test_a_figure_that_fails_to_render_leaves_no_file(tmp_path):
    band = plots.Band(np.zeros((1, 5)), np.zeros((1, 5)), np.zeros((1, 5)))
    target = tmp_path / "fig.unknownformat"
    with pytest.raises(ValueError, match="unknownformat"):
        plots.plot_episode_curves(band, target, title="t")
    assert os.listdir(tmp_path) == []
