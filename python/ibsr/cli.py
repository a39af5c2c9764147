"""The ``ibsr`` command line: ``ibsr reproduce``, ``ibsr sweep``, ``ibsr scenes``, ``ibsr info``.

Each subcommand's options are one dataclass of documented fields (the style of cleanrl's
``dqn.py``): the parser is generated from the dataclass, so the help text, the defaults and
the Python API (``ibsr.experiment.reproduce(ReproduceArgs(...))``) can never drift apart.
Run names follow cleanrl's ``env__exp__seed__time``: ``{task}__{exp_name}__{seed}__{unix time}``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import typing
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "DEFAULT_RUNS",
    "ReproduceArgs",
    "ScenesArgs",
    "SweepArgs",
    "build_parser",
    "main",
]

#: Default number of independent runs per scene x learner of ``ibsr reproduce``, per task:
#: chosen so the whole default experiment (2 scenes x 3 learners, 6 x 3600 steps per run)
#: takes about a minute on 2 cores (measured; see the README). The wheels task is far
#: slower per run: its learners rarely latch at the goal early, so most steps are simulated.
DEFAULT_RUNS = {"grid": 128, "wheels": 16, "gridworld": 100}

_TASKS = ("grid", "wheels", "gridworld")
_GOAL_MODES = ("latch", "restart", "continue")


def _help(text: str) -> dict[str, str]:
    return {"help": text}


@dataclass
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
            + "; --quick: 2)"
        ),
    )
    task: str = field(
        default="grid",
        metadata={
            "help": "grid: the paper's §V cell moves driving the simulated robot; wheels: "
            "the reference framework's 1 s wheel-speed steps; gridworld: the same cells "
            "without physics",
            "choices": _TASKS,
        },
    )
    task_param: list[str] = field(
        default_factory=list,
        metadata={
            "help": "override a field of the task configuration, NAME=VALUE, dots for nested "
            "fields (e.g. --task-param reward.kind=shaped --task-param move_time_limit=3); "
            "repeatable",
            "metavar": "NAME=VALUE",
        },
    )
    episodes: int = field(default=6, metadata=_help("episodes per run (Q carries over)"))
    steps: int = field(default=3600, metadata=_help("steps per episode"))
    goal_mode: str = field(
        default="latch",
        metadata={
            "help": "what happens at the goal: latch (stop, log +R), restart, continue",
            "choices": _GOAL_MODES,
        },
    )
    scenes: list[str] = field(
        default_factory=lambda: ["maze4x4", "scatter6x6"],
        metadata=_help("scenes (builtin names or scene TOML files)"),
    )
    learners: list[str] = field(
        default_factory=lambda: ["q-sr", "tosl-qbiassr", "tosl-ibsr"],
        metadata=_help("learners to compare"),
    )
    quick: bool = field(
        default=False,
        metadata=_help("a run of a few seconds: 2 runs of 2 episodes x 300 steps"),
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


@dataclass
class SweepArgs:
    """Run one learner over a grid of its parameters x seeds and show each parameter's effect
    (one tidy table, one sensitivity figure per parameter)."""

    exp_name: str = field(default="sweep", metadata=_help("name of this experiment"))
    param: list[str] = field(
        default_factory=list,
        metadata={
            "help": "a swept learner parameter NAME=V1,V2,... (repeat the option for a grid); "
            "values are JSON (numbers, true/false) or bare strings, e.g. "
            "--param heuristic_weight=0,1,5,20 --param selection=sample,argmax",
            "metavar": "NAME=V1,V2,...",
        },
    )
    set: list[str] = field(
        default_factory=list,
        metadata={
            "help": "a fixed learner parameter NAME=VALUE applied to every combination",
            "metavar": "NAME=VALUE",
        },
    )
    learner: str = field(default="tosl-ibsr", metadata=_help("the learner whose parameters vary"))
    seed: int = field(default=1, metadata=_help("base seed"))
    runs: int = field(default=4, metadata=_help("seeded runs per combination and scene"))
    task: str = field(
        default="grid", metadata={"help": "grid, wheels or gridworld", "choices": _TASKS}
    )
    task_param: list[str] = field(
        default_factory=list,
        metadata={
            "help": "override a field of the task configuration, NAME=VALUE, dots for nested "
            "fields (e.g. --task-param reward.kind=shaped --task-param move_time_limit=3); "
            "repeatable",
            "metavar": "NAME=VALUE",
        },
    )
    episodes: int = field(default=6, metadata=_help("episodes per run"))
    steps: int = field(default=3600, metadata=_help("steps per episode"))
    goal_mode: str = field(
        default="latch", metadata={"help": "latch, restart or continue", "choices": _GOAL_MODES}
    )
    scenes: list[str] = field(
        default_factory=lambda: ["maze4x4", "scatter6x6"], metadata=_help("scenes")
    )
    quick: bool = field(
        default=False, metadata=_help("a few seconds: 2 runs of 2 episodes x 300 steps")
    )
    out: str | None = field(
        default=None, metadata=_help("output directory (default runs/<run name>)")
    )
    threads: int | None = field(default=None, metadata=_help("worker threads (default: all)"))
    bootstrap: int = field(default=2000, metadata=_help("bootstrap resamples per CI"))
    no_figures: bool = field(default=False, metadata=_help("write no PNG figures"))


@dataclass
class ScenesArgs:
    """List the builtin scenes, print one as TOML, or draw them as PNG."""

    show: str | None = field(
        default=None, metadata=_help("print this scene (builtin name or file) as TOML")
    )
    draw: str | None = field(
        default=None, metadata=_help("draw every builtin scene into this directory as PNG")
    )


def _add_dataclass_arguments(parser: argparse.ArgumentParser, cls: type) -> None:
    """One ``--option`` per dataclass field, typed and documented from the field."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        name = "--" + f.name.replace("_", "-")
        hint = hints[f.name]
        meta = dict(f.metadata)
        kwargs: dict[str, Any] = {"dest": f.name, "help": meta.pop("help", "")}
        kwargs.update(meta)
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if hint is bool:
            kwargs["action"] = "store_true"
        else:
            origin = typing.get_origin(hint)
            args = [a for a in typing.get_args(hint) if a is not type(None)]
            if origin is list:
                kwargs["type"] = args[0]
                kwargs["action"] = "append" if f.name in ("param", "set", "task_param") else None
                if kwargs["action"] is None:
                    del kwargs["action"]
                    kwargs["nargs"] = "+"
            elif args:  # Optional[X]
                kwargs["type"] = args[0]
            else:
                kwargs["type"] = hint
            if default not in (None, []):
                shown = " ".join(default) if isinstance(default, list) else default
                kwargs["help"] += f" (default: {shown})"
        kwargs["default"] = None if kwargs.get("action") == "append" else default
        parser.add_argument(name, **kwargs)


