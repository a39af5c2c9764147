"""The files of ``ibsr robustness``, built from its study directory's stores alone (so
``ibsr report DIR`` rebuilds them, and an interrupted and resumed study writes the same).

Per point (condition) and learner, each metric's mean over runs with its 95 % percentile
bootstrap interval (:func:`ibsr.stats.summarize`):

``success_rate``
    The share of a run's episodes that reached the goal.
``first_goal_step``
    The step at which the goal was first reached, averaged over a run's episodes that
    reached it (runs that never did are left out; ``n`` counts the runs used).
``collisions``
    Steps with a contact per episode.
``localisation_error``
    The mean distance (m) from the estimated to the true position per simulated step, for a
    point whose pose is estimated (absent for the truth).

and, per point, TOSL-iBSR's advantage in success rate, first-goal step and collisions,
paired by run (run ``i`` of every learner uses the same seeds; positive: TOSL-iBSR is better,
i.e. succeeds more, reaches the goal sooner, collides less): over the better of Q-SR and
TOSL-QBIASSR at that point (by the metric's mean), and over the alpha = 0 control (the
heuristic with nothing learned). A first-goal step difference uses the runs in which both
learners reached the goal.

``robustness.json`` holds every number (:func:`robustness_document`), ``robustness.csv`` the
same tidy (one row per factor, level, learner and metric), ``robustness.md`` the tables, and
``figures/fig_<metric>.png`` each metric against every factor.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from ibsr import plots, stats
from ibsr.experiment.metrics import per_run_metrics
from ibsr.experiment.records import RunArrays
from ibsr.experiment.store import RunStore
from ibsr.experiment.tables import format_ci
from ibsr.experiment.writers import write_csv, write_json, write_text

__all__ = [
    "ADVANTAGES",
    "ADVANTAGE_LEARNER",
    "ADVANTAGE_METRICS",
    "CSV_COLUMNS",
    "METRICS",
    "STUDY_FILE",
    "RobustnessResult",
    "robustness_document",
    "robustness_markdown",
    "write_robustness_report",
]

#: The file that marks a robustness study's directory and holds its configuration.
STUDY_FILE = "study.json"
#: The metrics, their labels and the digits of the tables; the order of the tables.
METRICS = {
    "success_rate": ("success rate", 2),
    "first_goal_step": ("first-goal step", 0),
    "collisions": ("collisions / episode", 1),
    "localisation_error": ("localisation error (m)", 2),
}
#: The metrics of TOSL-iBSR's paired advantages, and whether more is better.
ADVANTAGE_METRICS = {"success_rate": True, "first_goal_step": False, "collisions": False}
#: TOSL-iBSR's paired advantages: over the better baseline, and over the alpha = 0 control.
ADVANTAGES = {
    "over_best_baseline": ("q-sr", "tosl-qbiassr"),
    "over_alpha0": ("tosl-ibsr-alpha0",),
}
#: The learner whose advantages they are.
ADVANTAGE_LEARNER = "tosl-ibsr"
#: The columns of ``robustness.csv``.
CSV_COLUMNS = (
    "factor",
    "level",
    "point",
    "learner",
    "metric",
    "mean",
    "ci95_lo",
    "ci95_hi",
    "n",
)
# Fixed bootstrap seed offsets per metric: adding a metric never changes another's interval.
_OFFSETS = {
    name: k
    for k, name in enumerate(
        [*METRICS, *(f"{m}_{a}" for a in ADVANTAGES for m in ADVANTAGE_METRICS)], start=1
    )
}


@dataclass
class RobustnessResult:
    """What ``ibsr robustness`` found: the directory, its document (``robustness.json``) and
    the files written."""

    out: Path
    document: dict[str, Any]
    files: list[Path] = field(default_factory=list)


def _load_runs(out: Path, config: Mapping[str, Any]) -> dict[str, dict[str, RunArrays]]:
    """``runs[point][learner]`` from the point stores of ``out``."""
    n_runs = int(config["arguments"]["runs"])
    runs: dict[str, dict[str, RunArrays]] = {}
    for name in config["points"]:
        with RunStore.open(out / "stores" / name) as store:
            runs[name] = {
                spec.learner: store.load_arrays(cid, n_runs)[0] for cid, spec in store.conditions()
            }
    return runs


def _summaries(arrays: RunArrays, seed: int, n: int) -> dict[str, Any]:
    per_run = per_run_metrics(arrays)
    return {
        m: stats.summarize(per_run[m], seed=seed + _OFFSETS[m], n_resamples=n)
        for m in METRICS
        if m in per_run
    }


def _advantage(
    learners: Mapping[str, RunArrays], name: str, seed: int, n: int
) -> dict[str, Any] | None:
    """TOSL-iBSR's advantage over the best of ``ADVANTAGES[name]`` in each of
    :data:`ADVANTAGE_METRICS`, run by run: ``{metric: {"against", "mean", "ci95", "n"}}``."""
    others = ADVANTAGES[name]
    if ADVANTAGE_LEARNER not in learners or not all(o in learners for o in others):
        return None
    runs = {lr: per_run_metrics(learners[lr]) for lr in (ADVANTAGE_LEARNER, *others)}
    out: dict[str, Any] = {}
    for metric, more_is_better in ADVANTAGE_METRICS.items():
        sign = 1.0 if more_is_better else -1.0

        def score(o: str, metric: str = metric, sign: float = sign) -> float:
            values = runs[o][metric]
            finite = values[np.isfinite(values)]
            return sign * float(finite.mean()) if finite.size else -np.inf

        # The better baseline by the metric's mean; the first listed on ties.
        best = max(others, key=lambda o: (score(o), -others.index(o)))
        diff: NDArray[np.float64] = sign * (runs[ADVANTAGE_LEARNER][metric] - runs[best][metric])
        summary = stats.summarize(diff, seed=seed + _OFFSETS[f"{metric}_{name}"], n_resamples=n)
        out[metric] = {"against": best, **summary}
    return out


def robustness_document(
    config: Mapping[str, Any], runs: Mapping[str, Mapping[str, RunArrays]]
) -> dict[str, Any]:
    """``robustness.json``: the settings, the base condition, the factors with their levels'
    points, and per point its configuration, every learner's metrics and the advantages."""
    a = config["arguments"]
    seed, n = int(a["seed"]), int(a["bootstrap"])
    points: dict[str, Any] = {}
    for name, point in config["points"].items():
        learners = runs[name]
        points[name] = {
            **point,
            "learners": {lr: _summaries(arr, seed, n) for lr, arr in learners.items()},
            "advantage": {k: _advantage(learners, k, seed, n) for k in ADVANTAGES},
        }
    return {
        "settings": {k: a[k] for k in ("seed", "runs", "episodes", "steps", "bootstrap")}
        | {"task": config["task"], "goal_mode": "latch", "latch_steps": 5},
        "base": config["base"],
        "learners": list(config["learners"]),
        "factors": {
            f: {
                **info,
                "points": [p["point"] for p in config["plan"] if p["factor"] == f],
            }
            for f, info in config["factors"].items()
        },
        "points": points,
    }


