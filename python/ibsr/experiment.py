"""The experiment protocol: many seeded runs per (scene, learner), their metrics and files.

One *cell* of an experiment is one scene x task x learner x parameter setting, run
``n_runs`` times with independent seeds. The runs themselves execute in Rust, in parallel,
with the GIL released (``ibsr._core.run_experiment``); this module turns their records into
the metrics of the paper's Table 1 with 95 % bootstrap confidence intervals over runs, and
writes the files of ``ibsr reproduce`` / ``ibsr sweep``.

Metric definitions (per run first, then mean and 95 % percentile-bootstrap CI over runs):

``mean_average_reward``
    The paper's "average reward" is the running mean of the reward from step 0 of an
    episode. Its final value is the episode's mean reward per step. A run's figure is the
    mean of that final value over the run's episodes (all episodes have equal length, so it
    is also the run's mean reward per step). ``per_episode`` keeps it episode by episode.
``success_rate``
    The fraction of the run's episodes in which the goal was reached.
``first_goal_step``
    The step (0-based, within the episode) at which the goal was first reached, averaged
    over the episodes that reached it; runs that never reached it are left out, and ``n``
    says how many runs were used (``null`` when none reached it).
``collisions``, ``path_length``, ``traps``
    Per-episode means of the run's collision steps, distance driven (m) and detected
    "stay/argmax trap" events (when the run records carry them).
``cpu_time_per_step_s``
    CPU time measured in Rust around the learner and the simulator, divided by the number
    of steps actually simulated (``learner``, ``simulator``, ``total``).

Seeds: every cell of one experiment gets the same base seed, and run ``i`` of a cell derives
its own seed from (base seed, i) in Rust, so the learners of a scene are compared on paired
runs and ``--seed S`` reproduces every run bit for bit.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import json
import math
import os
import platform
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ibsr import stats

__all__ = [
    "CURVE_RESAMPLES",
    "PAPER_LEARNERS",
    "PAPER_SCENES",
    "SWEEP_METRICS",
    "CellResult",
    "ProgressBar",
    "ReproduceResult",
    "RunArrays",
    "SweepResult",
    "best_run",
    "curve_bands",
    "environment_info",
    "episodes_rows",
    "learner_config",
    "load_scene",
    "markdown_table",
    "parameter_grid",
    "parse_param_spec",
    "parse_task_params",
    "parse_value",
    "per_run_metrics",
    "reproduce",
    "run_cell",
    "scene_geometry",
    "scene_label",
    "stack_runs",
    "summarize_cell",
    "sweep",
    "task_config",
    "write_csv",
    "write_curves_csv",
    "write_json",
]

#: The scenes of the paper's §V, in the order of its figures.
PAPER_SCENES = ("maze4x4", "scatter6x6")
#: The learners of the paper's comparison.
PAPER_LEARNERS = ("q-sr", "tosl-qbiassr", "tosl-ibsr")

#: Bootstrap resamples of the pointwise curve bands (the scalar CIs use ``--bootstrap``):
#: enough for a smooth band, and it keeps the bands of 130 000 points to about a second.
CURVE_RESAMPLES = 500

# The per-episode quantities every run record carries (name in the record -> dtype).
_EPISODE_FIELDS = ("reached_goal", "first_goal_step", "collisions", "path_length")


@dataclass(frozen=True)
class RunArrays:
    """The records of a cell's runs stacked into arrays, one leading axis entry per run."""

    rewards: NDArray[np.float64]  # (runs, episodes, steps)
    average_reward: NDArray[np.float64]  # (runs, episodes, steps)
    reached_goal: NDArray[np.bool_]  # (runs, episodes)
    first_goal_step: NDArray[np.float64]  # (runs, episodes), NaN = never reached
    collisions: NDArray[np.float64]  # (runs, episodes)
    path_length: NDArray[np.float64]  # (runs, episodes)
    traps: NDArray[np.float64] | None  # (runs, episodes) when recorded
    trajectory: NDArray[np.float64] | None  # (runs, episodes, steps + 1, 2) when recorded
    cpu_learner_s: NDArray[np.float64]  # (runs,)
    cpu_env_s: NDArray[np.float64]  # (runs,)
    cpu_total_s: NDArray[np.float64]  # (runs,)
    steps: NDArray[np.float64]  # (runs,) steps simulated per run
    seeds: tuple[int, ...] = ()  # the seed each run was trained with, when recorded

    @property
    def n_runs(self) -> int:
        """Number of runs."""
        return int(self.rewards.shape[0])

    @property
    def n_episodes(self) -> int:
        """Episodes per run."""
        return int(self.rewards.shape[1])

    @property
    def steps_per_episode(self) -> int:
        """Steps per episode."""
        return int(self.rewards.shape[2])


