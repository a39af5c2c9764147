"""``ibsr sweep``: one learner over a grid of its parameters, with one figure per parameter."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from ibsr import plots
from ibsr.experiment.config import (
    learner_config,
    parameter_grid,
    parse_param_spec,
    parse_task_params,
    task_config,
)
from ibsr.experiment.parquet import write_parquet
from ibsr.experiment.records import episode_columns, episodes_rows
from ibsr.experiment.report import (
    arguments_from_config,
    done_line,
    load_conditions,
    recorded_environment,
    register_report,
)
from ibsr.experiment.scenes import check_scenes
from ibsr.experiment.settings import SweepArgs, resolve, validate
from ibsr.experiment.store import RunStore
from ibsr.experiment.study import backend_for, protocol_of, recorded_arguments, run_and_report
from ibsr.experiment.tables import sweep_table
from ibsr.experiment.units import ConditionSpec
from ibsr.experiment.writers import file_slug, write_csv, write_json

__all__ = ["EXPERIMENT", "SWEEP_METRICS", "SweepResult", "sweep", "write_sweep_report"]

#: The experiment's name in its run store.
EXPERIMENT = "sweep"

#: Metrics of a sweep's table, in column order.
SWEEP_METRICS = (
    "mean_average_reward",
    "final_episode_average_reward",
    "success_rate",
    "first_goal_step",
    "collisions",
    "path_length",
    "traps",
)


@dataclass
class SweepResult:
    """What :func:`sweep` produced: one row per scene x combination, and the files."""

    name: str
    out: Path
    rows: list[dict[str, Any]]
    files: list[Path]


def sweep(
    args: SweepArgs, *, stream: IO[str] | None = None, progress: IO[str] | None = None
) -> SweepResult:
    """Run ``args.learner`` over the parameter grid x scenes described by ``args``.

    The runs go into the run store ``runs.sqlite`` of the output directory as they finish
    (``args.resume`` continues an interrupted one, on ``args.backend``); the files are then
    built from the store (:func:`write_sweep_report`): ``sweep.csv`` (one row per scene x
    combination: the parameters, then every metric's mean and 95 % CI bounds),
    ``sweep.json`` (the same with the configuration), ``sweep_episodes.csv`` (one row per
    combination x run x episode), their typed twins ``sweep.parquet`` and
    ``sweep_episodes.parquet`` when ``pyarrow`` is installed, and, per swept parameter,
    ``sensitivity_<param>.png``. The
    table is printed on ``stream`` (stdout by default); the progress of the runs is drawn
    on ``progress`` if given.
    """
    args = resolve(args)
    validate(args)
    combos = parameter_grid(args.param, args.set)
    # Validate every combination before the first run, so a typo fails in a second, not
    # after an hour: building the learner's configuration checks names and values in Rust.
    for combo in combos:
        learner_config(args.learner, combo)
    task_params = parse_task_params(args.task_param)
    resolved_task = task_config(args.task, task_params)
    check_scenes(args.scenes)
    backend = backend_for(args)  # fails at once if it is not available

    # ---- seeding: as in reproduce(), every combination shares the base seed (paired runs).
    seed = int(args.seed)

    fixed = dict(parse_param_spec(s) for s in args.set)
    config: dict[str, Any] = {
        "arguments": recorded_arguments(args),
        "seed": seed,
        # The preset with the fixed (--set) parameters; rows add the swept ones.
        "learner": learner_config(args.learner, {k: v[0] for k, v in fixed.items()}),
        "task": args.task,
        "task_params": task_params,
        "task_config": resolved_task,
    }
    conditions = [
        ConditionSpec(scene, args.task, args.learner, combo)
        for scene in args.scenes
        for combo in combos
    ]
    return run_and_report(
        args,
        experiment=EXPERIMENT,
        config=config,
        conditions=conditions,
        protocol=protocol_of(args, task_params, record_trajectory=False),
        backend=backend,
        write_report=write_sweep_report,
        stream=stream,
        progress=progress,
    )


def write_sweep_report(
    store: RunStore,
    *,
    figures: bool = True,
    stream: IO[str] | None = None,
    run_wall: float | None = None,
) -> SweepResult:
    """Build every file of :func:`sweep` from a complete run store (``ibsr report``), into
    the store's directory, and print the table on ``stream`` (stdout by default)."""
    stream = stream if stream is not None else sys.stdout
    out = store.path.parent
    cfg = store.config
    args = arguments_from_config(SweepArgs, cfg)
    seed = int(cfg["seed"])
    swept_names = [parse_param_spec(s)[0] for s in args.param]
    rows: list[dict[str, Any]] = []
    episode_rows: list[dict[str, Any]] = []
    conditions = load_conditions(store, args.runs, seed=seed, n_resamples=args.bootstrap)
    for condition in conditions:
        summary = condition.summary
        row: dict[str, Any] = {
            "scene": condition.scene,
            "learner": condition.learner,
            "params": condition.params,
        }
        row.update({m: summary[m] for m in SWEEP_METRICS if m in summary})
        row["n_runs"] = args.runs
        rows.append(row)
        labels = {"scene": condition.scene, "learner": condition.learner, **condition.params}
        episode_rows.extend(episodes_rows(condition.arrays, labels))

    param_names = list(dict.fromkeys(k for c in conditions for k in c.params))
    metrics = [m for m in SWEEP_METRICS if all(m in r for r in rows)]
    flat_fields = ["scene", "learner", *param_names, "n_runs"]
    for m in metrics:
        flat_fields += [f"{m}_mean", f"{m}_ci95_lo", f"{m}_ci95_hi"]
    flat = []
    for r in rows:
        f = {"scene": r["scene"], "learner": r["learner"], "n_runs": r["n_runs"], **r["params"]}
        for m in metrics:
            f[f"{m}_mean"] = r[m]["mean"]
            f[f"{m}_ci95_lo"], f[f"{m}_ci95_hi"] = r[m]["ci95"]
        flat.append(f)
    files = [write_csv(out / "sweep.csv", flat, flat_fields)]
    traps = bool(episode_rows) and "traps" in episode_rows[0]
    # Present when any condition estimated its pose (a sweep over pose_source mixes them);
    # the truth's rows leave it empty.
    localisation = any("localisation_error" in row for row in episode_rows)
    ep_fields = episode_columns(
        ["scene", "learner", *param_names], traps=traps, localisation_error=localisation
    )
    files.append(write_csv(out / "sweep_episodes.csv", episode_rows, ep_fields))
    files += write_parquet(out / "sweep.parquet", flat, flat_fields)
    files += write_parquet(out / "sweep_episodes.parquet", episode_rows, ep_fields)
    if figures:
        for p in swept_names:
            files.append(
                plots.plot_sensitivity(
                    rows,
                    p,
                    out / f"sensitivity_{file_slug(p)}.png",
                    title=f"{args.learner}: sensitivity to {p} "
                    f"(mean, 95% CI over {args.runs} runs)",
                )
            )
    files.insert(
        0,
        write_json(
            out / "sweep.json",
            {
                "name": store.name,
                "rows": rows,
                "config": cfg,
                "environment": recorded_environment(store),
                "worker_time_s": sum(c.wall_time_s for c in conditions),
            },
        ),
    )
    print(sweep_table(flat, param_names), file=stream, end="")
    print(done_line(len(rows) * args.runs, run_wall, out), file=stream)
    return SweepResult(store.name, out, rows, files)


register_report(EXPERIMENT, write_sweep_report)
