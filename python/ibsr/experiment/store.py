"""The run store: every finished unit of an experiment in ``runs.sqlite`` in its directory.

Every experiment command writes its units here as they finish, and builds its summaries,
tables, CSV files and figures from here only, so an interrupted and resumed experiment and an
uninterrupted one produce the same files by construction, and ``ibsr report DIR`` rebuilds
them without running anything. SQLite (stdlib ``sqlite3``) in WAL mode: the driver is the
only writer, and each finished chunk of units is committed in one transaction, so a crash
loses at most the units in flight; on Ctrl-C the runs an interrupted chunk had finished are
committed too (:mod:`ibsr.experiment.backends`), and only the runs in progress are lost.

Tables (docs/design.md §7.1):

``meta``
    ``key``/``value`` text: ``schema``, ``experiment`` (``reproduce``, ``sweep``...),
    ``name`` (the run name), ``config`` (canonical JSON of the resolved configuration) and
    ``config_hash`` (its SHA-256), written once when the store is created (with the
    tables and ``conditions``, all or nothing: :mod:`ibsr.experiment.store_file`).
``conditions``
    One row per condition in plan order: ``id``, ``key`` (canonical JSON of scene, task,
    learner and parameters), ``scene`` (as given), ``scene_label``, ``task``, ``learner``,
    ``params`` (canonical JSON).
``units``
    One row per finished run: ``condition``, ``run``, ``seed`` (decimal text: a u64),
    ``steps``, ``cpu_learner_s``, ``cpu_env_s``, ``cpu_total_s`` (CPU time of the run's
    thread), ``wall_learner_s``, ``wall_env_s``, ``wall_total_s`` (float64), ``episodes``
    (JSON of the per-episode lists ``reached_goal``, ``first_goal_step``, ``collisions``,
    ``path_length``, ``traps``, ``localisation_error``: Python's float repr, which
    round-trips float64 exactly),
    ``rewards`` (the run's per-step rewards, float64 little-endian, zlib), ``trajectory``
    (the last episode's positions, float64, zlib; NULL when not recorded) and, as provenance
    that is not part of the results, ``wall_s`` (the run's share of its chunk's wall time),
    ``worker`` (host and process that ran it) and ``session``.
``sessions``
    One row per command that ran units: start and end time, the command line, the backend
    and the versions and machine (:func:`ibsr.experiment.environment_info`).

Precision: what the summaries read is stored exactly. The mean-average-reward curve is not
stored: it is the running mean of the stored rewards, which :func:`decode_run` recomputes
with the same sequential sum as the core (``cumsum / (t + 1)``); :func:`encode_run` checks
that the recomputation equals the record bit for bit before anything is written. Only the
last episode's trajectory is kept (the trajectory figure draws it). Compressed, a run of
the default grid study takes about 5 KB (measured: 0.7 KB of rewards, 2 KB of trajectory),
so its 768 runs make a store of about 4 MB.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import sqlite3
import time
import zlib
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ibsr.experiment.records import RunArrays, stack_runs
from ibsr.experiment.scenes import scene_label
from ibsr.experiment.store_file import SCHEMA, STORE_FILE, create_store_file, transaction
from ibsr.experiment.units import ConditionSpec, canonical_json

__all__ = [
    "MEASURED_COLUMNS",
    "STORE_FILE",
    "ConfigMismatchError",
    "RunStore",
    "config_differences",
    "config_hash",
    "decode_run",
    "encode_run",
]

# The per-episode fields of a run record kept as JSON (traps and the localisation error only
# when recorded).
_EPISODE_FIELDS = (
    "reached_goal",
    "first_goal_step",
    "collisions",
    "path_length",
    "traps",
    "localisation_error",
)

#: The columns of ``units`` that measure an execution rather than hold results: CPU and
#: wall time, and where and in which session the unit ran. Two executions of the same study
#: differ in these only (:meth:`RunStore.results`).
MEASURED_COLUMNS = (
    *(f"{clock}_{part}_s" for clock in ("cpu", "wall") for part in ("learner", "env", "total")),
    "wall_s",
    "worker",
    "session",
)
#: The per-run time columns of ``units``, as the run records name them.
_TIME_COLUMNS = MEASURED_COLUMNS[:6]

_UNIT_COLUMNS = (
    "run",
    "seed",
    "steps",
    *_TIME_COLUMNS,
    "episodes",
    "rewards",
    "trajectory",
    "wall_s",
    "worker",
)


class ConfigMismatchError(ValueError):
    """``--resume`` of a store whose configuration differs from the one asked for now;
    ``keys`` are the differing keys (dotted paths)."""

    def __init__(self, path: Path, keys: Sequence[str]) -> None:
        shown = ", ".join(keys[:8]) + (f" and {len(keys) - 8} more" if len(keys) > 8 else "")
        super().__init__(
            f"cannot resume {path}: its configuration differs in {shown} (resume with the "
            "options the experiment was started with, or start a new one)"
        )
        self.keys = list(keys)


def config_hash(config: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of the configuration's canonical JSON."""
    return hashlib.sha256(canonical_json(config).encode()).hexdigest()