def stack_runs(records: Sequence[Mapping[str, Any]]) -> RunArrays:
    """Stack the run dicts of ``run_experiment`` into :class:`RunArrays`.

    Raises ``ValueError`` naming the field when a record lacks one or the shapes of the runs
    disagree, so a changed record layout fails loudly here rather than in a figure.
    """
    if not records:
        raise ValueError("no run records to stack")

    def take(name: str, dtype: Any) -> NDArray[Any]:
        try:
            return np.stack([np.asarray(r[name], dtype=dtype) for r in records])
        except KeyError:
            raise ValueError(f"run record has no field {name!r}") from None
        except ValueError as e:
            raise ValueError(f"run records disagree in the shape of {name!r}: {e}") from None

    rewards = take("rewards", np.float64)
    if rewards.ndim != 3:
        raise ValueError(f"'rewards' must be (episodes, steps) per run, got {rewards.shape[1:]}")
    average = take("average_reward", np.float64)
    if average.shape != rewards.shape:
        raise ValueError("'average_reward' and 'rewards' differ in shape")
    first = take("first_goal_step", np.float64)
    first[first < 0] = np.nan
    traps = take("traps", np.float64) if all("traps" in r for r in records) else None
    trajectory = None
    if all(r.get("trajectory") is not None for r in records):
        trajectory = take("trajectory", np.float64)
    return RunArrays(
        rewards=rewards,
        average_reward=average,
        reached_goal=take("reached_goal", np.bool_),
        first_goal_step=first,
        collisions=take("collisions", np.float64),
        path_length=take("path_length", np.float64),
        traps=traps,
        trajectory=trajectory,
        cpu_learner_s=take("cpu_learner_s", np.float64),
        cpu_env_s=take("cpu_env_s", np.float64),
        cpu_total_s=take("cpu_total_s", np.float64),
        steps=take("steps", np.float64),
        seeds=tuple(int(r["seed"]) for r in records) if all("seed" in r for r in records) else (),
    )


def per_run_metrics(arrays: RunArrays) -> dict[str, NDArray[np.float64]]:
    """Each metric's per-run value (shape (runs,)), as defined in the module docstring."""
    final = arrays.average_reward[:, :, -1]
    reached_any = np.isfinite(arrays.first_goal_step).any(axis=1)
    first = np.full(arrays.n_runs, np.nan)
    if reached_any.any():
        first[reached_any] = np.nanmean(arrays.first_goal_step[reached_any], axis=1)
    steps = np.maximum(arrays.steps, 1.0)
    out = {
        "mean_average_reward": final.mean(axis=1),
        "final_episode_average_reward": final[:, -1],
        "success_rate": arrays.reached_goal.mean(axis=1, dtype=np.float64),
        "first_goal_step": first,
        "collisions": arrays.collisions.mean(axis=1),
        "path_length": arrays.path_length.mean(axis=1),
        "cpu_learner": arrays.cpu_learner_s / steps,
        "cpu_simulator": arrays.cpu_env_s / steps,
        "cpu_total": arrays.cpu_total_s / steps,
    }
    if arrays.traps is not None:
        out["traps"] = arrays.traps.mean(axis=1)
    return out


def summarize_cell(
    arrays: RunArrays, *, seed: int = 0, n_resamples: int = stats.DEFAULT_RESAMPLES
) -> dict[str, Any]:
    """The JSON summary of one cell: every metric's mean and 95 % CI over runs.

    The bootstrap of each metric uses ``seed`` plus a fixed per-metric offset, so adding a
    metric never changes the intervals of the others.
    """
    runs = per_run_metrics(arrays)

    def summ(values: NDArray[np.float64], offset: int) -> dict[str, Any]:
        return stats.summarize(values, seed=seed + offset, n_resamples=n_resamples)

    out: dict[str, Any] = {
        "n_runs": arrays.n_runs,
        "episodes": arrays.n_episodes,
        "steps_per_episode": arrays.steps_per_episode,
        "mean_average_reward": summ(runs["mean_average_reward"], 1),
        "final_episode_average_reward": summ(runs["final_episode_average_reward"], 2),
        "success_rate": summ(runs["success_rate"], 3),
        "first_goal_step": summ(runs["first_goal_step"], 4),
        "collisions": summ(runs["collisions"], 5),
        "path_length": summ(runs["path_length"], 6),
        "cpu_time_per_step_s": {
            "learner": summ(runs["cpu_learner"], 7),
            "simulator": summ(runs["cpu_simulator"], 8),
            "total": summ(runs["cpu_total"], 9),
        },
        "runs_reaching_goal": int(np.isfinite(arrays.first_goal_step).any(axis=1).sum()),
        "run_seeds": list(arrays.seeds),
    }
    if "traps" in runs:
        out["traps"] = summ(runs["traps"], 10)
        out["trap_events_total"] = int(np.asarray(arrays.traps).sum())
    # Episode by episode: how a learner improves, or gets worse (DESIGN.md §6.1).
    final = arrays.average_reward[:, :, -1]
    per_episode: dict[str, list[dict[str, Any]]] = {
        "final_average_reward": [],
        "success_rate": [],
        "first_goal_step": [],
        "collisions": [],
    }
    for e in range(arrays.n_episodes):
        base = 100 + 10 * e
        per_episode["final_average_reward"].append(summ(final[:, e], base))
        per_episode["success_rate"].append(
            summ(arrays.reached_goal[:, e].astype(np.float64), base + 1)
        )
        per_episode["first_goal_step"].append(summ(arrays.first_goal_step[:, e], base + 2))
        per_episode["collisions"].append(summ(arrays.collisions[:, e], base + 3))
    out["per_episode"] = per_episode
    return out


