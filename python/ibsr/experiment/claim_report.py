"""The files of ``ibsr claims``: ``claims.json``, ``claims.md`` and the figures.

``claims.json`` has the schema of the issue that asked for it::

    {"claims": [{"id", "text", "scene", "reconstruction", "measure", "value",
                 "ci95": [lo, hi], "verdict"}, ...],
     "reconstructions": {name: {every parameter, "stage", "shape_score", ...}},
     "controls": {reconstruction: {scene: {learner: {metric: {"mean", "ci95", "n"}}}}},
     "optimal_moves": {scene: {reconstruction: int}}}

``claims.md`` is the matrix (claims x reconstructions: value, interval, verdict), the
reconstructions that ran and those that could not, the controls and the optimal routes.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from typing import IO, Any

import numpy as np

import ibsr
from ibsr import stats
from ibsr.experiment.claim_figures import claim_figures
from ibsr.experiment.claims import CLAIMS, SCENE_1, SCENE_2, VERDICTS, shape_score
from ibsr.experiment.claims_settings import ClaimsStudy
from ibsr.experiment.metrics import per_run_metrics
from ibsr.experiment.reconstructions import FACTORS, Reconstruction, name_slug
from ibsr.experiment.records import RunArrays
from ibsr.experiment.settings import PAPER_LEARNERS
from ibsr.experiment.tables import format_ci
from ibsr.experiment.writers import write_json, write_text

__all__ = ["claims_document", "claims_markdown", "optimal_moves", "write_claims_report"]


def optimal_moves(recon: Reconstruction, scene: str) -> int | None:
    """The fewest moves from start to goal on the task's own cell graph of ``recon``'s
    ``scene`` (``ibsr.Task.optimal_moves``), or ``None`` where the task has none."""
    task = ibsr.Task(recon.scenes[scene], recon.task, recon.task_params or None)
    moves = getattr(task, "optimal_moves", None)
    if moves is None:
        return None
    try:
        return int(moves())
    except (ibsr.IbsrError, ValueError):
        return None


def _control_metrics(arrays: RunArrays, optimum: int | None, seed: int, n: int) -> dict[str, Any]:
    runs = per_run_metrics(arrays)
    out = {
        m: stats.summarize(runs[m], seed=seed + k, n_resamples=n)
        for k, m in enumerate(("mean_average_reward", "success_rate", "first_goal_step"))
    }
    # first_goal_step is 0-based: reaching the goal at step k took k + 1 moves.
    ratio = (runs["first_goal_step"] + 1.0) / optimum if optimum else np.full(arrays.n_runs, np.nan)
    out["first_goal_moves_over_optimal"] = stats.summarize(ratio, seed=seed + 3, n_resamples=n)
    return out


def claims_document(study: ClaimsStudy) -> dict[str, Any]:
    """``claims.json``'s content (see the module)."""
    a = study.args
    rows = []
    for name, results in study.results.items():
        for r in results:
            rows.append(
                {
                    "id": r["id"],
                    "text": r["text"],
                    "scene": r["scene"],
                    "reconstruction": name,
                    "measure": f"{r['measure']}; the claim: mean {r['test']}",
                    "value": r["value"],
                    "ci95": r["ci95"],
                    "verdict": r["verdict"],
                }
            )
    recons: dict[str, Any] = {}
    for name, recon in study.reconstructions.items():
        recons[name] = {
            **recon.describe(),
            "stage": study.stages[name],
            "kind_of_claims": {c.id: c.kind for c in CLAIMS},
            "shape_score": shape_score(study.results[name]),
            "headline": name == study.headline,
            "with_controls": name in study.with_controls,
        }
    for name, other in study.same_as.items():
        recons[name] = {"same_as": other, "levels": dict(study.reconstructions[other].levels)}
    for name, (recon, reason) in study.skipped.items():
        recons[name] = {"levels": dict(recon.levels), "around": recon.around, "unavailable": reason}
    optimal = {
        scene: {name: optimal_moves(r, scene) for name, r in study.reconstructions.items()}
        for scene in (SCENE_1, SCENE_2)
    }
    controls: dict[str, Any] = {}
    for name in study.with_controls:
        controls[name] = {
            scene: {
                lr: {
                    "role": "paper learner" if lr in PAPER_LEARNERS else "control",
                    **_control_metrics(arrays, optimal[scene][name], a.seed, a.bootstrap),
                }
                for lr, arrays in study.runs[name][scene].items()
            }
            for scene in (SCENE_1, SCENE_2)
        }
    return {
        "claims": rows,
        "reconstructions": recons,
        "controls": controls,
        "optimal_moves": optimal,
    }


def _cell(r: Mapping[str, Any]) -> str:
    lo, hi = r["ci95"]
    return f"{r['value']:.3g} [{lo:.3g}, {hi:.3g}] **{r['verdict']}**"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def _changed(recon: Reconstruction) -> str:
    return (
        ", ".join(f"{f}={lv}" for f, lv in recon.levels.items() if lv != next(iter(FACTORS[f])))
        or "(the library's defaults)"
    )


