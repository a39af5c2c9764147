"""``ibsr claims --quick`` end to end: every claim evaluated on every reconstruction that
ran, the controls present, the files in the issue's schema, and a second run resumed."""

import io
import json
import math

import pytest
from cli_helpers import ibsr

import ibsr as ibsr_module
from ibsr.experiment import ClaimsArgs, run_claims
from ibsr.experiment.claims import CLAIMS, VERDICTS
from ibsr.experiment.reconstructions import CONTROLS, FACTORS
from ibsr.experiment.settings import PAPER_LEARNERS

CLAIM_KEYS = {"id", "text", "scene", "reconstruction", "measure", "value", "ci95", "verdict"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("claims")
    result = ibsr("claims", "--quick", "--out", str(out), timeout=1200)
    assert result.returncode == 0, result.stderr
    return out, result


def test_claims_json_has_the_issues_schema(quick):
    out, _ = quick
    doc = json.loads((out / "claims.json").read_text())
    assert set(doc) == {"claims", "reconstructions", "controls", "optimal_moves"}
    for row in doc["claims"]:
        assert set(row) == CLAIM_KEYS
        assert isinstance(row["value"], float) and math.isfinite(row["value"])
        lo, hi = row["ci95"]
        assert math.isfinite(lo) and math.isfinite(hi) and lo <= hi
        assert row["verdict"] in VERDICTS


def test_every_claim_is_evaluated_on_every_reconstruction_that_ran(quick):
    out, _ = quick
    doc = json.loads((out / "claims.json").read_text())
    ran = [n for n, r in doc["reconstructions"].items() if "stage" in r]
    assert "default" in ran
    evaluated = {(row["id"], row["reconstruction"]) for row in doc["claims"]}
    assert evaluated == {(c.id, name) for c in CLAIMS for name in ran}
    assert len(doc["claims"]) == len(CLAIMS) * len(ran)
    # Each reconstruction names every factor's level; the others say why they did not run
    # or which identical one did.
    for name, r in doc["reconstructions"].items():
        assert set(r["levels"]) == set(FACTORS)
        assert ("stage" in r) + ("unavailable" in r) + ("same_as" in r) == 1, name
    headlines = [n for n, r in doc["reconstructions"].items() if r.get("headline")]
    assert len(headlines) == 1
    default = doc["reconstructions"]["default"]
    assert default["task"] == "grid" and default["task_config"]["reward"]["goal_reward"] == 10


def test_the_controls_are_present(quick):
    out, _ = quick
    doc = json.loads((out / "claims.json").read_text())
    assert "default" in doc["controls"]
    for scenes in doc["controls"].values():
        assert set(scenes) == {"maze4x4", "scatter6x6"}
        for learners in scenes.values():
            assert set(learners) == set(PAPER_LEARNERS) | set(CONTROLS)
            for m in learners.values():
                assert 0.0 <= m["success_rate"]["mean"] <= 1.0


def test_claims_md_is_the_matrix_and_the_figures_follow_the_paper(quick):
    out, result = quick
    text = (out / "claims.md").read_text()
    for c in CLAIMS:
        assert f"`{c.id}`" in text
    doc = json.loads((out / "claims.json").read_text())
    headline = next(n for n, r in doc["reconstructions"].items() if r.get("headline"))
    assert f"**{headline}**" in text
    figures = {p.name for p in out.glob("figures/*/*.png")}
    for scene, first in (("maze4x4", 5), ("scatter6x6", 10)):
        assert f"fig{first:02d}_{scene}.png" in figures
        assert f"fig{first + 4:02d}_{scene}_episodes.png" in figures
        for k, learner in enumerate(PAPER_LEARNERS):
            assert f"fig{first + 1 + k:02d}_{scene}_{learner}.png" in figures
    assert f"headline: {headline}" in result.stdout


def test_a_second_run_on_the_same_directory_resumes_and_writes_the_same_claims(quick, tmp_path):
    out, _ = quick
    before = (out / "claims.json").read_bytes()
    again = ibsr("claims", "--quick", "--out", str(out), "--no-figures", timeout=1200)
    assert again.returncode == 0, again.stderr
    assert (out / "claims.json").read_bytes() == before
    assert "runs/s" not in again.stderr  # nothing was run


def test_bad_options_fail_before_anything_runs(tmp_path):
    bad = ibsr("claims", "--episodes", "1", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and "--episodes must be at least 2" in bad.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    ("changes", "error", "message"),
    [
        ({"episodes": 1}, "InvalidParameterError", "--episodes must be at least 2: the claims"),
        (
            {"episodes": 10**9},
            "InvalidParameterError",
            "`--episodes` = 1000000000: must be at most",
        ),
        ({"runs": 0}, "InvalidParameterError", "--runs must be at least 1, got 0"),
        ({"runs": 10**12}, "InvalidParameterError", "`--runs` = 1000000000000: must be at most"),
        (
            {"bootstrap": 10**9},
            "InvalidParameterError",
            "`--bootstrap` = 1000000000: must be at most",
        ),
        ({"threads": 10**6}, "InvalidParameterError", "`--threads` = 1000000: must be at most"),
        ({"chunk_runs": 0}, "InvalidParameterError", "--chunk-runs must be at least 1"),
        ({"steps": 2.5}, "InvalidTypeError", "--steps must be an integer"),
        ({"runs": True}, "InvalidTypeError", "--runs must be an integer"),
        ({"seed": "1"}, "InvalidTypeError", "--seed must be an integer"),
        ({"seed": -1}, "ConfigError", "--seed must be in"),
        ({"backend": "slurm"}, "ConfigError", "unknown backend 'slurm'"),
    ],
)
def test_bad_arguments_are_typed_errors_naming_them_and_create_nothing(
    changes, error, message, tmp_path
):
    out = tmp_path / "never"
    args = ClaimsArgs(**{"quick": True, **changes, "out": str(out)})
    with pytest.raises(getattr(ibsr_module, error), match=message.replace("*", r"\*")) as e:
        run_claims(args, stream=io.StringIO())
    assert isinstance(e.value, ibsr_module.IbsrError)
    assert not out.exists()


def test_the_optimal_routes_are_present(quick):
    out, _ = quick
    doc = json.loads((out / "claims.json").read_text())
    for scene, by_recon in doc["optimal_moves"].items():
        for name, moves in by_recon.items():
            # The wheels task has no cell moves, hence no optimal route.
            if doc["reconstructions"][name]["task"] == "grid":
                assert isinstance(moves, int) and moves > 0, (scene, name)
            else:
                assert moves is None, (scene, name)
    # Every grid reconstruction's controls show the first goal as a ratio to the optimum.
    for name, scenes in doc["controls"].items():
        if doc["reconstructions"][name]["task"] == "grid":
            for learners in scenes.values():
                for m in learners.values():
                    ratio = m["first_goal_moves_over_optimal"]
                    assert ratio["n"] == 0 or ratio["mean"] >= 1.0