def curve_bands(
    arrays: RunArrays, *, seed: int = 0, n_resamples: int = 1000
) -> dict[str, NDArray[np.float64]]:
    """Mean-average-reward curve over runs with its pointwise 95 % band, (episodes, steps)."""
    lo, hi = stats.bootstrap_curve_ci(arrays.average_reward, n_resamples=n_resamples, seed=seed)
    return {
        "mean_average_reward": arrays.average_reward.mean(axis=0),
        "ci95_lo": lo,
        "ci95_hi": hi,
        "mean_reward": arrays.rewards.mean(axis=0),
    }


def best_run(arrays: RunArrays) -> int:
    """Index of the run with the highest mean-average reward (first one on ties)."""
    return int(np.argmax(per_run_metrics(arrays)["mean_average_reward"]))


def episodes_rows(arrays: RunArrays, labels: Mapping[str, Any]) -> Iterable[dict[str, Any]]:
    """Tidy rows, one per run x episode, each starting with ``labels`` (scene, learner...)."""
    final = arrays.average_reward[:, :, -1]
    for r in range(arrays.n_runs):
        for e in range(arrays.n_episodes):
            fg = arrays.first_goal_step[r, e]
            row = dict(labels)
            row.update(
                run=r,
                seed=arrays.seeds[r] if arrays.seeds else "",
                episode=e,
                final_average_reward=float(final[r, e]),
                reached_goal=bool(arrays.reached_goal[r, e]),
                first_goal_step=int(fg) if math.isfinite(fg) else -1,
                collisions=int(arrays.collisions[r, e]),
                path_length=float(arrays.path_length[r, e]),
            )
            if arrays.traps is not None:
                row["traps"] = int(arrays.traps[r, e])
            yield row


@dataclass
class CellResult:
    """One cell of an experiment: what was run and what came out."""

    scene: str
    task: str
    learner: str
    params: dict[str, Any]
    seed: int
    arrays: RunArrays
    wall_time_s: float
    summary: dict[str, Any] = field(default_factory=dict)


def run_cell(
    scene: str,
    task: str,
    learner: str,
    params: Mapping[str, Any] | None = None,
    *,
    n_runs: int,
    seed: int,
    episodes: int = 6,
    steps: int = 3600,
    goal_mode: str = "latch",
    task_params: Mapping[str, Any] | None = None,
    threads: int | None = None,
    record_trajectory: bool = True,
    progress: Callable[[int], None] | None = None,
    n_resamples: int = stats.DEFAULT_RESAMPLES,
) -> CellResult:
    """Run one cell (``n_runs`` seeded runs, in parallel in Rust) and summarise it."""
    from ibsr import _core

    t0 = time.perf_counter()
    records = _core.run_experiment(
        scene,
        task,
        learner,
        dict(params) if params else None,
        n_runs=n_runs,
        seed=seed,
        episodes=episodes,
        steps=steps,
        goal_mode=goal_mode,
        task_params=dict(task_params) if task_params else None,
        threads=threads,
        record_trajectory=record_trajectory,
        progress=progress,
    )
    wall = time.perf_counter() - t0
    arrays = stack_runs(records)
    cell = CellResult(
        scene=scene_label(scene),
        task=task,
        learner=learner,
        params=dict(params or {}),
        seed=seed,
        arrays=arrays,
        wall_time_s=wall,
    )
    cell.summary = summarize_cell(arrays, seed=seed, n_resamples=n_resamples)
    return cell


# ----------------------------------------------------------------------------- output files


def _fmt_ci(s: Mapping[str, Any], scale: float = 1.0, digits: int = 3) -> str:
    if s.get("mean") is None:
        return "—"
    m = s["mean"] * scale
    lo, hi = (v * scale for v in s["ci95"])
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def markdown_table(cells: Sequence[CellResult]) -> str:
    """A Markdown table like the paper's Table 1, one row per scene x learner."""
    has_traps = any("traps" in c.summary for c in cells)
    head = [
        "scene",
        "learner",
        "runs",
        "mean-average reward [95% CI]",
        "success rate [95% CI]",
        "first goal step [95% CI]",
        "collisions / episode",
        "CPU µs/step learner",
        "CPU µs/step sim",
        "CPU µs/step total",
    ]
    if has_traps:
        head.append("traps / episode")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in cells:
        s = c.summary
        cpu = s["cpu_time_per_step_s"]
        fg = s["first_goal_step"]
        first = _fmt_ci(fg, digits=0)
        if fg.get("mean") is not None and fg["n"] < s["n_runs"]:
            first += f" ({fg['n']}/{s['n_runs']} runs)"
        row = [
            c.scene,
            c.learner,
            str(s["n_runs"]),
            _fmt_ci(s["mean_average_reward"]),
            _fmt_ci(s["success_rate"], digits=2),
            first,
            _fmt_ci(s["collisions"], digits=1),
            _fmt_ci(cpu["learner"], 1e6, 2),
            _fmt_ci(cpu["simulator"], 1e6, 1),
            _fmt_ci(cpu["total"], 1e6, 1),
        ]
        if has_traps:
            row.append(_fmt_ci(s["traps"], digits=1) if "traps" in s else "—")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def environment_info() -> dict[str, Any]:
    """Versions of everything that decides the numbers, for the reproducibility record."""
    import matplotlib

    import ibsr

    return {
        "ibsr": ibsr.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "matplotlib": matplotlib.__version__,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]),
    }


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _finite_or_none(o: Any) -> Any:
    """JSON has no NaN/inf: write them as null instead of the invalid tokens NaN/Infinity."""
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _finite_or_none(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_finite_or_none(v) for v in o]
    return o


