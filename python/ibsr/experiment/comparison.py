"""``ibsr reproduce``: the paper's comparison of learners, its files, table and figures."""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from ibsr import plots
from ibsr.experiment.condition import ConditionResult
from ibsr.experiment.config import learner_config, parse_task_params, task_config
from ibsr.experiment.metrics import CURVE_RESAMPLES, best_run, curve_bands
from ibsr.experiment.parquet import write_parquet
from ibsr.experiment.records import episode_columns, episodes_rows
from ibsr.experiment.report import (
    arguments_from_config,
    done_line,
    load_conditions,
    recorded_environment,
    register_report,
)
from ibsr.experiment.scenes import check_scenes, scene_geometry, scene_label
from ibsr.experiment.settings import ReproduceArgs, resolve, validate
from ibsr.experiment.store import RunStore
from ibsr.experiment.study import backend_for, protocol_of, recorded_arguments, run_and_report
from ibsr.experiment.tables import markdown_table
from ibsr.experiment.units import ConditionSpec
from ibsr.experiment.writers import (
    CURVE_COLUMNS,
    curve_rows,
    file_slug,
    write_csv,
    write_curves_csv,
    write_json,
    write_text,
)

__all__ = ["EXPERIMENT", "ReproduceResult", "reproduce", "write_reproduce_report"]

#: The experiment's name in its run store.
EXPERIMENT = "reproduce"

_Band = Mapping[str, NDArray[np.float64]]


@dataclass
class ReproduceResult:
    """What :func:`reproduce` produced: the conditions and the files written."""

    name: str
    out: Path
    conditions: list[ConditionResult]
    files: list[Path]
    table: str
    summary: dict[str, Any]


def reproduce(
    args: ReproduceArgs, *, stream: IO[str] | None = None, progress: IO[str] | None = None
) -> ReproduceResult:
    """Run the paper's comparison described by ``args``: every scene x learner.

    The runs go into the run store ``runs.sqlite`` of the output directory as they finish
    (:mod:`ibsr.experiment.store`; ``args.resume`` continues an interrupted one, on
    ``args.backend``), and every file is then built from the store
    (:func:`write_reproduce_report`):

    - ``summary.json``: ``results[scene][learner]`` with every metric as
      ``{"mean", "ci95", "n"}`` (see :mod:`ibsr.experiment`), per-episode summaries, and the
      full configuration (arguments, seeds, versions, learner and task parameters);
    - ``curves.csv``: the mean-average-reward curves, tidy (:func:`write_curves_csv`);
    - ``episodes.csv``: one row per scene x learner x run x episode;
    - ``curves.parquet``, ``episodes.parquet``: the same two tables, typed, when
      ``pyarrow`` is installed (:mod:`ibsr.experiment.parquet`);
    - ``table.md``: the paper's Table 1 with CIs;
    - ``fig_mean_average_reward_<scene>.png``, ``fig_episodes_<scene>_<learner>.png``,
      ``fig_episode_summary_<scene>.png``, ``fig_trajectory_<scene>.png``.

    The table is printed on ``stream`` (stdout by default); the progress of the runs is
    drawn on ``progress`` if given (the command line passes stderr).
    """
    args = resolve(args)
    validate(args)
    if not args.learners:
        raise ValueError("--learners needs at least one learner")
    # Fail on a typo in a second, before any run: resolving checks names and files.
    learner_configs = {lr: learner_config(lr) for lr in args.learners}
    task_params = parse_task_params(args.task_param)
    resolved_task = task_config(args.task, task_params)
    check_scenes(args.scenes)
    backend = backend_for(args)  # fails at once if it is not available

    # ---- seeding --------------------------------------------------------------------------
    # One base seed decides everything: run i of every condition uses the seed derived from
    # (args.seed, i) inside Rust (xoshiro256++), and the bootstrap intervals use NumPy's
    # PCG64 seeded from args.seed, so the whole output is a function of the seed.
    seed = int(args.seed)
    # ----------------------------------------------------------------------------------------

    config: dict[str, Any] = {
        "arguments": recorded_arguments(args),
        "seed": seed,
        "run_seeds": "run i of every condition: derived in Rust from (seed, i)",
        "learners": learner_configs,
        "task": args.task,
        "task_params": task_params,
        "task_config": resolved_task,
        "metric_definitions": "see ibsr.experiment module documentation",
    }
    conditions = [
        ConditionSpec(scene, args.task, learner)
        for scene in args.scenes
        for learner in args.learners
    ]
    return run_and_report(
        args,
        experiment=EXPERIMENT,
        config=config,
        conditions=conditions,
        protocol=protocol_of(args, task_params, record_trajectory=not args.no_trajectory),
        backend=backend,
        write_report=write_reproduce_report,
        stream=stream,
        progress=progress,
    )