def _flatten(value: Any, prefix: str, out: dict[str, Any]) -> None:
    if isinstance(value, Mapping) and value:
        for k, v in value.items():
            _flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    else:
        out[prefix] = canonical_json(value)


def config_differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """The dotted keys whose values differ between two configurations, sorted.

    >>> config_differences({"a": 1, "b": {"c": 2, "d": 3}}, {"a": 1, "b": {"c": 5}})
    ['b.c', 'b.d']
    """
    a: dict[str, Any] = {}
    b: dict[str, Any] = {}
    _flatten(old, "", a)
    _flatten(new, "", b)
    return sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))


def _pack(array: NDArray[np.float64]) -> bytes:
    return zlib.compress(np.ascontiguousarray(array, dtype="<f8").tobytes(), 6)


def _unpack(blob: bytes, shape: tuple[int, ...]) -> NDArray[np.float64]:
    return np.frombuffer(zlib.decompress(blob), dtype="<f8").astype(np.float64).reshape(shape)


def _running_mean(rewards: NDArray[np.float64]) -> NDArray[np.float64]:
    """The running mean of reward from step 0 of each episode, summed left to right as the
    core does (``sum += r; sum / (t + 1)``): ``np.cumsum`` accumulates sequentially."""
    steps = np.arange(1, rewards.shape[-1] + 1, dtype=np.float64)
    out: NDArray[np.float64] = np.cumsum(rewards, axis=-1) / steps
    return out


