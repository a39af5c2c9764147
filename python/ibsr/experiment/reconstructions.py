"""The defensible readings of the paper's gaps, as data: factors, their levels, products.

A *factor* is one gap of the paper (the cell size, the goal region, what happens at the goal,
the reading of n_c in Eq. 6, the task, TOSL-iBSR's selector); each of its *levels* is one
reading, spelled as what it changes in an experiment: the task, the scene of each paper
scene, task-configuration overrides, options of the run protocol (fields of
:class:`~ibsr.experiment.ReproduceArgs`), and learner overrides. A *reconstruction* picks one
level per factor. New readings slot in as new levels here: :func:`unavailable` asks the
library whether a level's spelling exists (a task field, a scene, a protocol option, a
learner parameter) and the claims command reports the ones that do not instead of running
them. docs/claims.md lists the factors; docs/design.md §12 the options behind them.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import ibsr
from ibsr.experiment.claims import SCENE_1, SCENE_2
from ibsr.experiment.config import learner_config, task_config
from ibsr.experiment.scenes import check_scenes
from ibsr.experiment.settings import PAPER_LEARNERS, ReproduceArgs
from ibsr.experiment.units import canonical_json

__all__ = [
    "CONTROLS",
    "DEFAULT_LEVELS",
    "FACTORS",
    "PAPER_SELECTOR",
    "SIGNFIX_SELECTOR",
    "Level",
    "Reconstruction",
    "name_slug",
    "one_factor_products",
    "unavailable",
]


@dataclass(frozen=True)
class Level:
    """One reading of a factor: what it changes (nothing, for the library's default)."""

    note: str
    task: str | None = None
    scenes: Mapping[str, str] = field(default_factory=dict)
    task_params: Mapping[str, Any] = field(default_factory=dict)
    run: Mapping[str, Any] = field(default_factory=dict)
    learner_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)


# TOSL-iBSR's selector readings, as overrides of the tosl-ibsr preset: the same
# configurations as the presets tosl-ibsr-signfix and tosl-ibsr-paper (docs/design.md §12.1),
# kept under the learner's own name so that the claims find TOSL-iBSR in every reconstruction.
#: The sign-corrected paper selector: subtract w·I, w = 1, argmax.
SIGNFIX_SELECTOR = {"heuristic_weight": 1.0, "selection": "argmax"}
#: The paper's selector as printed: + w·I, w = 1, argmax.
PAPER_SELECTOR = {**SIGNFIX_SELECTOR, "heuristic_sign": "paper_literal"}

#: The factors and their levels, in the order of the reconstruction names.
FACTORS: dict[str, dict[str, Level]] = {
    "cell": {
        "0.5": Level("0.5 m cells (the builtin scenes)"),
        "0.25": Level(
            "0.25 m cells, the walls re-placed off the cell boundaries",
            scenes={SCENE_1: "maze4x4-fine", SCENE_2: "scatter6x6-fine"},
        ),
    },
    "goal": {
        "radius": Level("the goal region is the scene's goal radius"),
        "cell": Level(
            "the goal region is exactly the goal's cell", task_params={"goal_region": "cell"}
        ),
    },
    "latch": {
        "5": Level("the reference framework's latch after 5 consecutive goal steps"),
        "first": Level("latch at the first arrival", run={"latch_steps": 0}),
    },
    "nc": {
        "sonars": Level("n_c = the number of sonars closer than d"),
        "collisions": Level(
            "n_c = the collision count: first contact -0.2R, later ones -R",
            task_params={"reward": {"penalty_count": "collisions"}},
        ),
    },
    "task": {
        "grid": Level("the paper's cell moves"),
        "wheels": Level("the reference framework's wheel-speed steps", task="wheels"),
    },
    "selector": {
        "w5": Level("subtract w·I, w = 5, sampled (the library's default)"),
        "signfix": Level(
            "subtract w·I, w = 1, argmax: the paper's selector with the sign corrected",
            learner_params={"tosl-ibsr": SIGNFIX_SELECTOR},
        ),
        "paper": Level(
            "the paper's literal +w·I, w = 1, argmax",
            learner_params={"tosl-ibsr": PAPER_SELECTOR},
        ),
    },
}

#: The library's current default: the first level of every factor.
DEFAULT_LEVELS: dict[str, str] = {f: next(iter(levels)) for f, levels in FACTORS.items()}

#: The controls (docs/claims.md): what TOSL-iBSR does with nothing learned, and ablations.
CONTROLS = (
    "tosl-ibsr-alpha0",
    "tosl-ibsr-alpha0-argmax",
    "q-ibsr",
    "tosl-sr",
    "tosl-ibsr-noqbias",
    "tosl-ibsr-noanneal",
)


