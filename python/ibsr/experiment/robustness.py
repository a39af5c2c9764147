"""``ibsr robustness``: the learners under odometry noise, an estimated pose, clutter and
moving obstacles (issue 9 §3; the design is docs/robustness.md).

The study runs every point of the plan (:func:`~ibsr.experiment.robustness_plan.plan`: one
factor at a time around the base condition) for every learner of
:data:`~ibsr.experiment.robustness_plan.LEARNERS`, through the experiment package's own
driver and backends (:func:`~ibsr.experiment.study.open_store`,
:func:`~ibsr.experiment.study.run_study`). The output directory holds:

- ``study.json``: the resolved configuration (what decides the results), written first;
- ``scenes/*.toml``: the generated scene of every density and movers level;
- ``stores/<point>/runs.sqlite``: one run store per point (a point's task configuration is
  its store's protocol), holding its learners;
- ``robustness.json``, ``robustness.md``, ``robustness.csv`` and ``figures/fig_<metric>.png``
  (:mod:`ibsr.experiment.robustness_report`), built from the stores alone.

While it is written the directory holds ``INCOMPLETE`` (:mod:`ibsr.experiment.outdir`).
Running the same command on the same ``--out`` again resumes every store and runs only what is
missing (the configuration must be the one in ``study.json``; ``--overwrite`` starts over), and
``ibsr report DIR`` rebuilds the files without running anything.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

from ibsr.experiment.config import learner_config, task_config
from ibsr.experiment.outdir import mark_complete, mark_incomplete, prepare_new
from ibsr.experiment.report import register_directory_report
from ibsr.experiment.robustness_plan import (
    BASE,
    FACTORS,
    LEARNERS,
    PlannedLevel,
    Point,
    generate_scene,
    parse_levels,
    plan,
)
from ibsr.experiment.robustness_report import STUDY_FILE, RobustnessResult, write_robustness_report
from ibsr.experiment.robustness_settings import (
    EXPERIMENT,
    RobustnessArgs,
    resolve_robustness_args,
    validate_robustness_args,
)
from ibsr.experiment.store import ConfigMismatchError, config_differences, config_hash
from ibsr.experiment.study import (
    EXECUTION_OPTIONS,
    make_backend,
    open_store,
    part_study_args,
    protocol_of,
    recorded_arguments,
    run_study,
)
from ibsr.experiment.units import ConditionSpec
from ibsr.experiment.writers import write_json

__all__ = ["robustness", "study_config"]

#: The grid task (the paper's cell moves) and its goal mode: the reference framework's latch.
TASK = "grid"


def _points(planned: Sequence[PlannedLevel]) -> list[Point]:
    """The distinct points of the plan, in plan order."""
    return list({p.point.key: p.point for p in planned}.values())


def study_config(args: RobustnessArgs, planned: Sequence[PlannedLevel]) -> dict[str, Any]:
    """``study.json``: the resolved arguments that decide the results, the plan, every
    point's task configuration and scene, and the learners' configurations."""
    points = _points(planned)
    arguments = {
        k: list(v) if isinstance(v, tuple) else v
        for k, v in dataclasses.asdict(args).items()
        if k not in EXECUTION_OPTIONS
    }
    return {
        "experiment": EXPERIMENT,
        "arguments": arguments,
        "task": TASK,
        "base": BASE.describe(),
        "learners": {lr: learner_config(lr) for lr in LEARNERS},
        "plan": [{"factor": p.factor, "level": p.level, "point": p.point.name} for p in planned],
        "factors": {
            name: {
                "label": FACTORS[name].label,
                "note": FACTORS[name].note,
                "levels": [p.level for p in planned if p.factor == name],
            }
            for name in dict.fromkeys(p.factor for p in planned)
        },
        "points": {
            p.name: {
                **p.describe(),
                "task_params": p.task_params(),
                "task_config": task_config(TASK, p.task_params()),
                "scene": {"name": p.scene_name, **p.scene_options()},
            }
            for p in points
        },
    }


def _open_directory(out: Path, config: dict[str, Any], *, overwrite: bool) -> None:
    """A new or resumed study directory: an existing ``study.json`` must hold ``config``
    (else :class:`ConfigMismatchError` naming the keys), unless ``overwrite``; any other
    non-empty directory is refused unless ``overwrite`` (:func:`prepare_new`)."""
    study = out / STUDY_FILE
    if study.is_file() and not overwrite:
        old = json.loads(study.read_text(encoding="utf-8"))
        if config_hash(old) != config_hash(config):
            raise ConfigMismatchError(out, config_differences(old, config) or ["config"])
        mark_incomplete(out)
        return
    prepare_new(out, overwrite=overwrite)
    mark_incomplete(out)
    write_json(study, config)


def _scene_files(out: Path, points: Sequence[Point]) -> dict[str, str]:
    """Generate the scene of every point into ``out/scenes``; ``{point name: absolute scene
    path}``. On a resume the file must still be the generator's (it is deterministic): a
    changed one is a ``ValueError`` naming it, since the stored runs were made in the other."""
    paths: dict[str, str] = {}
    for p in points:
        path = (out / "scenes" / f"{p.scene_name}.toml").resolve()
        scene = generate_scene(p)
        if path.is_file():
            if path.read_text(encoding="utf-8") != scene.to_toml():
                raise ValueError(
                    f"{path} is not the scene the study generated for it (edited?); "
                    "start over with --overwrite"
                )
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            scene.save(path)  # atomically
        paths[p.name] = str(path)
    return paths


def _run_point(
    args: RobustnessArgs,
    point: Point,
    scene: str,
    where: Path,
    backend: Any,
    progress: IO[str] | None,
) -> None:
    """Run (or resume) the store of one point: every learner on its scene."""
    assert args.runs is not None  # resolved
    rargs = part_study_args(
        args,
        where,
        exp_name=EXPERIMENT,
        seed=args.seed,
        runs=args.runs,
        task=TASK,
        episodes=args.episodes,
        steps=args.steps,
        scenes=(scene,),
        learners=LEARNERS,
    )
    specs = [ConditionSpec(scene, TASK, lr) for lr in LEARNERS]
    config = {
        "arguments": recorded_arguments(rargs),
        "seed": args.seed,
        "point": point.describe(),
        "task_params": point.task_params(),
        "task_config": task_config(TASK, point.task_params()),
        "scene": point.scene_options(),
        "learners": [learner_config(lr) for lr in LEARNERS],
    }
    with open_store(rargs, experiment=EXPERIMENT, config=config, conditions=specs) as store:
        protocol = protocol_of(rargs, point.task_params(), record_trajectory=False)
        run_study(store, protocol, backend, chunk_runs=args.chunk_runs, progress=progress)
        mark_complete(where)


def robustness(
    args: RobustnessArgs, *, stream: IO[str] | None = None, progress: IO[str] | None = None
) -> RobustnessResult:
    """Run the robustness study of ``args`` (see the module) into ``args.out`` (default
    ``runs/robustness__<seed>``) and write its files; print the tables on ``stream`` (stdout
    by default) and the progress of the runs on ``progress``.

    Bad arguments (a count, the seed, an unknown factor or level, an unknown backend) raise
    an ``ibsr.IbsrError`` naming them before anything is created.
    """
    args = resolve_robustness_args(args)
    validate_robustness_args(args)
    planned = plan(args.factors, parse_levels(args.level))
    backend = make_backend(args.backend, threads=args.threads, ray_address=args.ray_address)
    config = study_config(args, planned)
    out = Path(args.out) if args.out else Path("runs") / f"robustness__{args.seed}"
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a directory")
    _open_directory(out, config, overwrite=args.overwrite)
    points = _points(planned)
    scenes = _scene_files(out, points)
    for point in points:
        _run_point(args, point, scenes[point.name], out / "stores" / point.name, backend, progress)
    result = write_robustness_report(out, figures=not args.no_figures, stream=stream)
    mark_complete(out)
    return result


register_directory_report(STUDY_FILE, write_robustness_report)
