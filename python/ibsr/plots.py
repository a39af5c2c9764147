"""Figures of an experiment (matplotlib, PNG files).

The figures mirror the paper's Figs. 5-14: the mean-average reward of every learner in a
scene with 95 % bootstrap bands (``plot_mean_average_reward``), each learner's per-episode
curves (``plot_episode_curves``), the final average reward and success rate per episode
(``plot_episode_summary``, which makes a learner that gets *worse* from one episode to the
next visible, docs/design.md §6.1), the best run's path over the scene (``plot_trajectories``),
for a parameter sweep one sensitivity figure per parameter (``plot_sensitivity``), and for a
one-factor-at-a-time study one metric against each of its factors (``plot_factor_effects``).

Every function takes plain NumPy arrays and dictionaries, writes one PNG and returns its path;
none of them needs the native extension, so they can be reused on saved results.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from numpy.typing import NDArray

from ibsr.atomic import atomic_write

__all__ = [
    "Band",
    "FactorPanel",
    "SceneGeometry",
    "Wall",
    "plot_episode_curves",
    "plot_episode_summary",
    "plot_factor_effects",
    "plot_mean_average_reward",
    "plot_sensitivity",
    "plot_trajectories",
]

#: At most this many points of a curve are drawn; longer curves are thinned evenly (a
#: 21 600-step curve is not visibly different at 2 000 points, and the files stay small).
MAX_PLOTTED_POINTS = 2000

_DPI = 120
_LEARNER_COLOURS = {
    "q-sr": "tab:red",
    "tosl-qbiassr": "tab:blue",
    "tosl-ibsr": "tab:green",
    # The control, TOSL-iBSR's heuristic with nothing learned: TOSL-iBSR's hue, greyed.
    "tosl-ibsr-alpha0": "tab:olive",
}


@dataclass(frozen=True)
class Band:
    """A mean curve with its pointwise confidence band, arrays of equal shape."""

    mean: NDArray[np.float64]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]


@dataclass(frozen=True)
class Wall:
    """A rectangular obstacle: centre (m), size along its own axes (m), angle (rad)."""

    centre: tuple[float, float]
    size: tuple[float, float]
    angle: float = 0.0

    def corners(self) -> NDArray[np.float64]:
        """The four corners, counter-clockwise, shape (4, 2)."""
        hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        c, s = math.cos(self.angle), math.sin(self.angle)
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.asarray(self.centre)


@dataclass(frozen=True)
class SceneGeometry:
    """What a trajectory figure needs to know about a scene."""

    name: str
    size: tuple[float, float]
    walls: tuple[Wall, ...]
    start: tuple[float, float]
    goal: tuple[float, float]
    goal_radius: float
    cell_size: float | None = None
    origin: tuple[float, float] = field(default=(0.0, 0.0))


def _colour(learner: str, index: int) -> str:
    return _LEARNER_COLOURS.get(learner, f"C{index % 10}")


def _thin(n: int, limit: int = MAX_PLOTTED_POINTS) -> NDArray[np.intp]:
    """Indices of at most ``limit`` evenly spaced points of 0..n, first and last kept."""
    if n <= limit:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, limit).round().astype(np.intp))


def _subplots(
    nrows: int = 1,
    ncols: int = 1,
    *,
    figsize: tuple[float, float],
    squeeze: bool = True,
    layout: Literal["constrained"] | None = None,
) -> tuple[Figure, Any]:
    """A figure and its axes, made without pyplot: no global backend or figure registry is
    touched, so importing and using this module leaves an interactive session's matplotlib
    as it was, and works on machines without a display."""
    fig = Figure(figsize=figsize, layout=layout)
    return fig, fig.subplots(nrows, ncols, squeeze=squeeze)


def _save(fig: Figure, path: Path) -> Path:
    # A file object carries no name to infer the format from: it comes from the suffix.
    with atomic_write(path, binary=True) as f:
        fig.savefig(f, format=path.suffix.lstrip(".") or "png", dpi=_DPI)
    return path


def plot_mean_average_reward(
    bands: Mapping[str, Band],
    path: str | Path,
    *,
    title: str,
    steps_per_episode: int,
    xlabel: str | None = None,
) -> Path:
    """Mean-average reward of every learner over a whole run, episodes side by side.

    ``bands[learner]`` holds curves of shape (episodes, steps): the running mean of the
    reward from step 0 of each episode, averaged over runs, with its 95 % band. The episodes
    are drawn one after another along the x axis (dotted lines mark their starts), as in the
    paper, where the average restarts at every episode. ``xlabel`` replaces the x axis's
    label (e.g. for curves already averaged over the episodes, one episode long).
    """
    fig, ax = _subplots(figsize=(9, 4.2))
    n_episodes = 0
    for i, (learner, band) in enumerate(bands.items()):
        mean = np.asarray(band.mean).ravel()
        lo, hi = np.asarray(band.lo).ravel(), np.asarray(band.hi).ravel()
        n_episodes = max(n_episodes, np.asarray(band.mean).shape[0])
        idx = _thin(mean.size)
        colour = _colour(learner, i)
        ax.plot(idx, mean[idx], color=colour, lw=1.3, label=learner)
        ax.fill_between(idx, lo[idx], hi[idx], color=colour, alpha=0.2, lw=0)
    for e in range(1, n_episodes):
        ax.axvline(e * steps_per_episode, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel(xlabel or f"step (episodes of {steps_per_episode} steps, one after another)")
    ax.set_ylabel("mean-average reward")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    return _save(fig, Path(path))


def plot_episode_curves(band: Band, path: str | Path, *, title: str) -> Path:
    """One learner's mean-average reward, one line (and 95 % band) per episode."""
    mean, lo, hi = (np.atleast_2d(np.asarray(a)) for a in (band.mean, band.lo, band.hi))
    fig, ax = _subplots(figsize=(7, 4.2))
    cmap = matplotlib.colormaps["viridis"]
    n_episodes = mean.shape[0]
    idx = _thin(mean.shape[1], MAX_PLOTTED_POINTS // 3)
    for e in range(n_episodes):
        colour = cmap(e / max(1, n_episodes - 1))
        ax.plot(idx, mean[e, idx], color=colour, lw=1.2, label=f"episode {e + 1}")
        ax.fill_between(idx, lo[e, idx], hi[e, idx], color=colour, alpha=0.15, lw=0)
    ax.set_xlabel("step within the episode")
    ax.set_ylabel("mean-average reward")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    return _save(fig, Path(path))


def plot_episode_summary(
    per_episode: Mapping[str, Mapping[str, Sequence[Mapping[str, Any]]]],
    path: str | Path,
    *,
    title: str,
) -> Path:
    """Final average reward, success rate, first goal step and collisions per episode.

    One line per learner with 95 % CI bars. ``per_episode[learner][metric]`` is a list (one
    entry per episode) of summaries ``{"mean": m, "ci95": [lo, hi]}``; metrics missing for
    some learner are left out, and the two first ones are required.
    """
    metrics = [
        ("final_average_reward", "final average reward"),
        ("success_rate", "success rate"),
        ("first_goal_step", "first goal step"),
        ("collisions", "collisions"),
    ]
    metrics = [(k, label) for k, label in metrics if all(k in t for t in per_episode.values())]
    cols = 2
    rows = (len(metrics) + 1) // 2
    fig, axes = _subplots(rows, cols, figsize=(10, 3.4 * rows), squeeze=False, layout="constrained")
    n_learners = max(1, len(per_episode))
    for ax, (key, label) in zip(axes.ravel(), metrics, strict=False):
        for i, (learner, table) in enumerate(per_episode.items()):
            entries = table[key]
            x = np.arange(1, len(entries) + 1) + (i - (n_learners - 1) / 2) * 0.08
            _interval_line(ax, x, entries, learner, i)
        ax.set_xlabel("episode")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if key == "success_rate":
            ax.set_ylim(-0.05, 1.05)
    for ax in axes.ravel()[len(metrics) :]:
        ax.set_visible(False)
    axes[0][0].legend(loc="best", fontsize="small")
    fig.suptitle(title)
    return _save(fig, Path(path))


def _or_nan(v: Any) -> float:
    return float("nan") if v is None else float(v)


def _interval_line(
    ax: Any,
    x: NDArray[np.floating[Any]],
    summaries: Sequence[Mapping[str, Any]],
    learner: str,
    i: int,
) -> None:
    """One learner's means at ``x`` with their 95 % intervals as error bars (a missing mean
    or bound is NaN: a gap in the line)."""
    m = np.array([_or_nan(s["mean"]) for s in summaries])
    lo = np.array([_or_nan(s["ci95"][0]) for s in summaries])
    hi = np.array([_or_nan(s["ci95"][1]) for s in summaries])
    ax.errorbar(
        x,
        m,
        yerr=[m - lo, hi - m],
        color=_colour(learner, i),
        marker="o",
        ms=4,
        capsize=3,
        label=learner,
    )


def plot_trajectories(
    scene: SceneGeometry,
    trajectories: Mapping[str, NDArray[np.float64]],
    path: str | Path,
    *,
    title: str,
) -> Path:
    """Paths of the robot over the scene's walls, start and goal; one panel per learner.

    ``trajectories[learner]`` is an array of shape (points, 2) of positions in metres. With
    no trajectories the scene alone is drawn.
    """
    panels: list[tuple[str, Any]] = list(trajectories.items()) or [("", None)]
    n = len(panels)
    fig, axes = _subplots(1, n, figsize=(4.2 * n, 4.6), squeeze=False, layout="constrained")
    for i, (ax, (learner, traj)) in enumerate(zip(axes[0], panels, strict=True)):
        _draw_scene(ax, scene)
        if traj is None:  # the scene alone
            continue
        xy = np.asarray(traj, dtype=np.float64).reshape(-1, 2)
        ax.plot(xy[:, 0], xy[:, 1], color=_colour(learner, i), lw=1.0, alpha=0.85)
        if len(xy):
            ax.plot(*xy[-1], marker="x", color="k", ms=7)
        ax.set_title(learner)
    fig.suptitle(title)
    return _save(fig, Path(path))


def _draw_scene(ax: Any, scene: SceneGeometry) -> None:
    ox, oy = scene.origin
    w, h = scene.size
    if scene.cell_size:
        for x in np.arange(ox, ox + w + 1e-9, scene.cell_size):
            ax.axvline(x, color="0.9", lw=0.5, zorder=0)
        for y in np.arange(oy, oy + h + 1e-9, scene.cell_size):
            ax.axhline(y, color="0.9", lw=0.5, zorder=0)
    ax.plot([ox, ox + w, ox + w, ox, ox], [oy, oy, oy + h, oy + h, oy], color="k", lw=1.5)
    for wall in scene.walls:
        ax.add_patch(Polygon(wall.corners(), closed=True, color="0.25", zorder=2))
    ax.add_patch(
        Circle(scene.goal, scene.goal_radius, color="gold", alpha=0.5, zorder=1, label="goal")
    )
    ax.plot(*scene.start, marker="o", color="k", ms=6, zorder=3, label="start")
    ax.set_xlim(ox - 0.1, ox + w + 0.1)
    ax.set_ylim(oy - 0.1, oy + h + 0.1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def plot_sensitivity(
    rows: Sequence[Mapping[str, Any]],
    param: str,
    path: str | Path,
    *,
    metrics: Sequence[str] = ("mean_average_reward", "success_rate"),
    title: str = "",
) -> Path:
    """Metric against the values of one swept parameter, with 95 % CI error bars.

    ``rows`` are the sweep's per-combination results: each has ``"params"`` (a dict holding
    ``param``), ``"scene"``, and for each metric a summary ``{"mean", "ci95"}``. One line is
    drawn per scene and combination of the *other* parameters, so an interaction (say the
    heuristic weight helping only with sampling selection) shows as lines that differ.
    """
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for row in rows:
        others = {k: v for k, v in row["params"].items() if k != param}
        label = row["scene"] + "".join(f", {k}={v}" for k, v in sorted(others.items()))
        groups.setdefault(label, []).append(row)
    values = sorted({_sort_key(r["params"][param]) for r in rows})
    positions = {v: i for i, v in enumerate(values)}
    fig, axes = _subplots(1, len(metrics), figsize=(5.0 * len(metrics), 4.0), squeeze=False)
    for ax, metric in zip(axes[0], metrics, strict=True):
        for i, (label, members) in enumerate(groups.items()):
            members = sorted(members, key=lambda r: _sort_key(r["params"][param]))
            x = np.array([positions[_sort_key(r["params"][param])] for r in members], float)
            m = np.array([_or_nan(r[metric]["mean"]) for r in members])
            lo = np.array([_or_nan(r[metric]["ci95"][0]) for r in members])
            hi = np.array([_or_nan(r[metric]["ci95"][1]) for r in members])
            ax.errorbar(
                x + 0.03 * i, m, yerr=[m - lo, hi - m], marker="o", ms=4, capsize=3, label=label
            )
        ax.set_xticks(range(len(values)), [str(v[1]) for v in values])
        ax.set_xlabel(param)
        ax.set_ylabel(metric.replace("_", " "))
        ax.grid(alpha=0.3)
    if len(groups) <= 12:
        axes[0][0].legend(loc="best", fontsize="x-small")
    fig.suptitle(title or f"sensitivity to {param}")
    fig.tight_layout()
    return _save(fig, Path(path))


@dataclass(frozen=True)
class FactorPanel:
    """One factor of :func:`plot_factor_effects`: its axis label, its levels (in order, as
    text) and per learner one summary ``{"mean", "ci95"}`` per level (``None`` values are
    left out of the line)."""

    label: str
    levels: tuple[str, ...]
    learners: Mapping[str, Sequence[Mapping[str, Any]]]


def plot_factor_effects(
    panels: Mapping[str, FactorPanel],
    path: str | Path,
    *,
    ylabel: str,
    title: str,
    unit_interval: bool = False,
    empty: str = "no values",
) -> Path:
    """One metric against each factor of a one-factor-at-a-time study: one panel per factor
    (its levels along x, evenly spaced), one line per learner with 95 % CI bars, the panels
    sharing the y axis so that the factors' effects compare. ``unit_interval`` fixes the y
    axis to [0, 1] (a rate); a panel without a single value says ``empty`` instead."""
    n = max(1, len(panels))
    fig, axes = _subplots(1, n, figsize=(3.6 * n + 0.6, 3.8), squeeze=False, layout="constrained")
    shared = axes[0][0]
    for ax, panel in zip(axes[0], panels.values(), strict=False):
        if ax is not shared:
            ax.sharey(shared)
        n_learners = max(1, len(panel.learners))
        for i, (learner, summaries) in enumerate(panel.learners.items()):
            x = np.arange(len(summaries)) + (i - (n_learners - 1) / 2) * 0.06
            _interval_line(ax, x, summaries, learner, i)
        if all(s["mean"] is None for line in panel.learners.values() for s in line):
            ax.text(0.5, 0.5, empty, transform=ax.transAxes, ha="center", color="0.4")
        ax.set_xticks(range(len(panel.levels)), panel.levels)
        ax.set_xlim(-0.5, len(panel.levels) - 0.5)
        ax.set_xlabel(panel.label)
        ax.grid(alpha=0.3)
    shared.set_ylabel(ylabel)
    if unit_interval:
        shared.set_ylim(-0.05, 1.05)
    shared.legend(loc="best", fontsize="x-small")
    fig.suptitle(title)
    return _save(fig, Path(path))


def _sort_key(v: Any) -> tuple[int, Any]:
    """Numbers sort numerically and before strings; booleans and strings by their text."""
    if isinstance(v, bool):
        return (1, str(v).lower())
    if isinstance(v, int | float):
        return (0, v)
    return (1, str(v))
