"""``ibsr claims``: run the reconstructions and controls, test the paper's claims on them.

The study has two stages, each a set of run stores in the output directory
(``DIR/around-default/``, ``DIR/around-match/``), run by the experiment package's own
driver and backends (:func:`~ibsr.experiment.study.open_store`,
:func:`~ibsr.experiment.study.run_study`): one store per protocol (task, scenes, task
overrides, run options), holding every learner and learner-override condition that shares
it, so a condition needed by two reconstructions runs once.

1. *Around the default*: the library's default reconstruction and each one-factor change of
   it (:func:`~ibsr.experiment.reconstructions.one_factor_products`), with the controls on the
   default.
2. *Around the match*: the reconstruction that best matches the paper's described shapes —
   for every factor, the level whose one-factor change scored best on the ``shape`` claims
   (holds minus fails), if it beat the default — and each one-factor change of it, with the
   controls. The match is chosen by shapes alone, never by which learner it favours, and it
   is the headline of the README.

Then every claim of :data:`~ibsr.experiment.claims.CLAIMS` is evaluated on every
reconstruction and the files are written (:mod:`~ibsr.experiment.claim_report`). Running the
same command on the same ``--out`` again resumes the stores and runs nothing already stored.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import ibsr
from ibsr.experiment.claim_report import write_claims_report
from ibsr.experiment.claims import SCENE_1, SCENE_2, evaluate_claims, shape_score
from ibsr.experiment.claims_settings import (
    DEFAULT_CLAIM_RUNS,
    EXPERIMENT,
    ClaimsArgs,
    ClaimsStudy,
    resolve_claims_args,
    validate_claims_args,
)
from ibsr.experiment.config import learner_config, task_config
from ibsr.experiment.reconstructions import (
    CONTROLS,
    DEFAULT_LEVELS,
    FACTORS,
    Reconstruction,
    name_slug,
    one_factor_products,
    unavailable,
)
from ibsr.experiment.records import RunArrays
from ibsr.experiment.settings import PAPER_LEARNERS
from ibsr.experiment.study import (
    backend_for,
    open_store,
    part_study_args,
    protocol_of,
    recorded_arguments,
    run_study,
)
from ibsr.experiment.units import ConditionSpec

__all__ = [
    "match_levels",
    "run_claims",
    "runnable_match",
]


def match_levels(
    centre: Reconstruction, scores: Mapping[str, int], products: Sequence[Reconstruction]
) -> dict[str, str]:
    """The levels of the best match: per factor, the level of the best-scoring one-factor
    change of ``centre`` among ``products`` (by name in ``scores``) if it scored above
    ``centre``; the first such level on ties."""
    levels = dict(centre.levels)
    for f in FACTORS:
        best, best_score = centre.levels[f], scores[centre.name]
        for r in products:
            if r.name in scores and r.around == centre.name and r.levels[f] != centre.levels[f]:
                if scores[r.name] > best_score:
                    best, best_score = r.levels[f], scores[r.name]
        levels[f] = best
    return levels


def runnable_match(
    centre: Reconstruction, scores: Mapping[str, int], products: Sequence[Reconstruction]
) -> dict[str, str]:
    """:func:`match_levels`, less the changes that make it a reconstruction this build
    cannot run (each change runs alone, not every combination does: the grid task's goal
    region on the wheels task): the weakest change (by its one-factor product's score) whose
    undoing makes the match runnable is undone; if none alone does, the weakest is undone
    and the search goes on."""
    levels = match_levels(centre, scores, products)
    changed = [f for f in FACTORS if levels[f] != centre.levels[f]]
    changed.sort(key=lambda f: scores[f"{centre.name}+{f}={levels[f]}"])

    def runs(lv: Mapping[str, str]) -> bool:
        return unavailable(Reconstruction("match", lv)) is None

    while changed and not runs(levels):
        undo = next((f for f in changed if runs({**levels, f: centre.levels[f]})), changed[0])
        changed.remove(undo)
        levels[undo] = centre.levels[undo]
    return levels


class _Runner:
    """Runs the conditions of reconstructions into stage stores, each condition once."""

    def __init__(self, args: ClaimsArgs, out: Path, progress: IO[str] | None) -> None:
        self.args = args
        self.out = out
        self.progress = progress
        self.backend = backend_for(args)  # type: ignore[arg-type]
        # (protocol key, condition key) -> the condition's runs
        self.known: dict[tuple[str, str], RunArrays] = {}

    def _spec(self, recon: Reconstruction, scene: str, learner: str) -> ConditionSpec:
        return ConditionSpec(
            recon.scenes[scene], recon.task, learner, recon.learner_params(learner)
        )

    def run_stage(self, stage: str, todo: Sequence[tuple[Reconstruction, tuple[str, ...]]]) -> None:
        """Run every condition of ``todo`` (reconstruction, learners) not yet run."""
        groups: dict[str, tuple[Reconstruction, list[ConditionSpec]]] = {}
        for recon, learners in todo:
            for scene in (SCENE_1, SCENE_2):
                for lr in learners:
                    spec = self._spec(recon, scene, lr)
                    if (recon.protocol_key, spec.key) in self.known:
                        continue
                    _, specs = groups.setdefault(recon.protocol_key, (recon, []))
                    if spec not in specs:
                        specs.append(spec)
        for key, (recon, specs) in groups.items():
            # Named after its first reconstruction, which no other group of the stage has.
            where = self.out / stage / name_slug(recon.name)
            self._run_group(where, key, recon, specs)

    def _run_group(
        self, where: Path, key: str, recon: Reconstruction, specs: list[ConditionSpec]
    ) -> None:
        a = self.args
        n_runs = a.runs or DEFAULT_CLAIM_RUNS[recon.task]
        rargs = part_study_args(
            a,
            where,
            exp_name=EXPERIMENT,
            seed=a.seed,
            runs=n_runs,
            task=recon.task,
            episodes=a.episodes,
            steps=a.steps,
            scenes=tuple(recon.scenes.values()),
            learners=tuple(dict.fromkeys(s.learner for s in specs)),
            **recon.run_options,
        )
        config = {
            "arguments": recorded_arguments(rargs),
            "seed": a.seed,
            "protocol": key,
            "task_params": recon.task_params,
            "task_config": task_config(recon.task, recon.task_params),
            "learners": [learner_config(s.learner, s.params) for s in specs],
        }
        with open_store(rargs, experiment=EXPERIMENT, config=config, conditions=specs) as store:
            protocol = protocol_of(rargs, recon.task_params, record_trajectory=False)
            run_study(
                store, protocol, self.backend, chunk_runs=a.chunk_runs, progress=self.progress
            )
            for condition_id, spec in store.conditions():
                self.known[(key, spec.key)] = store.load_arrays(condition_id, n_runs)[0]

    def runs_of(self, recon: Reconstruction, learners: tuple[str, ...]) -> dict[str, Any]:
        """``runs[paper scene][learner]`` of a reconstruction whose conditions were run."""
        return {
            scene: {
                lr: self.known[(recon.protocol_key, self._spec(recon, scene, lr).key)]
                for lr in learners
            }
            for scene in (SCENE_1, SCENE_2)
        }


def _stage(
    study: ClaimsStudy,
    runner: _Runner,
    stage: str,
    products: Sequence[Reconstruction],
    with_controls: Reconstruction,
) -> None:
    """Run and evaluate the products not seen before (by levels), the controls on one."""
    seen = {r.key: name for name, r in study.reconstructions.items()}
    todo = []
    for recon in products:
        if recon.key in seen:
            study.same_as.setdefault(recon.name, seen[recon.key])
            continue
        reason = unavailable(recon)
        if reason is not None:
            study.skipped.setdefault(recon.name, (recon, reason))
            continue
        seen[recon.key] = recon.name
        study.reconstructions[recon.name] = recon
        study.stages[recon.name] = stage
        learners = PAPER_LEARNERS + (study.controls if recon is with_controls else ())
        todo.append((recon, learners))
    if with_controls.name in study.same_as and study.controls:
        todo.append((with_controls, study.controls))
    runner.run_stage(stage, todo)
    for recon, _ in todo:
        if recon.name in study.same_as:
            continue
        runs = runner.runs_of(recon, PAPER_LEARNERS)
        study.runs[recon.name] = runs
        study.results[recon.name] = evaluate_claims(
            runs, seed=study.args.seed, n_resamples=study.args.bootstrap
        )
    if study.controls and with_controls.name not in study.skipped:
        target = study.reconstructions[study.same_as.get(with_controls.name, with_controls.name)]
        full = runner.runs_of(target, PAPER_LEARNERS + study.controls)
        study.runs[target.name] = full
        study.with_controls += (target.name,)


def _existing_controls() -> tuple[str, ...]:
    names = set(ibsr.Agent.presets())
    return tuple(c for c in CONTROLS if c in names)


def run_claims(
    args: ClaimsArgs, *, stream: IO[str] | None = None, progress: IO[str] | None = None
) -> ClaimsStudy:
    """Run the claims study of ``args`` (see the module) and write its files into
    ``args.out`` (default ``runs/claims__<seed>``): ``claims.json``, ``claims.md`` and, unless
    ``no_figures``, the figures of the headline and default reconstructions."""
    args = resolve_claims_args(args)
    validate_claims_args(args)
    out = Path(args.out) if args.out else Path("runs") / f"claims__{args.seed}"
    out.mkdir(parents=True, exist_ok=True)
    study = ClaimsStudy(out=out, args=args, controls=_existing_controls())
    runner = _Runner(args, out, progress)

    default = Reconstruction("default", DEFAULT_LEVELS)
    first = one_factor_products(default)
    _stage(study, runner, "around-default", first, default)
    scores = {name: shape_score(res) for name, res in study.results.items()}
    match = Reconstruction("paper-match", runnable_match(default, scores, first))
    _stage(study, runner, "around-match", one_factor_products(match), match)
    headline = study.same_as.get(match.name, match.name)
    study.headline = headline if headline in study.results else "default"
    write_claims_report(study, stream=stream)
    return study
