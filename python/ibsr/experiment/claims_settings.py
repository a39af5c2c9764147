"""What ``ibsr claims`` is asked to do (:class:`ClaimsArgs`) and what it found
(:class:`ClaimsStudy`); the study itself is :mod:`ibsr.experiment.claims_study`.

:class:`ClaimsArgs` is one frozen dataclass of documented fields, as the arguments of
``reproduce`` and ``sweep`` are (:mod:`ibsr.experiment.settings`): the command line
generates its options from them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import ibsr
from ibsr.experiment.reconstructions import Reconstruction
from ibsr.experiment.records import RunArrays
from ibsr.experiment.settings import BACKENDS, COUNT_MINIMA, apply_quick, check_run_options

__all__ = [
    "CLAIMS_QUICK",
    "DEFAULT_CLAIM_RUNS",
    "EXPERIMENT",
    "ClaimsArgs",
    "ClaimsStudy",
    "resolve_claims_args",
    "validate_claims_args",
]


#: Runs per condition by task: the default study then takes about 15 minutes on 2 cores
#: (measured; see docs/claims.md). A wheels run costs several grid runs.
DEFAULT_CLAIM_RUNS = {"grid": 16, "wheels": 8, "gridworld": 16}
#: What ``--quick`` changes among the options left at their defaults.
CLAIMS_QUICK = {"runs": 2, "episodes": 2, "steps": 300}
#: The run store experiment name of a claims study's stores.
EXPERIMENT = "claims"


def _help(text: str, **more: object) -> dict[str, object]:
    return {"help": text, **more}


@dataclass(frozen=True)
class ClaimsArgs:
    """Test the paper's claims: run every reconstruction of its gaps (one factor at a time
    around the default and around the best match to the paper's shapes) and the controls,
    and write claims.json, claims.md and the figures in the paper's layout."""

    seed: int = field(default=1, metadata=_help("base seed; run i uses a seed derived from it"))
    runs: int | None = field(
        default=None,
        metadata=_help(
            "seeded runs per condition (default: "
            + ", ".join(f"{n} for {t}" for t, n in DEFAULT_CLAIM_RUNS.items())
            + f"; --quick: {CLAIMS_QUICK['runs']})"
        ),
    )
    episodes: int = field(default=6, metadata=_help("episodes per run (Q carries over)"))
    steps: int = field(default=3600, metadata=_help("steps per episode"))
    quick: bool = field(
        default=False,
        metadata=_help(
            f"a run of under a minute: {CLAIMS_QUICK['runs']} runs of "
            f"{CLAIMS_QUICK['episodes']} episodes x {CLAIMS_QUICK['steps']} steps"
        ),
    )
    out: str | None = field(
        default=None,
        metadata=_help("output directory (default runs/claims__<seed>); resumed if it exists"),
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


def resolve_claims_args(args: ClaimsArgs) -> ClaimsArgs:
    """``args`` with ``quick`` applied to the options still at their defaults."""
    return apply_quick(args, CLAIMS_QUICK)


def validate_claims_args(args: ClaimsArgs) -> None:
    """The checks every experiment's arguments share
    (:func:`ibsr.experiment.settings.check_run_options`): ``ibsr.InvalidParameterError``
    naming a count below its least value or above its limit, ``ibsr.InvalidTypeError`` for a
    count or seed that is not an integer, ``ibsr.ConfigError`` for a seed outside
    ``[0, 2**64)`` or an unknown backend; and at least two episodes, which the claims compare.
    ``runs`` may be ``None``: each task's default (:data:`DEFAULT_CLAIM_RUNS`)."""
    minima = dict(COUNT_MINIMA)
    if args.runs is None:
        del minima["runs"]
    check_run_options(args, minima)
    if args.episodes < 2:
        raise ibsr.InvalidParameterError(
            f"--episodes must be at least 2: the claims compare episodes, got {args.episodes}"
        )


@dataclass
class ClaimsStudy:
    """What ``ibsr claims`` ran and found: the reconstructions (by name, in order, with the
    stage and the name of an identical earlier one), their runs, their claims, the skipped
    ones with the reason, the controls that exist, and the headline's name."""

    out: Path
    args: ClaimsArgs
    reconstructions: dict[str, Reconstruction] = field(default_factory=dict)
    stages: dict[str, str] = field(default_factory=dict)
    same_as: dict[str, str] = field(default_factory=dict)
    skipped: dict[str, tuple[Reconstruction, str]] = field(default_factory=dict)
    runs: dict[str, dict[str, dict[str, RunArrays]]] = field(default_factory=dict)
    results: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    controls: tuple[str, ...] = ()
    with_controls: tuple[str, ...] = ()
    headline: str = "default"
    files: list[Path] = field(default_factory=list)
