"""The run store's file (``runs.sqlite``): its tables, and its creation, all or nothing.

A new store is built whole (tables, ``meta`` and ``conditions`` rows) in a hidden temporary
file beside it, ``.runs.sqlite.<hex>.tmp``, and then hard-linked into place, so that a
Ctrl-C or a kill at any moment leaves no store or a complete one, never a store that
``--resume`` cannot read. A link, unlike a rename, never replaces a file: of two processes
creating one store at once, one is refused (on a file system without hard links, a rename
after a last check: a narrow window in which it could replace the other's store).
:class:`ibsr.experiment.RunStore` reads and writes the store; this module only makes it.
"""

from __future__ import annotations

import errno
import os
import secrets
import sqlite3
from collections.abc import Iterable, Sequence
from pathlib import Path

from ibsr.atomic import fsync_directory

__all__ = ["SCHEMA", "STORE_FILE", "TEMPORARY_FILES", "create_store_file", "transaction"]

#: The store's file name inside an experiment's output directory.
STORE_FILE = "runs.sqlite"
#: The files of a store being made (left by a kill), as a glob: the temporary store
#: ``.runs.sqlite.<hex>.tmp`` and its rollback journal.
TEMPORARY_FILES = f".{STORE_FILE}.*.tmp*"
#: The layout's version (2: the wall-time columns beside the CPU-time ones).
SCHEMA = 2
#: What ``os.link`` raises where the file system has no hard links (FAT, some network and
#: FUSE file systems).
_NO_HARD_LINKS = frozenset(
    code for code in (errno.EPERM, errno.ENOTSUP, getattr(errno, "EOPNOTSUPP", None)) if code
)

#: The statements that create a store's tables.
_TABLES = (
    "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
    """CREATE TABLE conditions (
    id INTEGER PRIMARY KEY, key TEXT NOT NULL UNIQUE, scene TEXT NOT NULL,
    scene_label TEXT NOT NULL, task TEXT NOT NULL, learner TEXT NOT NULL, params TEXT NOT NULL
)""",
    """CREATE TABLE sessions (
    id INTEGER PRIMARY KEY, started REAL NOT NULL, finished REAL, command TEXT NOT NULL,
    backend TEXT NOT NULL, environment TEXT NOT NULL, units INTEGER NOT NULL DEFAULT 0
)""",
    """CREATE TABLE units (
    condition INTEGER NOT NULL REFERENCES conditions(id), run INTEGER NOT NULL,
    seed TEXT NOT NULL, steps INTEGER NOT NULL, cpu_learner_s REAL NOT NULL,
    cpu_env_s REAL NOT NULL, cpu_total_s REAL NOT NULL, wall_learner_s REAL NOT NULL,
    wall_env_s REAL NOT NULL, wall_total_s REAL NOT NULL, episodes TEXT NOT NULL,
    rewards BLOB NOT NULL, trajectory BLOB, wall_s REAL NOT NULL, worker TEXT NOT NULL,
    session INTEGER REFERENCES sessions(id), PRIMARY KEY (condition, run)
)""",
)


class transaction:
    """``BEGIN IMMEDIATE`` ... ``COMMIT``, or ``ROLLBACK`` on an exception."""

    def __init__(self, db: sqlite3.Connection) -> None:
        self._db = db

    def __enter__(self) -> None:
        self._db.execute("BEGIN IMMEDIATE")

    def __exit__(self, exc_type: object, *rest: object) -> None:
        if exc_type is None:
            self._db.execute("COMMIT")
        elif self._db.in_transaction:
            # After SQLITE_FULL or an I/O error SQLite has rolled back already: a ROLLBACK
            # would raise "no transaction is active" in place of the error itself.
            self._db.execute("ROLLBACK")


def create_store_file(
    out: Path, meta: Sequence[tuple[str, str]], conditions: Iterable[tuple[object, ...]]
) -> Path:
    """Create ``out/runs.sqlite`` with these ``meta`` (key, value) and ``conditions`` rows
    (key, scene, scene_label, task, learner, params); its path. A store already there is a
    ``ValueError`` naming ``--resume``. An exception (Ctrl-C included) before the store is in
    place leaves no file."""
    path = out / STORE_FILE
    if path.exists():
        raise _store_exists(out)
    tmp = path.with_name(f".{STORE_FILE}.{secrets.token_hex(8)}.tmp")
    try:
        # The default rollback journal, not WAL, while the file is private: its commit
        # leaves one self-contained file to link into place.
        db = sqlite3.connect(tmp, isolation_level=None)
        try:
            db.execute("PRAGMA synchronous=FULL")
            with transaction(db):
                for statement in _TABLES:
                    db.execute(statement)
                db.executemany("INSERT INTO meta VALUES (?, ?)", meta)
                db.executemany(
                    "INSERT INTO conditions (key, scene, scene_label, task, learner, params) "
                    "VALUES (?, ?, ?, ?, ?, ?)",
                    conditions,
                )
        finally:
            db.close()
        _link_into_place(tmp, path, out)
    finally:
        tmp.unlink(missing_ok=True)
        tmp.with_name(f"{tmp.name}-journal").unlink(missing_ok=True)
    fsync_directory(path.parent)
    return path


def _store_exists(out: Path) -> ValueError:
    return ValueError(
        f"{out} already holds a run store ({STORE_FILE}): continue it with "
        f"--resume {out}, or choose another output directory"
    )


def _link_into_place(tmp: Path, path: Path, out: Path) -> None:
    """Give the complete store ``tmp`` its name ``path``, unless a store is there already
    (another process's): a hard link, which never replaces a file. Where the file system has
    no hard links, a rename after a last check."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise _store_exists(out) from None
    except OSError as e:
        if e.errno not in _NO_HARD_LINKS:
            raise
        if path.exists():
            raise _store_exists(out) from None
        os.replace(tmp, path)