def write_json(path: Path, data: Any) -> Path:
    """Write ``data`` as indented, strictly valid JSON (non-finite numbers become null)."""
    text = json.dumps(
        _finite_or_none(json.loads(json.dumps(data, default=_json_default))),
        indent=2,
        allow_nan=False,
    )
    _atomic_write_text(path, text + "\n")
    return path


def write_csv(path: Path, rows: Iterable[Mapping[str, Any]], fieldnames: Sequence[str]) -> Path:
    """Write tidy rows as CSV with the given column order."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(fieldnames), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow(row)
    _atomic_write_text(path, buf.getvalue())
    return path


def write_curves_csv(path: Path, cells: Sequence[CellResult], bands: Sequence[Mapping]) -> Path:
    """The mean/CI curves, tidy: one row per scene x learner x episode x step.

    Columns: scene, learner, episode, step, mean_reward, mean_average_reward, ci95_lo,
    ci95_hi (means over runs; the band is the pointwise 95 % bootstrap CI over runs). The
    per-run values behind them are in ``episodes.csv`` (per episode) and can be regenerated
    from ``--seed``.
    """
    buf = io.StringIO()
    buf.write("scene,learner,episode,step,mean_reward,mean_average_reward,ci95_lo,ci95_hi\n")
    for cell, band in zip(cells, bands, strict=True):
        e_n, s_n = band["mean_average_reward"].shape
        ep = np.repeat(np.arange(e_n), s_n)
        st = np.tile(np.arange(s_n), e_n)
        cols = [band[k].ravel() for k in ("mean_reward", "mean_average_reward")]
        cols += [band["ci95_lo"].ravel(), band["ci95_hi"].ravel()]
        prefix = f"{cell.scene},{cell.learner},"
        body = np.column_stack([ep, st, *cols])
        for row in body:
            values = ",".join(f"{v:.6g}" for v in row[2:])
            buf.write(f"{prefix}{int(row[0])},{int(row[1])},{values}\n")
    _atomic_write_text(path, buf.getvalue())
    return path


def _atomic_write_text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


class ProgressBar:
    """A small text progress bar on stderr (no dependency).

    On a terminal it redraws one line in place; otherwise (a log file, CI) it prints a line
    at every tenth of the work so logs stay short.

    The Rust worker threads report finished runs through :meth:`callback`, which is a
    bound ``list.append``: a C function that runs no Python bytecode, so it can never give
    the GIL away half-way. That matters because the native side holds a lock while it calls
    the progress callback; a Python-level callback can be pre-empted there (CPython switches
    threads every 5 ms) and let another worker take the GIL and wait on that lock, a
    deadlock. Drawing happens on the calling thread (``draw``) and, while the bar is used as
    a context manager, on a small ticker thread.
    """

    def __init__(
        self,
        total: int,
        label: str = "runs",
        stream: Any = None,
        width: int = 30,
        interval_s: float = 0.25,
    ):
        self.total = max(1, int(total))
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.interval_s = interval_s
        self._counted = 0
        self._reported: list[int] = []
        self.note = ""
        self.t0 = time.perf_counter()
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_tenth = -1
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None

    @property
    def done(self) -> int:
        """Units of work finished so far (capped at the total)."""
        return min(self.total, self._counted + len(self._reported))

    def advance(self, n: int = 1) -> None:
        """Count ``n`` more finished units of work (no output until the next draw)."""
        self._counted += n

    def callback(self) -> Callable[[int], None]:
        """A progress callback for ``run_experiment``: each call counts one finished run."""
        return self._reported.append

    def __enter__(self) -> ProgressBar:
        self._ticker = threading.Thread(target=self._tick, name="ibsr-progress", daemon=True)
        self._ticker.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join()
        self.draw()
        if self._tty:
            self.stream.write("\n")
            self.stream.flush()

    def _tick(self) -> None:
        while not self._stop.wait(self.interval_s):
            self.draw()

    def draw(self) -> None:
        """Draw the bar now (only when it changed)."""
        done = self.done
        frac = done / self.total
        elapsed = time.perf_counter() - self.t0
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        filled = round(frac * self.width)
        bar = "#" * filled + "." * (self.width - filled)
        eta_s = f"eta {eta:4.0f}s" if math.isfinite(eta) and done < self.total else ""
        text = f"[{bar}] {done}/{self.total} {self.label} {elapsed:4.0f}s {eta_s} {self.note}"
        if self._tty:
            self.stream.write("\r" + text.ljust(110)[:110])
        else:
            tenth = int(frac * 10)
            if tenth == self._last_tenth:
                return
            self._last_tenth = tenth
            self.stream.write(text.rstrip() + "\n")
        self.stream.flush()


# --------------------------------------------------------------------------- orchestration

# What `--quick` changes, when the user left the option at its default.
_QUICK = {"runs": 2, "episodes": 2, "steps": 300}


def _resolve_quick(args: Any) -> Any:
    """Apply ``--quick`` to the options the user did not set explicitly, and fill in the
    per-task default number of runs (``ibsr.cli.DEFAULT_RUNS``) when ``runs`` is None."""
    from ibsr.cli import DEFAULT_RUNS

    if getattr(args, "quick", False):
        defaults = {f.name: f.default for f in dataclasses.fields(type(args))}
        changes = {k: v for k, v in _QUICK.items() if getattr(args, k) == defaults.get(k)}
        args = dataclasses.replace(args, **changes)
    if args.runs is None:
        args = dataclasses.replace(args, runs=DEFAULT_RUNS.get(args.task, 8))
    return args


def _validate_common(args: Any) -> None:
    for name in ("runs", "episodes", "steps", "bootstrap"):
        value = getattr(args, name)
        if value < 1:
            raise ValueError(f"--{name} must be at least 1, got {value}")
    if args.threads is not None and args.threads < 1:
        raise ValueError(f"--threads must be at least 1, got {args.threads}")
    if not args.scenes:
        raise ValueError("--scenes needs at least one scene")


def _check_scenes(scenes: Sequence[str]) -> None:
    """Every scene loads, and no two share a label (a builtin name or a file's stem)."""
    labels: dict[str, str] = {}
    for scene in scenes:
        load_scene(scene)
        label = scene_label(scene)
        if label in labels:
            raise ValueError(
                f"scenes {labels[label]!r} and {scene!r} would both be called {label!r} in the "
                "results; rename one of the files"
            )
        labels[label] = scene


def _out_dir(args: Any) -> tuple[str, Path]:
    from ibsr.cli import default_out, run_name

    name = run_name(args.task, args.exp_name, args.seed)
    out = Path(args.out) if args.out else default_out(name)
    out.mkdir(parents=True, exist_ok=True)
    return name, out


@dataclass
class ReproduceResult:
    """What :func:`reproduce` produced: the cells and the files written."""

    name: str
    out: Path
    cells: list[CellResult]
    files: list[Path]
    table: str
    summary: dict[str, Any]


def reproduce(args: Any, *, stream: Any = None) -> ReproduceResult:
    """Run the paper's comparison described by ``args`` (an ``ibsr.cli.ReproduceArgs``).

    Writes into the output directory:

    - ``summary.json``: ``results[scene][learner]`` with every metric as
      ``{"mean", "ci95", "n"}`` (see the module docstring), per-episode summaries, and the
      full configuration (arguments, seeds, versions, learner and task parameters);
    - ``curves.csv``: the mean-average-reward curves, tidy (:func:`write_curves_csv`);
    - ``episodes.csv``: one row per scene x learner x run x episode;
    - ``table.md``: the paper's Table 1 with CIs;
    - ``fig_mean_average_reward_<scene>.png``, ``fig_episodes_<scene>_<learner>.png``,
      ``fig_episode_summary_<scene>.png``, ``fig_trajectory_<scene>.png``.

    The table is printed on ``stream`` (stdout by default), progress on stderr.
    """
    from ibsr import plots

    stream = stream if stream is not None else sys.stdout
    args = _resolve_quick(args)
    _validate_common(args)
    if not args.learners:
        raise ValueError("--learners needs at least one learner")
    # Fail on a typo in a second, before any run: resolving checks names and files.
    learner_configs = {lr: learner_config(lr) for lr in args.learners}
    task_params = parse_task_params(args.task_param)
    resolved_task = task_config(args.task, task_params)
    _check_scenes(args.scenes)
    name, out = _out_dir(args)

    # ---- seeding --------------------------------------------------------------------------
    # One base seed decides everything: run i of every cell uses the seed derived from
    # (args.seed, i) inside Rust (xoshiro256++), and the bootstrap intervals use NumPy's
    # PCG64 seeded from args.seed, so the whole output is a function of --seed.
    seed = int(args.seed)
    # ----------------------------------------------------------------------------------------

    cells_spec = [(scene, learner) for scene in args.scenes for learner in args.learners]
    bar = ProgressBar(len(cells_spec) * args.runs, label="runs")
    t0 = time.perf_counter()
    cells: list[CellResult] = []
    with bar:
        for scene, learner in cells_spec:
            bar.note = f"{Path(scene).stem} / {learner}"
            cells.append(
                run_cell(
                    scene,
                    args.task,
                    learner,
                    None,
                    n_runs=args.runs,
                    seed=seed,
                    episodes=args.episodes,
                    steps=args.steps,
                    goal_mode=args.goal_mode,
                    task_params=task_params,
                    threads=args.threads,
                    record_trajectory=not args.no_trajectory,
                    progress=bar.callback(),
                    n_resamples=args.bootstrap,
                )
            )
    run_wall = time.perf_counter() - t0

    files: list[Path] = []
    bands = [
        curve_bands(c.arrays, seed=seed, n_resamples=min(args.bootstrap, CURVE_RESAMPLES))
        for c in cells
    ]
    files.append(write_curves_csv(out / "curves.csv", cells, bands))
    episode_rows = [
        row
        for c in cells
        for row in episodes_rows(c.arrays, {"scene": c.scene, "learner": c.learner})
    ]
    files.append(write_csv(out / "episodes.csv", episode_rows, _episode_fields(cells)))
    table = markdown_table(cells)
    files.append(out / "table.md")
    _atomic_write_text(out / "table.md", table)

    results: dict[str, dict[str, Any]] = {}
    for c in cells:
        results.setdefault(c.scene, {})[c.learner] = {**c.summary, "wall_time_s": c.wall_time_s}
    summary: dict[str, Any] = {
        "name": name,
        "results": results,
        "config": {
            "arguments": dataclasses.asdict(args),
            "seed": seed,
            "run_seeds": "run i of every cell: derived in Rust from (seed, i)",
            "learners": learner_configs,
            "task": args.task,
            "task_params": task_params,
            "task_config": resolved_task,
            "metric_definitions": "see ibsr.experiment module documentation",
        },
        "environment": environment_info(),
        "wall_time_s": {"runs": run_wall, "total": time.perf_counter() - t0},
    }
    if not args.no_figures:
        files += _reproduce_figures(out, args, cells, bands, plots)
    summary["wall_time_s"]["total"] = time.perf_counter() - t0
    files.insert(0, write_json(out / "summary.json", summary))

    print(table, file=stream, end="")
    traps = [c for c in cells if "trap_events_total" in c.summary]
    if traps:
        hits = [c for c in traps if c.summary["trap_events_total"] > 0]
        listing = ", ".join(f"{c.scene}/{c.learner} {c.summary['trap_events_total']}" for c in hits)
        print(f"stay/argmax traps detected: {listing or 'none'}", file=stream)
    print(
        f"{len(cells) * args.runs} runs in {run_wall:.1f} s; results in {out}",
        file=stream,
    )
    return ReproduceResult(name, out, cells, files, table, summary)


def _episode_fields(cells: Sequence[CellResult]) -> list[str]:
    fields = [
        "scene",
        "learner",
        "run",
        "seed",
        "episode",
        "final_average_reward",
        "reached_goal",
        "first_goal_step",
        "collisions",
        "path_length",
    ]
    if all(c.arrays.traps is not None for c in cells):
        fields.append("traps")
    return fields


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in Path(text).stem)


