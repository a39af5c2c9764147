"""Running an experiment's units into its run store: create or resume it, run what is missing.

Any experiment command plugs in the same way: it resolves its configuration (a JSON-able
dict: what decides its results), lists its conditions, and calls :func:`open_store` then
:func:`run_study`; its report is then built from the store alone
(:mod:`ibsr.experiment.report`). The options that only say *how* or *where* to run (the
output directory, ``--resume``, the backend, threads, chunking, figures) are not part of the
configuration, so a study may be resumed on another backend or machine.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any, TypeVar

from ibsr.experiment.backends import Backend, LocalBackend, Rows
from ibsr.experiment.environment import environment_info
from ibsr.experiment.outdir import clear_unstarted, mark_complete, mark_incomplete, prepare_new
from ibsr.experiment.progress import RunProgress
from ibsr.experiment.ray_backend import RayBackend
from ibsr.experiment.settings import BACKENDS, ReproduceArgs, SweepArgs, output_dir
from ibsr.experiment.store import STORE_FILE, ConfigMismatchError, RunStore
from ibsr.experiment.units import Chunk, ConditionSpec, Protocol

__all__ = [
    "EXECUTION_OPTIONS",
    "backend_for",
    "make_backend",
    "open_store",
    "plan_chunks",
    "protocol_of",
    "recorded_arguments",
    "run_and_report",
    "run_study",
]

_Result = TypeVar("_Result")

#: The options of an experiment that do not change its results: left out of the stored
#: configuration and its hash.
EXECUTION_OPTIONS = (
    "out",
    "overwrite",
    "resume",
    "threads",
    "backend",
    "ray_address",
    "chunk_runs",
    "no_figures",
)


def recorded_arguments(args: ReproduceArgs | SweepArgs) -> dict[str, Any]:
    """The resolved arguments that decide the results (all but :data:`EXECUTION_OPTIONS`)."""
    return {k: v for k, v in dataclasses.asdict(args).items() if k not in EXECUTION_OPTIONS}


def part_study_args(parent: Any, where: Path, **fields: Any) -> ReproduceArgs:
    """The arguments of one store of a study made of several (``ibsr claims``, ``ibsr
    robustness``): the run-time options of ``parent`` (its threads, bootstrap, backend, Ray
    address and chunking), the store directory ``where`` (resumed when its store exists), no
    trajectories and no figures of its own (the study draws them), and ``fields`` (the
    experiment name, seed, runs, task, protocol, scenes and learners of the store).

    A store directory without a store is one whose point never started (a study stopped
    after marking it ``INCOMPLETE``, or killed while creating its store): those leftovers
    are removed (:func:`~ibsr.experiment.outdir.clear_unstarted`) and the point starts
    afresh there; anything else in it is still refused, never deleted."""
    clear_unstarted(where)
    stored = (where / STORE_FILE).exists()
    return ReproduceArgs(
        out=str(where),
        resume=str(where) if stored else None,
        threads=parent.threads,
        bootstrap=parent.bootstrap,
        no_trajectory=True,
        no_figures=True,
        backend=parent.backend,
        ray_address=parent.ray_address,
        chunk_runs=parent.chunk_runs,
        **fields,
    )


def make_backend(
    name: str, *, threads: int | None = None, ray_address: str | None = None
) -> Backend:
    """The backend called ``name`` (:data:`BACKENDS`). ``ray`` without Ray installed fails
    here, before anything runs, naming the extra to install."""
    if name == "local":
        if ray_address is not None:
            raise ValueError("--ray-address is an option of --backend ray")
        return LocalBackend(threads)
    if name == "ray":
        return RayBackend(address=ray_address, threads=threads)
    raise ValueError(f"unknown backend {name!r}; the backends are {', '.join(BACKENDS)}")


def backend_for(args: ReproduceArgs | SweepArgs) -> Backend:
    """The backend the arguments ask for (fails at once if it is not available)."""
    return make_backend(args.backend, threads=args.threads, ray_address=args.ray_address)


def open_store(
    args: ReproduceArgs | SweepArgs,
    *,
    experiment: str,
    config: Mapping[str, Any],
    conditions: Sequence[ConditionSpec],
) -> RunStore:
    """The run store of this experiment: ``args.resume``'s, checked against ``config`` and
    ``conditions``, or a new one in the output directory (which must be empty, unless
    ``args.overwrite``). Either way the directory is marked ``INCOMPLETE`` before anything in
    it changes (:mod:`ibsr.experiment.outdir`)."""
    if args.resume is None:
        name, out = output_dir(args)
        prepare_new(out, overwrite=args.overwrite)
        mark_incomplete(out)
        return RunStore.create(
            out, experiment=experiment, name=name, config=config, conditions=conditions
        )
    if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
        raise ValueError(f"--out {args.out} and --resume {args.resume} name different places")
    store = RunStore.open(Path(args.resume))
    try:
        if store.experiment != experiment:
            raise ValueError(
                f"{args.resume} holds a {store.experiment!r} experiment, not {experiment!r}"
            )
        store.check_config(config)
        if [c.key for _, c in store.conditions()] != [c.key for c in conditions]:
            raise ConfigMismatchError(Path(args.resume), ["conditions"])
        mark_incomplete(Path(args.resume))
    except BaseException:
        store.close()
        raise
    return store


def plan_chunks(store: RunStore, n_runs: int, chunk_runs: int) -> list[Chunk]:
    """The runs of every condition not yet in the store, as chunks of consecutive runs of
    at most ``chunk_runs``, in plan order."""
    if chunk_runs < 1:
        raise ValueError(f"--chunk-runs must be at least 1, got {chunk_runs}")
    chunks = []
    for condition_id, condition in store.conditions():
        done = store.done_runs(condition_id)
        first = None
        for run in range(n_runs + 1):
            missing = run < n_runs and run not in done
            if missing and first is None:
                first = run
            if first is not None and (not missing or run - first == chunk_runs):
                chunks.append(Chunk(condition_id, condition, first, run - first))
                first = run if missing else None
    return chunks


def run_study(
    store: RunStore,
    protocol: Protocol,
    backend: Backend,
    *,
    chunk_runs: int,
    progress: IO[str] | None = None,
) -> float | None:
    """Run every unit missing from ``store`` on ``backend``, committing each chunk as it
    finishes (and, on Ctrl-C, the finished runs of the chunks it stops), and return the wall
    time in seconds (``None`` if nothing was missing). The session (command, backend,
    versions) is recorded in the store."""
    chunks = plan_chunks(store, protocol.n_runs, chunk_runs)
    total = len(store.conditions()) * protocol.n_runs
    t0 = time.perf_counter()
    if not chunks:
        return None
    store.begin_session(
        command=" ".join([Path(sys.argv[0]).name, *sys.argv[1:]]),
        backend=backend.name,
        environment=environment_info(),
    )
    try:
        todo = sum(c.count for c in chunks)
        with RunProgress(total, progress, done=total - todo) as bar:
            # On Ctrl-C the backend hands over the runs the interrupted chunks had finished
            # (keep): stored too, so a resume runs only the others.
            def keep(chunk: Chunk, rows: Rows) -> None:
                store.commit(chunk.condition_id, rows)

            for chunk, rows in backend.run(protocol, chunks, bar, keep):
                store.commit(chunk.condition_id, rows)
                bar.describe(chunk.describe())
    finally:
        store.end_session()
    return time.perf_counter() - t0


def protocol_of(
    args: ReproduceArgs | SweepArgs, task_params: Mapping[str, Any], *, record_trajectory: bool
) -> Protocol:
    """The protocol of an experiment's resolved arguments and parsed task parameters."""
    if args.runs is None:
        raise ValueError("the number of runs is not resolved (ibsr.experiment.settings.resolve)")
    return Protocol(
        n_runs=args.runs,
        seed=int(args.seed),
        episodes=args.episodes,
        steps=args.steps,
        goal_mode=args.goal_mode,
        latch_steps=args.latch_steps,
        task_params=task_params,
        record_trajectory=record_trajectory,
    )


def run_and_report(
    args: ReproduceArgs | SweepArgs,
    *,
    experiment: str,
    config: Mapping[str, Any],
    conditions: Sequence[ConditionSpec],
    protocol: Protocol,
    backend: Backend,
    write_report: Callable[..., _Result],
    stream: IO[str] | None,
    progress: IO[str] | None,
) -> _Result:
    """An experiment command from its resolved configuration to its files: open (or resume)
    its store, run the missing units on ``backend``, then
    ``write_report(store, figures=..., stream=..., run_wall=...)``."""
    # open_store marks the directory INCOMPLETE before it changes anything in it.
    with open_store(args, experiment=experiment, config=config, conditions=conditions) as store:
        run_wall = run_study(
            store, protocol, backend, chunk_runs=args.chunk_runs, progress=progress
        )
        result = write_report(store, figures=not args.no_figures, stream=stream, run_wall=run_wall)
        mark_complete(store.path.parent)
        return result
