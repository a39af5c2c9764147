"""What an experiment is asked to do: the arguments of :func:`reproduce` and :func:`sweep`.

Each is one frozen dataclass of documented fields (the style of cleanrl's ``dqn.py``). The
``ibsr`` command line generates its options from these fields (the ``help`` metadata is the
option's help text), so the help, the defaults and the Python API cannot drift apart. Run
names follow cleanrl's ``env__exp__seed__time``: ``{task}__{exp_name}__{seed}__{unix time}``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, TypeVar

import ibsr
from ibsr import _core

__all__ = [
    "BACKENDS",
    "COUNT_MINIMA",
    "DEFAULT_RUNS",
    "GOAL_MODES",
    "LIMITS",
    "MAX_STEPS_PER_RUN",
    "PAPER_LEARNERS",
    "PAPER_SCENES",
    "QUICK",
    "SEED_LIMIT",
    "TASKS",
    "ReproduceArgs",
    "SweepArgs",
    "apply_quick",
    "check_run_options",
    "output_dir",
    "resolve",
    "run_name",
    "validate",
]

#: The scenes of the paper's §V, in the order of its figures.
PAPER_SCENES = ("maze4x4", "scatter6x6")
#: The learners of the paper's comparison.
PAPER_LEARNERS = ("q-sr", "tosl-qbiassr", "tosl-ibsr")
#: The tasks a learner can be run on (``ibsr.Task.kinds()``).
TASKS = ("grid", "wheels", "gridworld")
#: What happens when the robot reaches the goal.
GOAL_MODES = ("latch", "restart", "continue")
#: Where the runs execute (:mod:`ibsr.experiment.backends`).
BACKENDS = ("local", "ray")

#: Default number of independent runs per scene x learner of :func:`reproduce`, per task:
#: chosen so the whole default experiment (2 scenes x 3 learners, 6 x 3600 steps per run)
#: takes about a minute on 2 cores (measured; see the README). The wheels task is far
#: slower per run: its learners rarely latch at the goal early, so most steps are simulated.
DEFAULT_RUNS = {"grid": 128, "wheels": 16, "gridworld": 100}

#: What ``quick`` changes, among the options left at their defaults.
QUICK = {"runs": 2, "episodes": 2, "steps": 300}

_QUICK_HELP = f"{QUICK['runs']} runs of {QUICK['episodes']} episodes x {QUICK['steps']} steps"
_TASK_HELP = (
    "grid: the paper's §V cell moves driving the simulated robot; wheels: the reference "
    "framework's 1 s wheel-speed steps; gridworld: the same cells without physics"
)
_RESUME_HELP = (
    "continue the interrupted experiment in this directory: the options must resolve to its "
    "stored configuration; only the missing runs are run"
)
_BACKEND_HELP = (
    "local: threads of this process; ray: tasks on a Ray cluster (pip install 'ibsr[ray]')"
)
_RAY_ADDRESS_HELP = (
    "the Ray cluster to run on (auto: the one started with `ray start` here; default: a new "
    "local one)"
)
_LATCH_HELP = (
    "the latch closes after more than this many consecutive steps at the goal "
    "(5: the reference framework; 0: at the first arrival, as the paper's text reads)"
)
_CHUNK_HELP = "runs per task: each chunk is run, and stored, as one piece of work"
_TASK_PARAM_HELP = (
    "override a field of the task configuration, NAME=VALUE, dots for nested fields "
    "(e.g. --task-param reward.kind=shaped --task-param move_time_limit=3); repeatable"
)
_OVERWRITE_HELP = (
    "replace the contents of a non-empty --out directory as a whole (without it, such a "
    "directory is refused, unless --resume continues its run store)"
)


def _help(text: str, **more: object) -> dict[str, object]:
    return {"help": text, **more}


@dataclass(frozen=True)
class ReproduceArgs:
    """Run the paper's comparison: scenes maze4x4 and scatter6x6 x Q-SR, TOSL-QBIASSR,
    TOSL-iBSR, many seeded runs each, and write figures, a table and JSON/CSV results."""

    exp_name: str = field(default="reproduce", metadata=_help("name of this experiment"))
    seed: int = field(default=1, metadata=_help("base seed; run i uses a seed derived from it"))
    runs: int | None = field(
        default=None,
        metadata=_help(
            "independent seeded runs per scene x learner (default: "
            + ", ".join(f"{n} for {t}" for t, n in DEFAULT_RUNS.items())
            + f"; --quick: {QUICK['runs']})"
        ),
    )
    task: str = field(default="grid", metadata=_help(_TASK_HELP, choices=TASKS))
    task_param: tuple[str, ...] = field(
        default=(), metadata=_help(_TASK_PARAM_HELP, metavar="NAME=VALUE")
    )
    episodes: int = field(default=6, metadata=_help("episodes per run (Q carries over)"))
    steps: int = field(default=3600, metadata=_help("steps per episode"))
    goal_mode: str = field(
        default="latch",
        metadata=_help(
            "what happens at the goal: latch (stop, log +R), restart, continue",
            choices=GOAL_MODES,
        ),
    )
    latch_steps: int = field(default=5, metadata=_help(_LATCH_HELP))
    scenes: tuple[str, ...] = field(
        default=PAPER_SCENES, metadata=_help("scenes (builtin names or scene TOML files)")
    )
    learners: tuple[str, ...] = field(
        default=PAPER_LEARNERS,
        metadata=_help("learners to compare (the presets of ibsr.Agent.presets())"),
    )
    quick: bool = field(
        default=False,
        metadata=_help(f"a run of a few seconds: {_QUICK_HELP}"),
    )
    out: str | None = field(
        default=None, metadata=_help("output directory (default runs/<run name>)")
    )
    threads: int | None = field(
        default=None, metadata=_help("worker threads for the runs (default: all cores)")
    )
    bootstrap: int = field(default=4000, metadata=_help("bootstrap resamples per CI"))
    no_trajectory: bool = field(
        default=False, metadata=_help("do not record trajectories (no trajectory figures)")
    )
    no_figures: bool = field(default=False, metadata=_help("write no PNG figures"))
    resume: str | None = field(default=None, metadata=_help(_RESUME_HELP, metavar="DIR"))
    overwrite: bool = field(default=False, metadata=_help(_OVERWRITE_HELP))
    backend: str = field(default="local", metadata=_help(_BACKEND_HELP, choices=BACKENDS))
    ray_address: str | None = field(default=None, metadata=_help(_RAY_ADDRESS_HELP, metavar="ADDR"))
    chunk_runs: int = field(default=4, metadata=_help(_CHUNK_HELP))


@dataclass(frozen=True)
class SweepArgs:
    """Run one learner over a grid of its parameters x seeds and show each parameter's effect
    (one tidy table, one sensitivity figure per parameter)."""

    exp_name: str = field(default="sweep", metadata=_help("name of this experiment"))
    param: tuple[str, ...] = field(
        default=(),
        metadata=_help(
            "a swept learner parameter NAME=V1,V2,... (repeat the option for a grid); "
            "values are JSON (numbers, true/false) or bare strings, e.g. "
            "--param heuristic_weight=0,1,5,20 --param selection=sample,argmax",
            metavar="NAME=V1,V2,...",
        ),
    )
    set: tuple[str, ...] = field(
        default=(),
        metadata=_help(
            "a fixed learner parameter NAME=VALUE applied to every combination",
            metavar="NAME=VALUE",
        ),
    )
    learner: str = field(default="tosl-ibsr", metadata=_help("the learner whose parameters vary"))
    seed: int = field(default=1, metadata=_help("base seed"))
    runs: int = field(default=4, metadata=_help("seeded runs per combination and scene"))
    task: str = field(default="grid", metadata=_help("grid, wheels or gridworld", choices=TASKS))
    task_param: tuple[str, ...] = field(
        default=(), metadata=_help(_TASK_PARAM_HELP, metavar="NAME=VALUE")
    )
    episodes: int = field(default=6, metadata=_help("episodes per run"))
    steps: int = field(default=3600, metadata=_help("steps per episode"))
    goal_mode: str = field(
        default="latch", metadata=_help("latch, restart or continue", choices=GOAL_MODES)
    )
    latch_steps: int = field(default=5, metadata=_help(_LATCH_HELP))
    scenes: tuple[str, ...] = field(default=PAPER_SCENES, metadata=_help("scenes"))
    quick: bool = field(default=False, metadata=_help(f"a few seconds: {_QUICK_HELP}"))
    out: str | None = field(
        default=None, metadata=_help("output directory (default runs/<run name>)")
    )
    threads: int | None = field(default=None, metadata=_help("worker threads (default: all)"))
    bootstrap: int = field(default=2000, metadata=_help("bootstrap resamples per CI"))
    no_figures: bool = field(default=False, metadata=_help("write no PNG figures"))
    resume: str | None = field(default=None, metadata=_help(_RESUME_HELP, metavar="DIR"))
    overwrite: bool = field(default=False, metadata=_help(_OVERWRITE_HELP))
    backend: str = field(default="local", metadata=_help(_BACKEND_HELP, choices=BACKENDS))
    ray_address: str | None = field(default=None, metadata=_help(_RAY_ADDRESS_HELP, metavar="ADDR"))
    chunk_runs: int = field(default=4, metadata=_help(_CHUNK_HELP))


_Args = TypeVar("_Args", ReproduceArgs, SweepArgs)


class _HasQuick(Protocol):
    @property
    def quick(self) -> bool: ...


_AnyArgs = TypeVar("_AnyArgs", bound=_HasQuick)


def apply_quick(args: _AnyArgs, quick: Mapping[str, Any]) -> _AnyArgs:
    """The arguments dataclass ``args`` with ``quick``'s values for the options still at
    their defaults, if ``args.quick`` (every experiment's ``--quick``); else ``args``.

    >>> apply_quick(ReproduceArgs(quick=True, runs=3), QUICK).runs, QUICK["steps"]
    (3, 300)
    """
    if not args.quick:
        return args
    defaults = {f.name: f.default for f in dataclasses.fields(args)}  # type: ignore[arg-type]
    changes = {k: v for k, v in quick.items() if getattr(args, k) == defaults[k]}
    return dataclasses.replace(args, **changes)  # type: ignore[type-var]


def resolve(args: _Args) -> _Args:
    """``args`` with ``quick`` applied and the per-task default number of runs filled in.

    ``quick`` changes only the options still at their defaults, so ``quick=True, runs=3``
    runs 3 runs of the quick length. ``runs=None`` becomes ``DEFAULT_RUNS[task]``. An
    unknown task raises ``ValueError``.
    """
    if args.task not in TASKS:
        raise ValueError(f"unknown task {args.task!r}; the tasks are {', '.join(TASKS)}")
    args = apply_quick(args, QUICK)
    if args.runs is None:
        args = dataclasses.replace(args, runs=DEFAULT_RUNS[args.task])
    return args


#: Seeds are unsigned 64-bit integers in the native core.
SEED_LIMIT = 2**64

#: The largest value of each count option (an ``InvalidParameterError`` above it, exit code
#: 2 on the command line), checked before anything is created: the native core's limits
#: (``ibsr._core.LIMITS``, docs/design.md §9), and the options of this layer alone.
LIMITS = {
    "runs": _core.LIMITS["runs"],
    "chunk_runs": _core.LIMITS["runs"],
    "episodes": _core.LIMITS["episodes"],
    "steps": _core.LIMITS["steps"],
    "bootstrap": 10**6,
    "threads": _core.LIMITS["threads"],
}
#: The most steps one run may record (``episodes * steps``; the native core's limit).
MAX_STEPS_PER_RUN = _core.LIMITS["steps_per_run"]


def validate(args: ReproduceArgs | SweepArgs) -> None:
    """Raise ``ibsr.InvalidParameterError`` (a ``ValueError``) naming the option when a count
    is below 1 or above its limit (:data:`LIMITS`) or no scene is given,
    ``ibsr.InvalidTypeError`` when a count or the seed is not an integer, and
    ``ibsr.ConfigError`` when the seed is not in ``[0, 2**64)`` or the backend is unknown.

    Names, parameters and files are checked where they are resolved (the learner and task
    configurations, the scenes), before the first run.
    """
    # Each integer option and its least value (0 for latch_steps: the first arrival).
    check_run_options(args, {**COUNT_MINIMA, "latch_steps": 0})
    if not args.scenes:
        raise ibsr.InvalidParameterError("--scenes needs at least one scene")


#: The count options every experiment has, and their least values.
COUNT_MINIMA = {
    "runs": 1,
    "episodes": 1,
    "steps": 1,
    "bootstrap": 1,
    "chunk_runs": 1,
    "threads": 1,
}


def check_run_options(args: Any, minima: Mapping[str, int]) -> None:
    """The checks of :func:`validate` that every experiment's arguments share: the seed, each
    integer option of ``minima`` against its least value (``threads`` may be ``None``: every
    core), the counts against :data:`LIMITS`, the steps of a run, and the backend."""
    # Checked before anything is created: an error here leaves no output directory behind.
    if isinstance(args.seed, bool) or not isinstance(args.seed, int):
        raise ibsr.InvalidTypeError(f"--seed must be an integer, got {args.seed!r}")
    if not 0 <= args.seed < SEED_LIMIT:
        raise ibsr.ConfigError(f"--seed must be in [0, 2**64), got {args.seed}")
    for name, minimum in minima.items():
        value = getattr(args, name)
        if value is None and name == "threads":
            continue  # every core
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            raise ibsr.InvalidTypeError(f"--{_option(name)} must be an integer, got {value!r}")
        if value is None or value < minimum:
            raise ibsr.InvalidParameterError(
                f"--{_option(name)} must be at least {minimum}, got {value}"
            )
    # Checked before anything is allocated or created (docs/design.md §9): each limit is far
    # above any experiment that finishes in a day, and far below what would exhaust memory.
    for name, limit in LIMITS.items():
        value = getattr(args, name)
        if value is not None and value > limit:
            raise ibsr.InvalidParameterError(
                f"invalid parameter `--{_option(name)}` = {value}: must be at most {limit}"
            )
    if args.episodes * args.steps > MAX_STEPS_PER_RUN:
        raise ibsr.InvalidParameterError(
            f"invalid parameters `--episodes` x `--steps` = {args.episodes} x {args.steps}: "
            f"a run's records must hold at most {MAX_STEPS_PER_RUN} steps"
        )
    if args.backend not in BACKENDS:
        raise ibsr.ConfigError(
            f"unknown backend {args.backend!r}; the backends are {', '.join(BACKENDS)}"
        )


def _option(name: str) -> str:
    """The command-line spelling of a field: ``chunk_runs`` -> ``chunk-runs``."""
    return name.replace("_", "-")


def run_name(task: str, exp_name: str, seed: int, now: float | None = None) -> str:
    """cleanrl-style run name ``{task}__{exp_name}__{seed}__{unix time}``.

    >>> run_name("grid", "reproduce", 1, now=1700000000.5)
    'grid__reproduce__1__1700000000'
    """
    return f"{task}__{exp_name}__{seed}__{int(now if now is not None else time.time())}"


def output_dir(args: ReproduceArgs | SweepArgs) -> tuple[str, Path]:
    """The run's name and its output directory (``args.out``, else ``runs/<run name>``),
    which is created."""
    name = run_name(args.task, args.exp_name, args.seed)
    out = Path(args.out) if args.out else Path("runs") / name
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    return name, out