def _reproduce_figures(
    out: Path, args: Any, cells: Sequence[CellResult], bands: Sequence[Mapping], plots: Any
) -> list[Path]:
    files: list[Path] = []
    task = args.task
    for spec in args.scenes:
        scene = scene_label(spec)
        members = [(c, b) for c, b in zip(cells, bands, strict=True) if c.scene == scene]
        s = _slug(scene)
        files.append(
            plots.plot_mean_average_reward(
                {
                    c.learner: plots.Band(b["mean_average_reward"], b["ci95_lo"], b["ci95_hi"])
                    for c, b in members
                },
                out / f"fig_mean_average_reward_{s}.png",
                title=f"{scene} ({task} task): mean-average reward, 95% CI over {args.runs} runs",
                steps_per_episode=args.steps,
            )
        )
        for c, b in members:
            files.append(
                plots.plot_episode_curves(
                    plots.Band(b["mean_average_reward"], b["ci95_lo"], b["ci95_hi"]),
                    out / f"fig_episodes_{s}_{_slug(c.learner)}.png",
                    title=f"{scene}, {c.learner}: mean-average reward per episode",
                )
            )
        files.append(
            plots.plot_episode_summary(
                {c.learner: c.summary["per_episode"] for c, _ in members},
                out / f"fig_episode_summary_{s}.png",
                title=f"{scene}: episode by episode (mean, 95% CI over {args.runs} runs)",
            )
        )
        trajectories = {}
        for c, _ in members:
            if c.arrays.trajectory is not None:
                trajectories[c.learner] = c.arrays.trajectory[best_run(c.arrays), -1]
        if trajectories:
            files.append(
                plots.plot_trajectories(
                    scene_geometry(spec, task),
                    trajectories,
                    out / f"fig_trajectory_{s}.png",
                    title=f"{scene}: last episode of each learner's best run",
                )
            )
    return files


