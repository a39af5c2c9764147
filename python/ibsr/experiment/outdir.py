"""An experiment's output directory: new or resumed, never a mix that looks finished.

A finished experiment directory holds ``summary.json``; a directory being written holds
``INCOMPLETE`` instead (docs/design.md §9). Every command that changes a directory first
writes ``INCOMPLETE`` and only then removes ``summary.json``, writes ``summary.json`` last
and removes ``INCOMPLETE`` after it. A command stopped at any point (Ctrl-C, an error, a
kill) therefore leaves either the old finished directory untouched, or a directory marked
``INCOMPLETE`` whose run store ``--resume`` (or ``ibsr report``) completes.

A new experiment refuses a directory that already has files in it: one holding a run store
is continued with ``--resume``; any other is only replaced with ``--overwrite``, and then as a
whole (its old contents move aside in one rename and are deleted after).
"""

from __future__ import annotations

import os
import secrets
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ibsr.atomic import atomic_write
from ibsr.experiment.store_file import STORE_FILE, TEMPORARY_FILES

__all__ = [
    "INCOMPLETE_FILE",
    "SUMMARY_FILE",
    "being_written",
    "clear_unstarted",
    "mark_complete",
    "mark_incomplete",
    "prepare_new",
]

#: The file of a finished directory, written last.
SUMMARY_FILE = "summary.json"
#: The marker of a directory whose files are being written (or whose writing was stopped).
INCOMPLETE_FILE = "INCOMPLETE"

_INCOMPLETE_TEXT = (
    "This experiment directory is incomplete: a command writing it was stopped or is still\n"
    "running. Its run store (runs.sqlite) keeps every finished run: `ibsr reproduce --resume\n"
    "DIR` (or `ibsr sweep --resume DIR`) runs the rest, `ibsr report DIR` rebuilds the files\n"
    "of a complete store. A study of several stores (`ibsr robustness --out DIR`) resumes by\n"
    "running the same command again. Until then, no file here is a result.\n"
)


def prepare_new(out: Path, *, overwrite: bool) -> None:
    """Make ``out`` an empty directory for a new experiment (creating it if needed).

    A directory with files in it is a ``ValueError`` naming what to do instead: ``--resume``
    if it holds a run store, ``--overwrite`` to replace its contents as a whole. With
    ``overwrite`` it is replaced (:func:`_replace_with_empty`).
    """
    if out.is_dir() and any(out.iterdir()):
        if overwrite:
            _replace_with_empty(out)
        elif (out / STORE_FILE).exists():
            raise ValueError(
                f"{out} already holds a run store ({STORE_FILE}): continue it with "
                f"--resume {out}, replace it with --overwrite, or choose another --out"
            )
        else:
            raise ValueError(
                f"{out} is not empty and holds no run store to resume: choose another --out, "
                "or pass --overwrite to replace its contents"
            )
    out.mkdir(parents=True, exist_ok=True)


def clear_unstarted(out: Path) -> None:
    """Remove what a stopped experiment leaves in ``out`` before its store exists: the
    ``INCOMPLETE`` marker and a half-made store's hidden temporary files (after a kill).
    Nothing else is touched, and nothing at all once ``out`` holds a store; what else is
    there still makes :func:`prepare_new` refuse the directory."""
    if not out.is_dir() or (out / STORE_FILE).exists():
        return
    (out / INCOMPLETE_FILE).unlink(missing_ok=True)
    for leftover in out.glob(TEMPORARY_FILES):
        leftover.unlink(missing_ok=True)


def _replace_with_empty(out: Path) -> None:
    """Replace directory ``out`` by an empty one: the old one is renamed aside in one step
    (so a reader never sees a mix of old and new files), then deleted."""
    aside = out.with_name(f".{out.name}.replaced-{secrets.token_hex(6)}")
    os.replace(out, aside)
    out.mkdir()
    shutil.rmtree(aside)


def mark_incomplete(out: Path) -> None:
    """Mark ``out`` as being written: ``INCOMPLETE`` is written, then ``summary.json``
    removed (in that order: at no moment does the directory look finished while it changes).
    The command must write ``summary.json`` last, then call :func:`mark_complete`."""
    with atomic_write(out / INCOMPLETE_FILE) as f:
        f.write(_INCOMPLETE_TEXT)
    (out / SUMMARY_FILE).unlink(missing_ok=True)


def mark_complete(out: Path) -> None:
    """Remove the ``INCOMPLETE`` marker once ``summary.json`` (written last) is in place."""
    (out / INCOMPLETE_FILE).unlink(missing_ok=True)


@contextmanager
def being_written(out: Path) -> Iterator[None]:
    """:func:`mark_incomplete` on entry, :func:`mark_complete` if the block finishes; if it
    raises (or is interrupted), the marker stays."""
    mark_incomplete(out)
    yield
    mark_complete(out)
