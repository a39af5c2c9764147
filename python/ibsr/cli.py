"""The ``ibsr`` command line: ``ibsr reproduce``, ``ibsr sweep``, ``ibsr claims``,
``ibsr robustness``, ``ibsr report``, ``ibsr scenes`` (and ``ibsr scenes generate KIND``),
``ibsr info``.

This module only parses arguments and calls :mod:`ibsr.experiment`. Each subcommand's
options are generated from one dataclass of documented fields (the style of cleanrl's
``dqn.py``): ``reproduce``, ``sweep``, ``claims`` and ``robustness`` from
:class:`ibsr.experiment.ReproduceArgs`, :class:`ibsr.experiment.SweepArgs`,
:class:`ibsr.experiment.ClaimsArgs` and :class:`ibsr.experiment.RobustnessArgs`, so the
help text, the defaults and the Python API (``ibsr.experiment.reproduce(ReproduceArgs(...))``)
can never drift apart.
"""

from __future__ import annotations

import argparse
import dataclasses
import sqlite3
import sys
import typing
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import ibsr
from ibsr import experiment

__all__ = ["GenerateSceneArgs", "ScenesArgs", "build_parser", "main"]

# Options given once per value (``--param a=1,2 --param b=3``); the other sequences take
# their values after one flag (``--scenes a b``).
_REPEATED = ("param", "set", "task_param", "level")


@dataclass(frozen=True)
class ScenesArgs:
    """List the builtin scenes, print one as TOML, or draw them as PNG."""

    show: str | None = field(
        default=None, metadata={"help": "print this scene (builtin name or file) as TOML"}
    )
    draw: str | None = field(
        default=None, metadata={"help": "draw every builtin scene into this directory as PNG"}
    )


@dataclass(frozen=True)
class GenerateSceneArgs:
    """Generate a scene of KIND (scatter, maze or office) and write it as a TOML scene file:
    the same arguments give the same scene, and every generated scene has a route for the
    robot from start to goal (ibsr.Scene.generate)."""

    out: str | None = field(default=None, metadata={"help": "the TOML file to write (required)"})
    width: float = field(default=6.0, metadata={"help": "area width, m"})
    height: float = field(default=6.0, metadata={"help": "area height, m"})
    density: float = field(
        default=0.1,
        metadata={"help": "in [0, 1]: sticks per m² / share of maze walls kept / smaller rooms"},
    )
    seed: int = field(default=0, metadata={"help": "the generator's seed"})
    cell_size: float = field(default=0.5, metadata={"help": "the grid task's cell side, m"})
    anywhere: bool = field(
        default=False,
        metadata={"help": "scatter only: let sticks fall anywhere (no reserved free route)"},
    )
    movers: int = field(
        default=0,
        metadata={"help": "moving obstacles to add (disks and boxes on paths clear of the walls)"},
    )
    mover_speed: float = field(default=0.4, metadata={"help": "the movers' speed, m/s"})