# ----------------------------------------------------------------------------------- sweep

#: Metrics of a sweep's table, in column order.
SWEEP_METRICS = (
    "mean_average_reward",
    "final_episode_average_reward",
    "success_rate",
    "first_goal_step",
    "collisions",
    "path_length",
    "traps",
)


def parse_value(text: str) -> Any:
    """A parameter value from the command line: JSON if it parses (1, 0.5, true), else text.

    >>> [parse_value(v) for v in ("5", "0.9", "true", "subtract")]
    [5, 0.9, True, 'subtract']
    """
    text = text.strip()
    if not text:
        raise ValueError("empty parameter value")
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        return text
    if isinstance(value, dict | list):
        raise ValueError(f"parameter values must be scalars, got {text!r}")
    return value


def parse_param_spec(spec: str) -> tuple[str, list[Any]]:
    """``"name=v1,v2"`` → ``("name", [v1, v2])``; a clear error for anything else."""
    name, sep, values = spec.partition("=")
    name = name.strip()
    if not sep or not name or not values.strip():
        raise ValueError(f"bad parameter {spec!r}: expected NAME=V1,V2,...")
    parsed = [parse_value(v) for v in values.split(",")]
    if len({json.dumps(v) for v in parsed}) != len(parsed):
        raise ValueError(f"parameter {name!r} lists a value twice: {values!r}")
    return name, parsed


def parameter_grid(specs: Sequence[str], fixed: Sequence[str] = ()) -> list[dict[str, Any]]:
    """Every combination of the swept values (first parameter slowest), plus fixed ones."""
    swept = [parse_param_spec(s) for s in specs]
    names = [n for n, _ in swept]
    if len(set(names)) != len(names):
        raise ValueError(f"a parameter is swept twice: {names}")
    base: dict[str, Any] = {}
    for s in fixed:
        n, values = parse_param_spec(s)
        if len(values) != 1:
            raise ValueError(f"--set {s!r} must give exactly one value")
        if n in names:
            raise ValueError(f"parameter {n!r} is both swept and fixed")
        base[n] = values[0]
    combos = [
        dict(base, **dict(zip(names, vs, strict=True)))
        for vs in itertools.product(*(v for _, v in swept))
    ]
    return combos or [base]