def _to_dataclass(cls: type, ns: argparse.Namespace) -> Any:
    values = {f.name: getattr(ns, f.name) for f in dataclasses.fields(cls)}
    for f in dataclasses.fields(cls):
        if values[f.name] is None and f.default_factory is not dataclasses.MISSING:
            values[f.name] = f.default_factory()
    return cls(**values)


def build_parser() -> argparse.ArgumentParser:
    """The ``ibsr`` argument parser with all its subcommands."""
    from ibsr import __version__

    parser = argparse.ArgumentParser(
        prog="ibsr",
        description="Reinforcement learning of mobile-robot navigation: TOSL-iBSR, Q-SR and "
        "TOSL-QBIASSR on a simulated Pioneer 3-DX (Rust-accelerated).",
    )
    parser.add_argument("--version", action="version", version=f"ibsr {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, cls, text in (
        ("reproduce", ReproduceArgs, "run the paper's experiment (both scenes, 3 learners)"),
        ("sweep", SweepArgs, "sweep learner parameters and plot their effect"),
        ("scenes", ScenesArgs, "list, print or draw scenes"),
    ):
        p = sub.add_parser(
            name,
            help=text,
            description=(cls.__doc__ or "").replace("\n    ", " "),
        )
        _add_dataclass_arguments(p, cls)
        p.set_defaults(_cls=cls)
    sub.add_parser("info", help="print the versions and the available scenes and learners")
    sub.add_parser("version", help="print the version")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ibsr`` console script; returns the process exit code."""
    parser = build_parser()
    ns = parser.parse_args(argv)
    if ns.command is None:
        parser.print_help(sys.stderr)
        return 2
    if ns.command == "version":
        from ibsr import __version__

        print(f"ibsr {__version__}")
        return 0
    import ibsr
    from ibsr import experiment

    # Errors of the native core (bad parameter, bad scene file...) are user errors here:
    # report them in one line and exit non-zero instead of printing a traceback.
    user_errors: tuple[type[BaseException], ...] = (ValueError, OSError)
    if isinstance(getattr(ibsr, "IbsrError", None), type):
        user_errors = (ibsr.IbsrError, *user_errors)
    try:
        if ns.command == "info":
            return experiment.print_info()
        args = _to_dataclass(ns._cls, ns)
        if ns.command == "reproduce":
            experiment.reproduce(args)
        elif ns.command == "sweep":
            experiment.sweep(args)
        elif ns.command == "scenes":
            return experiment.scenes_command(args)
    except user_errors as e:
        print(f"ibsr {ns.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\nibsr {ns.command}: interrupted", file=sys.stderr)
        return 130
    return 0


# Run-name helper shared by the subcommands.
def run_name(task: str, exp_name: str, seed: int, now: float | None = None) -> str:
    """cleanrl-style run name ``{task}__{exp_name}__{seed}__{unix time}``."""
    import time

    return f"{task}__{exp_name}__{seed}__{int(now if now is not None else time.time())}"


def default_out(name: str) -> Path:
    """``runs/<run name>`` relative to the working directory."""
    return Path("runs") / name
