"""``ibsr robustness`` from the command line: a tiny sweep end to end, ``ibsr report`` on its
directory, bad options (exit 2, nothing created) and the help."""

import json

import pytest
from cli_helpers import ibsr

from ibsr.experiment.robustness_plan import FACTORS, LEARNERS

TINY = [
    "--factors", "pose_source", "--level", "pose_source=truth,odometry", "--runs", "2",
    "--episodes", "2", "--steps", "30", "--bootstrap", "100", "--no-figures",
]  # fmt: skip


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "study"
    result = ibsr("robustness", *TINY, "--out", str(out), timeout=300)
    assert result.returncode == 0, result.stderr
    return out, result


def test_a_tiny_sweep_writes_its_files_and_prints_its_tables(tiny):
    out, result = tiny
    doc = json.loads((out / "robustness.json").read_text())
    assert list(doc["factors"]) == ["pose_source"]
    assert doc["factors"]["pose_source"]["levels"] == ["truth", "odometry"]
    assert doc["settings"]["runs"] == 2 and doc["settings"]["steps"] == 30
    for point in doc["points"].values():
        assert list(point["learners"]) == list(LEARNERS)
    assert "## pose source" in result.stdout and f"results in {out}" in result.stdout
    assert not (out / "INCOMPLETE").exists()
    assert not (out / "figures").exists()  # --no-figures


def test_report_rebuilds_the_directory_without_running(tiny):
    out, _ = tiny
    before = (out / "robustness.json").read_bytes()
    (out / "robustness.json").unlink()
    result = ibsr("report", str(out), "--no-figures")
    assert result.returncode == 0, result.stderr
    assert (out / "robustness.json").read_bytes() == before
    assert "runs/s" not in result.stderr  # nothing was run


def test_a_non_empty_directory_is_refused_unless_overwritten(tiny, tmp_path):
    other = tmp_path / "taken"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    refused = ibsr("robustness", *TINY, "--out", str(other))
    assert refused.returncode == 2 and "--overwrite" in refused.stderr
    assert (other / "notes.txt").read_text() == "mine"
    replaced = ibsr("robustness", *TINY, "--out", str(other), "--overwrite")
    assert replaced.returncode == 0, replaced.stderr
    assert not (other / "notes.txt").exists()
    out, _ = tiny
    assert (other / "robustness.json").read_bytes() == (out / "robustness.json").read_bytes()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--factors", "wind"], "unknown factor 'wind'"),
        (["--level", "density=0.15"], "factor 'density' has no level '0.15'"),
        (["--runs", "-3"], "--runs must be at least 1, got -3"),
        (["--seed", "-1"], "--seed must be in [0, 2**64)"),
    ],
)
def test_bad_options_exit_2_naming_them_before_anything_is_created(options, message, tmp_path):
    out = tmp_path / "never"
    result = ibsr("robustness", *options, "--out", str(out))
    assert result.returncode == 2
    assert result.stderr.startswith("ibsr robustness: error: ") and message in result.stderr
    assert not out.exists()


def test_the_help_names_every_option_and_factor():
    result = ibsr("robustness", "--help")
    assert result.returncode == 0
    for option in ("--quick", "--runs", "--out", "--seed", "--threads", "--backend", "--level"):
        assert option in result.stdout
    for factor in FACTORS:
        assert factor in result.stdout