@dataclass
class SweepResult:
    """What :func:`sweep` produced."""

    name: str
    out: Path
    rows: list[dict[str, Any]]
    files: list[Path]


def sweep(args: Any, *, stream: Any = None) -> SweepResult:
    """Run ``args.learner`` over the parameter grid x scenes (``ibsr.cli.SweepArgs``).

    Writes ``sweep.csv`` (one row per scene x combination: the parameters, then every
    metric's mean and 95 % CI bounds), ``sweep.json`` (the same with the configuration),
    ``sweep_episodes.csv`` (one row per combination x run x episode) and, per swept
    parameter, ``sensitivity_<param>.png``.
    """
    from ibsr import plots

    stream = stream if stream is not None else sys.stdout
    args = _resolve_quick(args)
    _validate_common(args)
    swept_names = [parse_param_spec(s)[0] for s in args.param]
    combos = parameter_grid(args.param, args.set)
    # Validate every combination before the first run, so a typo fails in a second, not
    # after an hour: building the learner's configuration checks names and values in Rust.
    for combo in combos:
        learner_config(args.learner, combo, strict=True)
    task_params = parse_task_params(args.task_param)
    resolved_task = task_config(args.task, task_params)
    _check_scenes(args.scenes)
    name, out = _out_dir(args)

    # ---- seeding: as in reproduce(), every combination shares the base seed (paired runs).
    seed = int(args.seed)

    bar = ProgressBar(len(combos) * len(args.scenes) * args.runs, label="runs")
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    episode_rows: list[dict[str, Any]] = []
    with bar:
        for scene in args.scenes:
            for combo in combos:
                bar.note = f"{Path(scene).stem} " + " ".join(f"{k}={v}" for k, v in combo.items())
                cell = run_cell(
                    scene,
                    args.task,
                    args.learner,
                    combo,
                    n_runs=args.runs,
                    seed=seed,
                    episodes=args.episodes,
                    steps=args.steps,
                    goal_mode=args.goal_mode,
                    task_params=task_params,
                    threads=args.threads,
                    record_trajectory=False,
                    progress=bar.callback(),
                    n_resamples=args.bootstrap,
                )
                row = {"scene": cell.scene, "learner": args.learner, "params": combo}
                row.update({m: cell.summary[m] for m in SWEEP_METRICS if m in cell.summary})
                row["n_runs"] = args.runs
                rows.append(row)
                labels = {"scene": cell.scene, "learner": args.learner, **combo}
                episode_rows.extend(episodes_rows(cell.arrays, labels))
    run_wall = time.perf_counter() - t0

    param_names = list(dict.fromkeys(k for c in combos for k in c))
    metrics = [m for m in SWEEP_METRICS if all(m in r for r in rows)]
    flat_fields = ["scene", "learner", *param_names, "n_runs"]
    for m in metrics:
        flat_fields += [f"{m}_mean", f"{m}_ci95_lo", f"{m}_ci95_hi"]
    flat = []
    for r in rows:
        f = {"scene": r["scene"], "learner": r["learner"], "n_runs": r["n_runs"], **r["params"]}
        for m in metrics:
            f[f"{m}_mean"] = r[m]["mean"]
            f[f"{m}_ci95_lo"], f[f"{m}_ci95_hi"] = r[m]["ci95"]
        flat.append(f)
    files = [write_csv(out / "sweep.csv", flat, flat_fields)]
    ep_fields = ["scene", "learner", *param_names, "run", "seed", "episode"]
    ep_fields += [k for k in episode_rows[0] if k not in ep_fields] if episode_rows else []
    files.append(write_csv(out / "sweep_episodes.csv", episode_rows, ep_fields))
    if not args.no_figures:
        for p in swept_names:
            files.append(
                plots.plot_sensitivity(
                    rows,
                    p,
                    out / f"sensitivity_{_slug(p)}.png",
                    title=f"{args.learner}: sensitivity to {p} "
                    f"(mean, 95% CI over {args.runs} runs)",
                )
            )
    files.insert(
        0,
        write_json(
            out / "sweep.json",
            {
                "name": name,
                "rows": rows,
                "config": {
                    "arguments": dataclasses.asdict(args),
                    "seed": seed,
                    # The preset with the fixed (--set) parameters; rows add the swept ones.
                    "learner": learner_config(
                        args.learner, {k: v[0] for k, v in map(parse_param_spec, args.set)}
                    ),
                    "task": args.task,
                    "task_params": task_params,
                    "task_config": resolved_task,
                },
                "environment": environment_info(),
                "wall_time_s": run_wall,
            },
        ),
    )
    print(_sweep_table(flat, param_names), file=stream, end="")
    print(f"{len(rows) * args.runs} runs in {run_wall:.1f} s; results in {out}", file=stream)
    return SweepResult(name, out, rows, files)