def claims_markdown(study: ClaimsStudy, doc: Mapping[str, Any]) -> str:
    """``claims.md``: the matrix, the reconstructions, the controls (see the module)."""
    a = study.args
    names = list(study.results)
    lines = [
        "# The paper's claims, tested",
        "",
        f"`ibsr claims` with seed {a.seed}, {a.episodes} episodes x {a.steps} steps per run; "
        f"each cell: the mean of the claim's per-run measure, its 95 % bootstrap interval "
        f"over runs and the verdict (decided by the interval). Headline reconstruction: "
        f"**{study.headline}** (best match to the paper's described shapes). The "
        "predicates are documented in docs/claims.md.",
        "",
        "## Reconstructions",
        "",
    ]
    rows = []
    for name in names:
        res = study.results[name]
        counts = [sum(r["verdict"] == v for r in res) for v in VERDICTS]
        runs = study.runs[name][SCENE_1][PAPER_LEARNERS[0]].n_runs
        rows.append(
            [
                f"**{name}**" if name == study.headline else name,
                study.stages[name],
                _changed(study.reconstructions[name]),
                str(runs),
                str(shape_score(res)),
                " / ".join(map(str, counts)),
            ]
        )
    head = ["reconstruction", "stage", "levels (off default)", "runs", "shape score"]
    lines += _table([*head, "holds / fails / inconclusive"], rows)
    for name, other in study.same_as.items():
        lines.append(f"\n`{name}` is the same reconstruction as `{other}`.")
    for name, (_, reason) in study.skipped.items():
        lines.append(f"\nNot run: `{name}` ({reason}).")
    by_claim = {
        c.id: {n: r for n in names for r in study.results[n] if r["id"] == c.id} for c in CLAIMS
    }
    lines += ["", "## Summary", ""]
    shown = list(dict.fromkeys(("default", study.headline)))
    rows = []
    for c in CLAIMS:
        verdicts = [by_claim[c.id][n]["verdict"] for n in names]
        tally = " / ".join(str(verdicts.count(v)) for v in VERDICTS)
        rows.append([f"`{c.id}` {c.text}", *(_cell(by_claim[c.id][n]) for n in shown), tally])
    lines += _table(
        ["claim", *shown, f"holds / fails / inconclusive in the {len(names)} reconstructions"],
        rows,
    )
    lines += ["", "## Claims x reconstructions", ""]
    rows = [
        [f"`{c.id}` {c.text}; mean {c.test.describe()}", *(_cell(by_claim[c.id][n]) for n in names)]
        for c in CLAIMS
    ]
    lines += _table(["claim", *names], rows)
    lines += ["", "## Controls", ""]
    for name, scenes in doc["controls"].items():
        for scene, learners in scenes.items():
            moves = doc["optimal_moves"][scene][name]
            selector = study.reconstructions[name].levels["selector"]
            lines += [
                f"{name}, {scene} (optimal route: {moves} moves; tosl-ibsr with the "
                f"selector {selector}, the controls as their presets define them):",
                "",
            ]
            rows = [
                [
                    lr,
                    m["role"],
                    format_ci(m["mean_average_reward"]),
                    format_ci(m["success_rate"], digits=2),
                    format_ci(m["first_goal_step"], digits=0),
                    format_ci(m["first_goal_moves_over_optimal"], digits=1),
                ]
                for lr, m in learners.items()
            ]
            head = ["learner", "role", "mean-average reward", "success rate", "first goal step"]
            lines += [*_table([*head, "first goal / optimal moves"], rows), ""]
    return "\n".join(lines) + "\n"


def write_claims_report(study: ClaimsStudy, *, stream: IO[str] | None = None) -> None:
    """Write ``claims.json``, ``claims.md`` and (unless ``no_figures``) the figures of the
    headline and default reconstructions into ``study.out``; print the verdicts' summary."""
    stream = stream if stream is not None else sys.stdout
    doc = claims_document(study)
    study.files.append(write_json(study.out / "claims.json", doc))
    study.files.append(write_text(study.out / "claims.md", claims_markdown(study, doc)))
    if not study.args.no_figures:
        for name in dict.fromkeys((study.headline, "default")):
            study.files += claim_figures(
                study.runs[name],
                study.out / "figures" / name_slug(name),
                reconstruction=name,
                seed=study.args.seed,
                n_resamples=study.args.bootstrap,
            )
    for name, res in study.results.items():
        counts = ", ".join(f"{sum(r['verdict'] == v for r in res)} {v}" for v in VERDICTS)
        print(f"{name}: {counts}", file=stream)
    print(f"headline: {study.headline}; results in {study.out}", file=stream)
