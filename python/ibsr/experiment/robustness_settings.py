"""What ``ibsr robustness`` is asked to do (:class:`RobustnessArgs`); the study itself is
:mod:`ibsr.experiment.robustness`, its factors and levels
:mod:`ibsr.experiment.robustness_plan`.

:class:`RobustnessArgs` is one frozen dataclass of documented fields, as the arguments of
``reproduce``, ``sweep`` and ``claims`` are: the command line generates its options from it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from ibsr.experiment.robustness_plan import FACTORS
from ibsr.experiment.settings import BACKENDS, COUNT_MINIMA, apply_quick, check_run_options

__all__ = [
    "DEFAULT_ROBUSTNESS_RUNS",
    "EXPERIMENT",
    "ROBUSTNESS_QUICK",
    "RobustnessArgs",
    "resolve_robustness_args",
    "validate_robustness_args",
]

#: Seeded runs per condition and learner: the default study (13 points x 4 learners x 32
#: runs of 4 episodes x 1500 steps) then costs about 320 s of CPU time, about 3 minutes on 2
#: idle cores (measured; see docs/robustness.md).
DEFAULT_ROBUSTNESS_RUNS = 32
#: What ``--quick`` changes among the options left at their defaults.
ROBUSTNESS_QUICK = {"runs": 2, "episodes": 2, "steps": 300}
#: The run store experiment name of a robustness study's stores.
EXPERIMENT = "robustness"


def _help(text: str, **more: object) -> dict[str, object]:
    return {"help": text, **more}


@dataclass(frozen=True)
class RobustnessArgs:
    """Sweep odometry noise, pose source, obstacle density and moving obstacles one factor
    at a time around a base condition, for Q-SR, TOSL-QBIASSR, TOSL-iBSR and the alpha = 0
    control, and write robustness.json, robustness.md, robustness.csv and one figure per
    metric against every factor."""

    seed: int = field(default=1, metadata=_help("base seed; run i uses a seed derived from it"))
    runs: int | None = field(
        default=None,
        metadata=_help(
            f"seeded runs per condition and learner (default {DEFAULT_ROBUSTNESS_RUNS}; "
            f"--quick: {ROBUSTNESS_QUICK['runs']})"
        ),
    )
    episodes: int = field(default=4, metadata=_help("episodes per run (Q carries over)"))
    steps: int = field(default=1500, metadata=_help("steps per episode"))
    quick: bool = field(
        default=False,
        metadata=_help(
            f"a run of under a minute: {ROBUSTNESS_QUICK['runs']} runs of "
            f"{ROBUSTNESS_QUICK['episodes']} episodes x {ROBUSTNESS_QUICK['steps']} steps"
        ),
    )
    factors: tuple[str, ...] = field(
        default=tuple(FACTORS),
        metadata=_help("the factors to sweep", metavar="FACTOR"),
    )
    level: tuple[str, ...] = field(
        default=(),
        metadata=_help(
            "sweep only these levels of a factor, FACTOR=L1,L2,... (e.g. --level "
            "pose_source=truth,mcl); repeatable",
            metavar="FACTOR=L1,L2,...",
        ),
    )
    out: str | None = field(
        default=None,
        metadata=_help("output directory (default runs/robustness__<seed>); resumed if it exists"),
    )
    overwrite: bool = field(
        default=False,
        metadata=_help("replace the contents of a non-empty --out directory as a whole"),
    )
    threads: int | None = field(default=None, metadata=_help("worker threads (default: all)"))
    bootstrap: int = field(default=4000, metadata=_help("bootstrap resamples per interval"))
    no_figures: bool = field(default=False, metadata=_help("write no PNG figures"))
    backend: str = field(
        default="local", metadata=_help("local threads or a Ray cluster", choices=BACKENDS)
    )
    ray_address: str | None = field(
        default=None, metadata=_help("the Ray cluster to run on", metavar="ADDR")
    )
    chunk_runs: int = field(default=4, metadata=_help("runs per task of the backend"))


def resolve_robustness_args(args: RobustnessArgs) -> RobustnessArgs:
    """``args`` with ``quick`` applied to the options still at their defaults and the
    default number of runs filled in."""
    args = apply_quick(args, ROBUSTNESS_QUICK)
    if args.runs is None:
        args = dataclasses.replace(args, runs=DEFAULT_ROBUSTNESS_RUNS)
    return args


def validate_robustness_args(args: RobustnessArgs) -> None:
    """The checks every experiment's arguments share
    (:func:`ibsr.experiment.settings.check_run_options`): ``ibsr.InvalidParameterError``
    naming a count below 1 or above its limit, ``ibsr.InvalidTypeError`` for a count or seed
    that is not an integer, ``ibsr.ConfigError`` for a seed outside ``[0, 2**64)`` or an
    unknown backend. The factors and levels are checked by
    :func:`ibsr.experiment.robustness_plan.plan`."""
    check_run_options(args, COUNT_MINIMA)