def _sweep_table(flat: Sequence[Mapping[str, Any]], params: Sequence[str]) -> str:
    head = ["scene", *params, "mean-average reward [95% CI]", "success rate"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for f in flat:
        mar = _fmt_ci(
            {
                "mean": f["mean_average_reward_mean"],
                "ci95": [f["mean_average_reward_ci95_lo"], f["mean_average_reward_ci95_hi"]],
            }
        )
        sr = f["success_rate_mean"]
        cells = [str(f["scene"]), *(str(f.get(p, "")) for p in params), mar, f"{sr:.2f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------- configuration and scenes


def learner_config(
    learner: str, params: Mapping[str, Any] | None = None, *, strict: bool = False
) -> dict[str, Any]:
    """The learner's full configuration (preset defaults + ``params``) as Rust resolves it.

    Building a throw-away agent is what validates the configuration: an unknown learner, an
    unknown parameter or a bad value raises ``ibsr.ConfigError`` (or another
    ``ibsr.IbsrError``) naming it. ``strict`` is accepted for readability at call sites that
    rely on that check; the check always happens.
    """
    import ibsr

    del strict  # the configuration is always validated
    agent = ibsr.Agent(learner, ibsr.StateSpace([2]), n_actions=9, **dict(params or {}))
    return dict(agent.config)


def task_config(
    task: str, params: Mapping[str, Any] | None = None, scene: str = "maze4x4"
) -> dict[str, Any]:
    """The task's full configuration (defaults + ``params``) as Rust resolves it.

    Building the task validates ``params`` (an unknown field or bad value raises an
    ``ibsr.IbsrError`` naming it). The configuration does not depend on the scene.
    """
    import ibsr

    return dict(ibsr._core.Task(scene, task, dict(params) if params else None).config)


def parse_task_params(specs: Sequence[str]) -> dict[str, Any]:
    """``["reward.kind=shaped", "move_time_limit=3"]`` → nested overrides of the task config.

    Dots address nested tables (``reward.kind`` sets ``{"reward": {"kind": ...}}``); values
    are parsed as in :func:`parse_value`.
    """
    out: dict[str, Any] = {}
    for spec in specs:
        name, sep, value = spec.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"bad task parameter {spec!r}: expected NAME=VALUE")
        keys = [k.strip() for k in name.split(".")]
        if any(not k for k in keys):
            raise ValueError(f"bad task parameter name {name!r}")
        node = out
        for k in keys[:-1]:
            child = node.setdefault(k, {})
            if not isinstance(child, dict):
                raise ValueError(f"task parameter {name!r} conflicts with another one")
            node = child
        if keys[-1] in node:
            raise ValueError(f"task parameter {name!r} given twice")
        node[keys[-1]] = parse_value(value)
    return out


def scene_label(scene: str) -> str:
    """How a scene is named in tables, JSON keys and file names: a builtin's name, or a
    scene file's stem (``scenes/office.toml`` -> ``office``); the full path stays in the
    recorded configuration."""
    import ibsr

    if scene in ibsr.Scene.builtin_names():
        return scene
    return Path(scene).stem


def load_scene(scene: str) -> Any:
    """An ``ibsr.Scene`` from a builtin name or a scene file (TOML, or a ROS map YAML)."""
    import ibsr

    return ibsr.Scene.resolve(scene)


def scene_geometry(scene: str | Any, task: str = "grid") -> Any:
    """The walls, start and goal of a scene (name, file or ``ibsr.Scene``) for the figures.

    Coordinates are metres with the origin at the area's bottom-left corner (the scene
    format of ``scenes/README.md``). The cell grid is drawn only for the cell-based tasks
    (``grid``, ``gridworld``), whose states are those cells.
    """
    from ibsr.plots import SceneGeometry, Wall

    sc = load_scene(scene) if isinstance(scene, str) else scene
    walls = tuple(
        Wall(
            (float(o["center"][0]), float(o["center"][1])),
            (float(o["size"][0]), float(o["size"][1])),
            math.radians(float(o.get("angle_deg", 0.0))),
        )
        for o in sc.obstacles
    )
    gx, gy, gr = sc.goal
    sx, sy, _heading = sc.start
    return SceneGeometry(
        name=sc.name,
        size=(float(sc.width), float(sc.height)),
        walls=walls,
        start=(float(sx), float(sy)),
        goal=(float(gx), float(gy)),
        goal_radius=float(gr),
        cell_size=float(sc.cell_size) if task in ("grid", "gridworld") else None,
    )


def print_info() -> int:
    """``ibsr info``: versions, scenes and learners."""
    info = environment_info()
    info.pop("command", None)
    for k, v in info.items():
        print(f"{k:>10}: {v}")
    print(f"{'learners':>10}: {', '.join(PAPER_LEARNERS)}")
    return 0


def scenes_command(args: Any) -> int:
    """``ibsr scenes``: list the builtin scenes, print one as TOML, or draw them as PNG."""
    import ibsr
    from ibsr import plots

    if args.show:
        print(load_scene(args.show).to_toml(), end="")
        return 0
    names = list(ibsr.Scene.builtin_names())
    if args.draw:
        out = Path(args.draw)
        for name in names:
            path = plots.plot_trajectories(
                scene_geometry(name),
                {},
                out / f"scene_{_slug(name)}.png",
                title=name,
            )
            print(path)
        return 0
    for name in names:
        sc = ibsr.Scene.builtin(name)
        print(
            f"{name:<12} {sc.width:g} x {sc.height:g} m, {len(sc.obstacles)} obstacles, "
            f"{sc.grid_shape[0]} x {sc.grid_shape[1]} cells: {sc.description}"
        )
    return 0