def _csv_rows(doc: Mapping[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for factor, info in doc["factors"].items():
        for level, name in zip(info["levels"], info["points"], strict=True):
            point = doc["points"][name]
            entries = [(lr, m, s) for lr, ms in point["learners"].items() for m, s in ms.items()]
            entries += [
                (ADVANTAGE_LEARNER, f"{m}_advantage_{k}", s)
                for k, by_metric in point["advantage"].items()
                if by_metric is not None
                for m, s in by_metric.items()
            ]
            for lr, metric, s in entries:
                lo, hi = s["ci95"]
                rows.append(
                    {
                        "factor": factor,
                        "level": level,
                        "point": name,
                        "learner": lr,
                        "metric": metric,
                        "mean": s["mean"],
                        "ci95_lo": lo,
                        "ci95_hi": hi,
                        "n": s["n"],
                    }
                )
    return rows


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def _runs_used(s: Mapping[str, Any], n_runs: int) -> str:
    """A first-goal step's runs when not every run reached the goal."""
    return f" ({s['n']}/{n_runs} runs)" if s.get("mean") is not None and s["n"] < n_runs else ""


def robustness_markdown(doc: Mapping[str, Any]) -> str:
    """``robustness.md``: per factor, every level x learner with its metrics; then
    TOSL-iBSR's advantages per level."""
    st = doc["settings"]
    base = ", ".join(f"{k} = {v}" for k, v in doc["base"].items())
    lines = [
        "# Robustness: the learners under noise, an estimated pose and clutter",
        "",
        f"`ibsr robustness` with seed {st['seed']}: {st['runs']} runs per condition and "
        f"learner, {st['episodes']} episodes x {st['steps']} steps ({st['task']} task, latch "
        f"after {st['latch_steps']} goal steps). One factor at a time around the base "
        f"condition ({base}); each cell is the mean over runs with its 95 % bootstrap "
        "interval. The design is docs/robustness.md.",
        "",
    ]
    n_runs = int(st["runs"])
    for info in doc["factors"].values():
        lines += [f"## {info['label']}", "", f"{info['note']}.", ""]
        rows = []
        for level, name in zip(info["levels"], info["points"], strict=True):
            for lr, ms in doc["points"][name]["learners"].items():
                cells = []
                for m, (_, digits) in METRICS.items():
                    s = ms.get(m)
                    cell = "—" if s is None else format_ci(s, digits=digits)
                    if m == "first_goal_step" and s is not None:
                        cell += _runs_used(s, n_runs)
                    cells.append(cell)
                rows.append([str(level), lr, *cells])
        lines += _table(["level", "learner", *(label for label, _ in METRICS.values())], rows)
        lines.append("")
    lines += [
        "## TOSL-iBSR's advantage",
        "",
        "Paired by run, positive where TOSL-iBSR is better: its success rate minus the "
        "other's, the other's first-goal step minus its own (over the runs in which both "
        "reached the goal), the other's collisions per episode minus its own. The other is "
        "the better (by that metric's mean) of Q-SR and TOSL-QBIASSR at the same condition, "
        "or the alpha = 0 control (the heuristic with nothing learned). An interval above 0 "
        "is an advantage that holds at that condition; one that straddles 0 is none the runs "
        "can show.",
        "",
    ]
    for name, title in (
        ("over_best_baseline", "Over the better baseline"),
        ("over_alpha0", "Over the alpha = 0 control"),
    ):
        rows = []
        for factor, info in doc["factors"].items():
            for level, point in zip(info["levels"], info["points"], strict=True):
                adv = doc["points"][point]["advantage"][name]
                cells = []
                for m in ADVANTAGE_METRICS:
                    if adv is None:
                        cells.append("—")
                        continue
                    cell = format_ci(adv[m], digits=METRICS[m][1])
                    if name == "over_best_baseline" and adv[m]["mean"] is not None:
                        cell += f" vs {adv[m]['against']}"
                    if m == "first_goal_step":
                        cell += _runs_used(adv[m], n_runs)
                    cells.append(cell)
                rows.append([factor, str(level), *cells])
        head = ["factor", "level", *(METRICS[m][0] for m in ADVANTAGE_METRICS)]
        lines += [f"### {title}", "", *_table(head, rows), ""]
    return "\n".join(lines) + "\n"


# What an empty panel of a metric's figure means.
_EMPTY = {
    "localisation_error": "the true pose: nothing estimated",
    "first_goal_step": "no run reached the goal",
}


def _figures(doc: Mapping[str, Any], directory: Path) -> list[Path]:
    files = []
    for metric, (label, _) in METRICS.items():
        panels: dict[str, plots.FactorPanel] = {}
        for factor, info in doc["factors"].items():
            learners: dict[str, list[Mapping[str, Any]]] = {}
            for name in info["points"]:
                for lr, ms in doc["points"][name]["learners"].items():
                    learners.setdefault(lr, []).append(
                        ms.get(metric, {"mean": None, "ci95": [None, None]})
                    )
            panels[factor] = plots.FactorPanel(
                info["label"], tuple(str(v) for v in info["levels"]), learners
            )
        files.append(
            plots.plot_factor_effects(
                panels,
                directory / f"fig_{metric}.png",
                ylabel=label,
                title=f"{label} against each factor (mean, 95% CI over "
                f"{doc['settings']['runs']} runs)",
                unit_interval=metric == "success_rate",
                empty=_EMPTY.get(metric, "no values"),
            )
        )
    return files


def write_robustness_report(
    out: Path, *, figures: bool = True, stream: IO[str] | None = None
) -> RobustnessResult:
    """Build every file of the robustness study in ``out`` from its ``study.json`` and
    stores (``ibsr report DIR``) and print the Markdown tables on ``stream`` (stdout by
    default). The files are a function of the stores alone."""
    stream = stream if stream is not None else sys.stdout
    config = json.loads((out / STUDY_FILE).read_text(encoding="utf-8"))
    doc = robustness_document(config, _load_runs(out, config))
    result = RobustnessResult(out=out, document=doc)
    result.files.append(write_json(out / "robustness.json", doc))
    result.files.append(write_csv(out / "robustness.csv", _csv_rows(doc), CSV_COLUMNS))
    text = robustness_markdown(doc)
    result.files.append(write_text(out / "robustness.md", text))
    if figures:
        result.files += _figures(doc, out / "figures")
    print(text, file=stream)
    print(f"results in {out}", file=stream)
    return result
