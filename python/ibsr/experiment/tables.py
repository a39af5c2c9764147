"""Markdown tables of an experiment: the paper's Table 1 and a sweep's table."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ibsr.experiment.condition import ConditionResult

__all__ = ["format_ci", "markdown_table", "sweep_table"]


def format_ci(summary: Mapping[str, Any], scale: float = 1.0, digits: int = 3) -> str:
    """``"mean [lo, hi]"`` of a summary ``{"mean", "ci95"}``, or ``"—"`` without a mean.

    >>> format_ci({"mean": 0.5, "ci95": [0.25, 0.75]}, digits=2)
    '0.50 [0.25, 0.75]'
    """
    if summary.get("mean") is None:
        return "—"
    m = summary["mean"] * scale
    lo, hi = (v * scale for v in summary["ci95"])
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def markdown_table(conditions: Sequence[ConditionResult]) -> str:
    """A Markdown table like the paper's Table 1, one row per scene x learner."""
    has_traps = any("traps" in c.summary for c in conditions)
    head = [
        "scene",
        "learner",
        "runs",
        "mean-average reward [95% CI]",
        "success rate [95% CI]",
        "first goal step [95% CI]",
        "collisions / episode",
        "CPU µs/step learner",
        "CPU µs/step sim",
        "CPU µs/step total",
        "wall µs/step total",
    ]
    if has_traps:
        head.append("traps / episode")
    rows = []
    for c in conditions:
        s = c.summary
        cpu, wall = s["cpu_time_per_step_s"], s["wall_time_per_step_s"]
        fg = s["first_goal_step"]
        first = format_ci(fg, digits=0)
        if fg.get("mean") is not None and fg["n"] < s["n_runs"]:
            first += f" ({fg['n']}/{s['n_runs']} runs)"
        row = [
            c.scene,
            c.learner,
            str(s["n_runs"]),
            format_ci(s["mean_average_reward"]),
            format_ci(s["success_rate"], digits=2),
            first,
            format_ci(s["collisions"], digits=1),
            format_ci(cpu["learner"], 1e6, 2),
            format_ci(cpu["simulator"], 1e6, 1),
            format_ci(cpu["total"], 1e6, 1),
            format_ci(wall["total"], 1e6, 1),
        ]
        if has_traps:
            row.append(format_ci(s["traps"], digits=1) if "traps" in s else "—")
        rows.append(row)
    return _table(head, rows)


def sweep_table(flat: Sequence[Mapping[str, Any]], params: Sequence[str]) -> str:
    """A sweep's rows (``sweep.csv``'s columns) as Markdown: scene, parameters, reward CI
    and success rate."""
    head = ["scene", *params, "mean-average reward [95% CI]", "success rate"]
    rows = []
    for f in flat:
        mar = format_ci(
            {
                "mean": f["mean_average_reward_mean"],
                "ci95": [f["mean_average_reward_ci95_lo"], f["mean_average_reward_ci95_hi"]],
            }
        )
        sr = f["success_rate_mean"]
        rows.append([str(f["scene"]), *(str(f.get(p, "")) for p in params), mar, f"{sr:.2f}"])
    return _table(head, rows)