def _merge(base: Mapping[str, Any], more: Mapping[str, Any]) -> dict[str, Any]:
    """Nested dicts merged, ``more`` winning.

    >>> _merge({"a": {"b": 1, "c": 2}}, {"a": {"c": 3}, "d": 4})
    {'a': {'b': 1, 'c': 3}, 'd': 4}
    """
    out = dict(base)
    for k, v in more.items():
        out[k] = _merge(out[k], v) if isinstance(v, Mapping) and k in out else v
    return out


@dataclass(frozen=True)
class Reconstruction:
    """One level per factor (:data:`FACTORS`), named; ``around`` is the reconstruction it is
    one factor away from (``None`` for a centre)."""

    name: str
    levels: Mapping[str, str]
    around: str | None = None

    def __post_init__(self) -> None:
        for f, lv in self.levels.items():
            if f not in FACTORS or lv not in FACTORS[f]:
                raise ValueError(f"reconstruction {self.name}: no level {f}={lv}")
        if set(self.levels) != set(FACTORS):
            raise ValueError(f"reconstruction {self.name} must give every factor a level")

    def _chosen(self) -> list[Level]:
        return [FACTORS[f][self.levels[f]] for f in FACTORS]

    @property
    def key(self) -> str:
        """Its levels as canonical JSON: equal keys are the same experiment."""
        return canonical_json(dict(self.levels))

    @property
    def task(self) -> str:
        """The task it runs."""
        return next((lv.task for lv in self._chosen() if lv.task), "grid")

    @property
    def scenes(self) -> dict[str, str]:
        """The scene (builtin name or file) of each paper scene."""
        out = {SCENE_1: SCENE_1, SCENE_2: SCENE_2}
        for lv in self._chosen():
            out.update(lv.scenes)
        return out

    @property
    def task_params(self) -> dict[str, Any]:
        """The task-configuration overrides."""
        out: dict[str, Any] = {}
        for lv in self._chosen():
            out = _merge(out, lv.task_params)
        return out

    @property
    def run_options(self) -> dict[str, Any]:
        """The options of the run protocol (fields of ``ReproduceArgs``) it sets."""
        out: dict[str, Any] = {}
        for lv in self._chosen():
            out.update(lv.run)
        return out

    def learner_params(self, learner: str) -> dict[str, Any]:
        """The overrides of ``learner`` (none for a learner no level names)."""
        out: dict[str, Any] = {}
        for lv in self._chosen():
            out.update(lv.learner_params.get(learner, {}))
        return out

    @property
    def protocol_key(self) -> str:
        """What its runs share with another reconstruction's when they can share a store:
        task, scenes, task overrides, run options."""
        return canonical_json(
            {
                "task": self.task,
                "scenes": self.scenes,
                "task_params": self.task_params,
                "run": self.run_options,
            }
        )

    def describe(self) -> dict[str, Any]:
        """Every parameter, for ``claims.json``: the levels with their notes, the task, the
        scenes, the task configuration as resolved, the run options and learner overrides."""
        return {
            "levels": dict(self.levels),
            "notes": {f: FACTORS[f][lv].note for f, lv in self.levels.items()},
            "around": self.around,
            "task": self.task,
            "scenes": self.scenes,
            "task_params": self.task_params,
            "task_config": task_config(self.task, self.task_params),
            "run_options": self.run_options,
            "learner_params": {
                lr: self.learner_params(lr) for lr in PAPER_LEARNERS if self.learner_params(lr)
            },
        }


def name_slug(name: str) -> str:
    """A reconstruction's name as a directory name: anything but ``[A-Za-z0-9_-]`` as ``_``.

    >>> name_slug("default+cell=0.25")
    'default_cell_0_25'
    """
    return re.sub(r"[^A-Za-z0-9_-]", "_", name)


def unavailable(recon: Reconstruction, learners: tuple[str, ...] = PAPER_LEARNERS) -> str | None:
    """Why this build of ibsr cannot run ``recon`` (a level's option, scene or learner
    parameter that it does not have), or ``None`` when it can."""
    fields = {f.name for f in dataclasses.fields(ReproduceArgs)}
    missing = sorted(set(recon.run_options) - fields)
    if missing:
        return f"no run option {', '.join(missing)}"
    try:
        check_scenes(list(recon.scenes.values()))
        task_config(recon.task, recon.task_params)
        for lr in learners:
            learner_config(lr, recon.learner_params(lr))
    except (ibsr.IbsrError, ValueError, OSError) as e:
        return f"{type(e).__name__}: {e}"
    return None


def one_factor_products(centre: Reconstruction) -> list[Reconstruction]:
    """``centre`` and, for every factor, each other level with the rest as in ``centre``
    (named ``<centre>+<factor>=<level>``)."""
    out = [centre]
    for f, levels in FACTORS.items():
        for lv in levels:
            if lv != centre.levels[f]:
                name = f"{centre.name}+{f}={lv}"
                out.append(Reconstruction(name, {**centre.levels, f: lv}, around=centre.name))
    return out