def encode_run(run: int, record: Mapping[str, Any], wall_s: float = 0.0) -> dict[str, Any]:
    """The ``units`` row of run ``run`` from its ``ibsr._core.run_experiment`` record.

    Raises ``ValueError`` if the record's mean-average-reward curve is not exactly the
    running mean of its rewards (then the store could not rebuild it bit for bit).
    """
    rewards = np.asarray(record["rewards"], dtype=np.float64)
    if not np.array_equal(_running_mean(rewards), np.asarray(record["average_reward"])):
        raise ValueError(
            f"run {run}: average_reward is not the running mean of rewards; the run store "
            "cannot rebuild it exactly"
        )
    episodes = {
        name: np.asarray(record[name]).tolist() for name in _EPISODE_FIELDS if name in record
    }
    episodes["shape"] = list(rewards.shape)
    trajectory = record.get("trajectory")
    return {
        "run": run,
        "seed": str(int(record["seed"])),
        "steps": int(record["steps"]),
        **{c: float(record[c]) for c in _TIME_COLUMNS},
        "episodes": json.dumps(episodes, separators=(",", ":")),
        "rewards": _pack(rewards),
        "trajectory": None if trajectory is None else _pack(np.asarray(trajectory)[-1]),
        "wall_s": float(wall_s),
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def decode_run(row: sqlite3.Row | Mapping[str, Any]) -> dict[str, Any]:
    """A run record (the fields :func:`ibsr.experiment.stack_runs` reads) from its row; the
    trajectory, when stored, is the last episode's, shape (1, steps + 1, 2)."""
    episodes = json.loads(row["episodes"])
    shape = tuple(episodes.pop("shape"))
    rewards = _unpack(row["rewards"], shape)
    record: dict[str, Any] = {
        "rewards": rewards,
        "average_reward": _running_mean(rewards),
        **episodes,
        "seed": int(row["seed"]),
        "steps": row["steps"],
        **{c: row[c] for c in _TIME_COLUMNS},
        "trajectory": None,
    }
    if row["trajectory"] is not None:
        record["trajectory"] = _unpack(row["trajectory"], (1, shape[1] + 1, 2))
    return record


class RunStore:
    """An experiment's ``runs.sqlite``: open it with :meth:`create` or :meth:`open`."""

    def __init__(self, path: Path, db: sqlite3.Connection) -> None:
        self.path = path
        self._db = db
        self._session: int | None = None
        meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
        if meta.get("schema") != str(SCHEMA):
            raise ValueError(f"{path} is not a run store of this version of ibsr")
        #: The experiment's command (``reproduce``, ``sweep``...).
        self.experiment: str = meta["experiment"]
        #: The run name recorded when the store was created.
        self.name: str = meta["name"]
        #: The resolved configuration the store was created with.
        self.config: dict[str, Any] = json.loads(meta["config"])
        #: SHA-256 of :attr:`config` (:func:`config_hash`).
        self.config_hash: str = meta["config_hash"]

    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        # Autocommit mode: every transaction is an explicit BEGIN ... COMMIT below.
        db = sqlite3.connect(path, isolation_level=None)
        db.row_factory = sqlite3.Row
        db.execute("PRAGMA journal_mode=WAL")
        # FULL: a committed unit survives a power cut too, not only a killed process.
        db.execute("PRAGMA synchronous=FULL")
        db.execute("PRAGMA foreign_keys=ON")
        return db

    @classmethod
    def create(
        cls,
        out: Path,
        *,
        experiment: str,
        name: str,
        config: Mapping[str, Any],
        conditions: Sequence[ConditionSpec],
    ) -> RunStore:
        """A new store in directory ``out`` for these conditions (in plan order); an
        existing store there is an error (``--resume`` continues one). The store appears
        whole or not at all (:func:`ibsr.experiment.store_file.create_store_file`)."""
        meta = [
            ("schema", str(SCHEMA)),
            ("experiment", experiment),
            ("name", name),
            ("config", canonical_json(config)),
            ("config_hash", config_hash(config)),
        ]
        rows = [
            (
                c.key,
                c.scene,
                scene_label(c.scene),
                c.task,
                c.learner,
                canonical_json(dict(c.params)),
            )
            for c in conditions
        ]
        path = create_store_file(Path(out), meta, rows)
        return cls(path, cls._connect(path))

    @classmethod
    def open(cls, out: Path) -> RunStore:
        """The store in directory ``out``; ``FileNotFoundError`` naming it if there is none."""
        path = Path(out) / STORE_FILE
        if not path.is_file():
            raise FileNotFoundError(
                f"no run store in {out} (expected {path}); an experiment stopped before its "
                "store was made starts afresh there with --overwrite"
            )
        return cls(path, cls._connect(path))

    def check_config(self, config: Mapping[str, Any]) -> None:
        """Raise :class:`ConfigMismatchError` naming the keys where ``config`` differs from
        the stored configuration."""
        if config_hash(config) != self.config_hash:
            raise ConfigMismatchError(
                self.path.parent, config_differences(self.config, config) or ["config"]
            )

    def conditions(self) -> list[tuple[int, ConditionSpec]]:
        """The conditions in plan order, with their ids."""
        rows = self._db.execute(
            "SELECT id, scene, task, learner, params FROM conditions ORDER BY id"
        ).fetchall()
        return [
            (r["id"], ConditionSpec(r["scene"], r["task"], r["learner"], json.loads(r["params"])))
            for r in rows
        ]

    def done_runs(self, condition_id: int) -> set[int]:
        """The run indices of this condition already in the store."""
        rows = self._db.execute("SELECT run FROM units WHERE condition = ?", (condition_id,))
        return {r[0] for r in rows}

    def count_units(self) -> int:
        """How many units the store holds."""
        return int(self._db.execute("SELECT COUNT(*) FROM units").fetchone()[0])

    def begin_session(self, *, command: str, backend: str, environment: Mapping[str, Any]) -> None:
        """Record the start of a command that will add units (they are tagged with it)."""
        with transaction(self._db):
            cur = self._db.execute(
                "INSERT INTO sessions (started, command, backend, environment) VALUES (?,?,?,?)",
                (time.time(), command, backend, json.dumps(dict(environment))),
            )
        self._session = cur.lastrowid

    def end_session(self) -> None:
        """Record the end of the current session."""
        if self._session is None:
            return
        with transaction(self._db):
            self._db.execute(
                "UPDATE sessions SET finished = ? WHERE id = ?", (time.time(), self._session)
            )
        self._session = None

    def commit(self, condition_id: int, rows: Iterable[Mapping[str, Any]]) -> None:
        """Add the rows of finished units of a condition, all in one transaction."""
        values = [(condition_id, *(row[c] for c in _UNIT_COLUMNS), self._session) for row in rows]
        placeholders = ", ".join("?" * (len(_UNIT_COLUMNS) + 2))
        with transaction(self._db):
            self._db.executemany(
                f"INSERT INTO units (condition, {', '.join(_UNIT_COLUMNS)}, session) "
                f"VALUES ({placeholders})",
                values,
            )
            if self._session is not None:
                self._db.execute(
                    "UPDATE sessions SET units = units + ? WHERE id = ?",
                    (len(values), self._session),
                )

    def unit_rows(self, condition_id: int) -> list[sqlite3.Row]:
        """The stored rows of a condition, in run order."""
        return self._db.execute(
            "SELECT * FROM units WHERE condition = ? ORDER BY run", (condition_id,)
        ).fetchall()

    def results(self) -> list[tuple[Any, ...]]:
        """Every unit as a tuple (its condition's key, then every column of ``units`` but
        :data:`MEASURED_COLUMNS` and the condition id), sorted by condition key and run:
        two stores of the same study, run on any backends, give equal lists."""
        columns = [
            r[1]
            for r in self._db.execute("PRAGMA table_info(units)")
            if r[1] not in (*MEASURED_COLUMNS, "condition")
        ]
        rows = self._db.execute(
            f"SELECT c.key, {', '.join('u.' + c for c in columns)} FROM units u "
            "JOIN conditions c ON c.id = u.condition ORDER BY c.key, u.run"
        )
        return [tuple(r) for r in rows]

    def load_arrays(self, condition_id: int, n_runs: int) -> tuple[RunArrays, float]:
        """The condition's runs 0..n_runs as :class:`RunArrays` and the sum of their wall
        times; ``ValueError`` naming the missing runs if the condition is not complete."""
        rows = self.unit_rows(condition_id)
        missing = sorted(set(range(n_runs)) - {r["run"] for r in rows})
        if missing:
            raise ValueError(
                f"{self.path.parent}: condition {condition_id} lacks runs {missing[:10]}"
                f"{'...' if len(missing) > 10 else ''}; finish it with --resume"
            )
        arrays = stack_runs([decode_run(r) for r in rows])
        return arrays, float(sum(r["wall_s"] for r in rows))

    def environment(self) -> dict[str, Any]:
        """The versions and machine of the first session (``{}`` before any)."""
        row = self._db.execute("SELECT environment FROM sessions ORDER BY id LIMIT 1").fetchone()
        return dict(json.loads(row[0])) if row else {}

    def close(self) -> None:
        """End the session (if one is open) and close the database."""
        self.end_session()
        self._db.close()

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