def write_reproduce_report(
    store: RunStore,
    *,
    figures: bool = True,
    stream: IO[str] | None = None,
    run_wall: float | None = None,
) -> ReproduceResult:
    """Build every file of :func:`reproduce` from a complete run store (``ibsr report``),
    into the store's directory, and print the table on ``stream`` (stdout by default).

    The files are a function of the store alone: the same store gives the same bytes.
    ``run_wall`` (the seconds this session ran units) only goes into the printed line.
    """
    stream = stream if stream is not None else sys.stdout
    out = store.path.parent
    cfg = store.config
    args = arguments_from_config(ReproduceArgs, cfg)
    seed = int(cfg["seed"])
    assert args.runs is not None  # recorded resolved
    conditions = load_conditions(store, args.runs, seed=seed, n_resamples=args.bootstrap)

    files: list[Path] = []
    bands = [
        curve_bands(c.arrays, seed=seed, n_resamples=min(args.bootstrap, CURVE_RESAMPLES))
        for c in conditions
    ]
    files.append(write_curves_csv(out / "curves.csv", conditions, bands))
    episode_rows = [
        row
        for c in conditions
        for row in episodes_rows(c.arrays, {"scene": c.scene, "learner": c.learner})
    ]
    traps = all(c.arrays.traps is not None for c in conditions)
    localisation = any(c.arrays.localisation_error is not None for c in conditions)
    columns = episode_columns(["scene", "learner"], traps=traps, localisation_error=localisation)
    files.append(write_csv(out / "episodes.csv", episode_rows, columns))
    files += write_parquet(out / "curves.parquet", curve_rows(conditions, bands), CURVE_COLUMNS)
    files += write_parquet(out / "episodes.parquet", episode_rows, columns)
    table = markdown_table(conditions)
    files.append(write_text(out / "table.md", table))

    results: dict[str, dict[str, Any]] = {}
    for c in conditions:
        results.setdefault(c.scene, {})[c.learner] = {
            **c.summary,
            "worker_time_s": c.wall_time_s,
        }
    summary: dict[str, Any] = {
        "name": store.name,
        "results": results,
        "config": cfg,
        "environment": recorded_environment(store),
        "worker_time_s": sum(c.wall_time_s for c in conditions),
    }
    if figures:
        files += _figures(out, args, conditions, bands)
    files.insert(0, write_json(out / "summary.json", summary))

    print(table, file=stream, end="")
    with_traps = [c for c in conditions if "trap_events_total" in c.summary]
    if with_traps:
        hits = [c for c in with_traps if c.summary["trap_events_total"] > 0]
        listing = ", ".join(f"{c.scene}/{c.learner} {c.summary['trap_events_total']}" for c in hits)
        print(f"stay/argmax traps detected: {listing or 'none'}", file=stream)
    print(done_line(len(conditions) * args.runs, run_wall, out), file=stream)
    return ReproduceResult(store.name, out, conditions, files, table, summary)


def _figures(
    out: Path, args: ReproduceArgs, conditions: Sequence[ConditionResult], bands: Sequence[_Band]
) -> list[Path]:
    """The figures of each scene: curves of all learners, each learner's episodes, the
    episode-by-episode summary and the best run's trajectories."""
    files: list[Path] = []
    for spec in args.scenes:
        scene = scene_label(spec)
        members = [(c, b) for c, b in zip(conditions, bands, strict=True) if c.scene == scene]
        s = file_slug(scene)
        files.append(
            plots.plot_mean_average_reward(
                {c.learner: _band(b) for c, b in members},
                out / f"fig_mean_average_reward_{s}.png",
                title=f"{scene} ({args.task} task): mean-average reward, 95% CI over "
                f"{args.runs} runs",
                steps_per_episode=args.steps,
            )
        )
        for c, b in members:
            files.append(
                plots.plot_episode_curves(
                    _band(b),
                    out / f"fig_episodes_{s}_{file_slug(c.learner)}.png",
                    title=f"{scene}, {c.learner}: mean-average reward per episode",
                )
            )
        files.append(
            plots.plot_episode_summary(
                {c.learner: c.summary["per_episode"] for c, _ in members},
                out / f"fig_episode_summary_{s}.png",
                title=f"{scene}: episode by episode (mean, 95% CI over {args.runs} runs)",
            )
        )
        trajectories = {
            c.learner: c.arrays.trajectory[best_run(c.arrays), -1]
            for c, _ in members
            if c.arrays.trajectory is not None
        }
        if trajectories:
            files.append(
                plots.plot_trajectories(
                    scene_geometry(spec, args.task),
                    trajectories,
                    out / f"fig_trajectory_{s}.png",
                    title=f"{scene}: last episode of each learner's best run",
                )
            )
    return files


def _band(b: _Band) -> plots.Band:
    return plots.Band(b["mean_average_reward"], b["ci95_lo"], b["ci95_hi"])


register_report(EXPERIMENT, write_reproduce_report)
