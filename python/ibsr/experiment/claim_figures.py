"""The figures of ``ibsr claims``, in the paper's layout, drawn by :mod:`ibsr.plots`.

Per reconstruction and paper scene (scene 1: Figs. 5-9, scene 2: Figs. 10-14):

- Fig. 5/10: the mean-average reward averaged over a run's episodes against the step, one
  curve per learner with its 95 % bootstrap band over runs;
- Figs. 6-8/11-13: one figure per learner (Q-SR, TOSL-QBIASSR, TOSL-iBSR), its episode
  curves;
- Fig. 9/14: the per-episode values (final average reward, success rate, first goal step,
  collisions) of every learner.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ibsr import plots, stats
from ibsr.experiment.claim_measures import episode_mean_curve
from ibsr.experiment.claims import SCENE_1, SCENE_2
from ibsr.experiment.metrics import CURVE_RESAMPLES, curve_bands, summarize_condition
from ibsr.experiment.records import RunArrays
from ibsr.experiment.settings import PAPER_LEARNERS
from ibsr.experiment.writers import file_slug

__all__ = ["FIRST_FIGURE", "claim_figures"]

#: The paper's number of each scene's first figure (its curves); the others follow.
FIRST_FIGURE = {SCENE_1: 5, SCENE_2: 10}


def claim_figures(
    runs: Mapping[str, Mapping[str, RunArrays]],
    directory: Path,
    *,
    reconstruction: str,
    seed: int,
    n_resamples: int,
) -> list[Path]:
    """Figs. 5-14 of one reconstruction's runs (``runs[paper scene][learner]``, the paper's
    learners at least) into ``directory``; returns the files."""
    directory.mkdir(parents=True, exist_ok=True)
    resamples = min(n_resamples, CURVE_RESAMPLES)
    files: list[Path] = []
    for scene, first in FIRST_FIGURE.items():
        members = {lr: runs[scene][lr] for lr in PAPER_LEARNERS}
        n = next(iter(members.values())).n_runs
        bands = {}
        for lr, arrays in members.items():
            curves = episode_mean_curve(arrays)
            lo, hi = stats.bootstrap_curve_ci(curves, n_resamples=resamples, seed=seed)
            bands[lr] = plots.Band(curves.mean(axis=0)[None], lo[None], hi[None])
        files.append(
            plots.plot_mean_average_reward(
                bands,
                directory / f"fig{first:02d}_{scene}.png",
                title=f"Fig. {first}: {scene} ({reconstruction}), mean over the episodes, "
                f"95% CI over {n} runs",
                steps_per_episode=next(iter(members.values())).steps_per_episode,
                xlabel="step within the episode (the curve averaged over the episodes)",
            )
        )
        for k, (lr, arrays) in enumerate(members.items()):
            b = curve_bands(arrays, seed=seed, n_resamples=resamples)
            files.append(
                plots.plot_episode_curves(
                    plots.Band(b["mean_average_reward"], b["ci95_lo"], b["ci95_hi"]),
                    directory / f"fig{first + 1 + k:02d}_{scene}_{file_slug(lr)}.png",
                    title=f"Fig. {first + 1 + k}: {scene}, {lr} ({reconstruction})",
                )
            )
        per_episode = {
            lr: summarize_condition(arrays, seed=seed, n_resamples=n_resamples)["per_episode"]
            for lr, arrays in members.items()
        }
        files.append(
            plots.plot_episode_summary(
                per_episode,
                directory / f"fig{first + 4:02d}_{scene}_episodes.png",
                title=f"Fig. {first + 4}: {scene} ({reconstruction}), episode by episode "
                f"(mean, 95% CI over {n} runs)",
            )
        )
    return files