def _add_dataclass_arguments(parser: argparse.ArgumentParser, cls: type) -> None:
    """One ``--option`` per dataclass field, typed and documented from the field."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        kwargs: dict[str, Any] = {"dest": f.name, **f.metadata}
        if hint is bool:
            kwargs["action"] = "store_true"
        else:
            origin = typing.get_origin(hint)
            types = [a for a in typing.get_args(hint) if a not in (type(None), Ellipsis)]
            kwargs["type"] = types[0] if types else hint
            if origin is tuple:
                if f.name in _REPEATED:
                    kwargs["action"] = "append"
                else:
                    kwargs["nargs"] = "+"
            if f.default not in (None, ()):
                shown = " ".join(f.default) if isinstance(f.default, tuple) else f.default
                kwargs["help"] += f" (default: {shown})"
        # Appended options start from None (argparse would append to a shared default).
        kwargs["default"] = None if kwargs.get("action") == "append" else f.default
        parser.add_argument("--" + f.name.replace("_", "-"), **kwargs)


def _to_dataclass(cls: type, ns: argparse.Namespace) -> Any:
    """The dataclass of a parsed subcommand: lists become tuples, unset repeats defaults."""
    values = {}
    for f in dataclasses.fields(cls):
        value = getattr(ns, f.name)
        if isinstance(value, list):
            value = tuple(value)
        values[f.name] = f.default if value is None else value
    return cls(**values)


def build_parser() -> argparse.ArgumentParser:
    """The ``ibsr`` argument parser with all its subcommands."""
    parser = argparse.ArgumentParser(
        prog="ibsr",
        description="Reinforcement learning of mobile-robot navigation: TOSL-iBSR, Q-SR and "
        "TOSL-QBIASSR on a simulated Pioneer 3-DX (Rust-accelerated).",
    )
    parser.add_argument("--version", action="version", version=f"ibsr {ibsr.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, cls, text in (
        (
            "reproduce",
            experiment.ReproduceArgs,
            "run the paper's experiment (both scenes, 3 learners)",
        ),
        ("sweep", experiment.SweepArgs, "sweep learner parameters and plot their effect"),
        (
            "claims",
            experiment.ClaimsArgs,
            "test the paper's claims on every reconstruction of its gaps and the controls",
        ),
        (
            "robustness",
            experiment.RobustnessArgs,
            "sweep odometry noise, pose source, obstacle density and movers, one at a time",
        ),
        ("scenes", ScenesArgs, "list, print or draw scenes"),
    ):
        p = sub.add_parser(
            name,
            help=text,
            description=(cls.__doc__ or "").replace("\n    ", " "),
        )
        _add_dataclass_arguments(p, cls)
        p.set_defaults(_cls=cls)
        if name == "scenes":
            scenes_sub = p.add_subparsers(dest="scenes_command", metavar="ACTION")
            g = scenes_sub.add_parser(
                "generate",
                help="generate a scatter, maze or office scene into a TOML file",
                description=(GenerateSceneArgs.__doc__ or "").replace("\n    ", " "),
            )
            g.add_argument("kind", metavar="KIND", choices=ibsr.Scene.generated_kinds())
            _add_dataclass_arguments(g, GenerateSceneArgs)
            g.set_defaults(_cls=GenerateSceneArgs)
    p = sub.add_parser(
        "report",
        help="rebuild an experiment's files from its run store (runs nothing)",
        description="Rebuild the summaries, tables, CSV files and figures of the experiment in "
        "DIR from its run store (runs.sqlite), without running anything.",
    )
    p.add_argument("dir", metavar="DIR", help="the experiment's output directory")
    p.add_argument("--no-figures", action="store_true", help="write no PNG figures")
    sub.add_parser("info", help="print the versions and the available scenes and learners")
    sub.add_parser("version", help="print the version")
    return parser


def _info() -> None:
    info = experiment.environment_info()
    info.pop("command", None)
    for k, v in info.items():
        print(f"{k:>10}: {v}")
    print(f"{'learners':>10}: {', '.join(experiment.PAPER_LEARNERS)}")


def _scenes(args: ScenesArgs) -> None:
    if args.show:
        print(experiment.load_scene(args.show).to_toml(), end="")
    elif args.draw:
        for path in experiment.draw_builtin_scenes(args.draw):
            print(path)
    else:
        for line in experiment.describe_builtin_scenes():
            print(line)


def _generate_scene(kind: str, args: GenerateSceneArgs) -> None:
    if not args.out:
        raise ValueError("--out FILE.toml is required")
    scene = ibsr.Scene.generate(
        kind,
        args.width,
        args.height,
        args.density,
        args.seed,
        cell_size=args.cell_size,
        reserve_route=not args.anywhere,
        movers=args.movers,
        mover_speed=args.mover_speed,
    )
    scene.save(args.out)
    movers = f", {len(scene.movers)} movers" if scene.movers else ""
    print(f"{args.out}: {scene.name}, {len(scene.obstacles)} obstacles{movers}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ibsr`` console script; returns the process exit code."""
    parser = build_parser()
    ns = parser.parse_args(argv)
    if ns.command is None:
        parser.print_help(sys.stderr)
        return 2
    if ns.command == "version":
        print(f"ibsr {ibsr.__version__}")
        return 0
    # Errors of the native core (bad parameter, bad scene file...) are user errors here:
    # report them in one line and exit non-zero instead of printing a traceback; so are a
    # full disk or a file size limit (OSError naming the file, sqlite3.Error for the store).
    try:
        if ns.command == "info":
            _info()
            return 0
        if ns.command == "report":
            experiment.report(ns.dir, figures=not ns.no_figures)
            return 0
        args = _to_dataclass(ns._cls, ns)
        if ns.command == "reproduce":
            experiment.reproduce(args, progress=sys.stderr)
        elif ns.command == "sweep":
            experiment.sweep(args, progress=sys.stderr)
        elif ns.command == "claims":
            experiment.run_claims(args, progress=sys.stderr)
        elif ns.command == "robustness":
            experiment.robustness(args, progress=sys.stderr)
        elif ns.command == "scenes" and getattr(ns, "scenes_command", None) == "generate":
            _generate_scene(ns.kind, args)
        elif ns.command == "scenes":
            _scenes(args)
    except (ibsr.IbsrError, experiment.StudyError, ValueError, OSError, sqlite3.Error) as e:
        print(f"ibsr {ns.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\nibsr {ns.command}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
