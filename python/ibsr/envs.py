"""Gymnasium environments over ibsr's navigation tasks.

Registered on ``import ibsr`` (each with ``max_episode_steps=3600``, the paper's episode):

=============================  ============  ==========================================
id                             scene         task
=============================  ============  ==========================================
``ibsr/Maze4x4-v0``            maze4x4       grid: 9 cell moves, state = cell (x, y)
``ibsr/Scatter6x6-v0``         scatter6x6    grid
``ibsr/Maze4x4Wheels-v0``      maze4x4       wheels: 9 wheel-speed pairs, 1024 states
``ibsr/Scatter6x6Wheels-v0``   scatter6x6    wheels
=============================  ============  ==========================================

``gymnasium.make(id, scene=..., **task_params)`` overrides the scene (a built-in name, a TOML
path or an ``ibsr.Scene``) and any field of the task's configuration.
``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` builds the
native vector env :class:`ibsr.vector.NavigationVectorEnv` (one call into Rust per step).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import gymnasium
import numpy as np
from gymnasium import spaces

from ibsr import _core

__all__ = ["ENV_IDS", "EPISODE_STEPS", "NavigationEnv", "checked_action", "register_envs"]

#: (id, scene, task kind) of every registered environment.
ENV_IDS: tuple[tuple[str, str, str], ...] = (
    ("ibsr/Maze4x4-v0", "maze4x4", "grid"),
    ("ibsr/Scatter6x6-v0", "scatter6x6", "grid"),
    ("ibsr/Maze4x4Wheels-v0", "maze4x4", "wheels"),
    ("ibsr/Scatter6x6Wheels-v0", "scatter6x6", "wheels"),
)

#: The paper's episode length (steps), the registered ``max_episode_steps``.
EPISODE_STEPS = 3600


def check_render_mode(render_mode: str | None, modes: Sequence[str]) -> None:
    """Raise ``ibsr.InvalidParameterError`` unless ``render_mode`` is None or one of
    ``modes`` (the env's ``metadata["render_modes"]``)."""
    if render_mode is not None and render_mode not in modes:
        raise _core.InvalidParameterError(
            f"invalid parameter `render_mode` = {render_mode!r}: must be one of {[None, *modes]}"
        )


def checked_action(action: object, n_actions: int) -> int:
    """``action`` as an int if it is what ``Discrete(n_actions)`` holds: a Python or NumPy
    integer of any integer dtype (or a 0-d integer array); a bool, float, str or anything
    else is an ``ibsr.InvalidTypeError`` (an ``InvalidParameterError``, ``ValueError`` and
    ``TypeError``) naming the type given, not truncated or parsed. The range is checked by
    the task (``ActionOutOfRangeError``), whatever the integer's size.

    Two deliberate differences from ``Discrete.contains`` (docs/design.md §12): a bool is
    rejected (Gymnasium takes ``True`` as the int 1), and a NumPy unsigned integer in range
    is accepted (Gymnasium refuses ``np.uint64(3)`` because uint64 does not cast to int64).

    >>> checked_action(np.int64(3), 9)
    3
    >>> checked_action(2.9, 9)
    Traceback (most recent call last):
    ...
    ibsr.InvalidTypeError: invalid parameter `action`: expected an integer of Discrete(9), got float
    """
    integer = isinstance(action, int | np.integer) or (
        isinstance(action, np.ndarray) and action.shape == () and action.dtype.kind in "iu"
    )
    if not integer or isinstance(action, bool | np.bool_):
        raise _core.InvalidTypeError(
            f"invalid parameter `action`: expected an integer of Discrete({n_actions}), "
            f"got {type(action).__name__}"
            + (f" of dtype {action.dtype}" if isinstance(action, np.ndarray) else "")
        )
    return int(action)  # type: ignore[call-overload]


class NavigationEnv(gymnasium.Env[int, int]):
    """A Pioneer 3-DX navigating to a goal in a 2D scene, as a tabular Gymnasium env.

    ## Description
    The robot starts at the scene's start pose and must reach the goal disk. The physics
    (rapier2d) and the 16 sonar cones run in Rust; the learner sees a discrete state.

    ## Action Space
    ``Discrete(9)``. Task ``grid``: the moves E, NE, N, NW, W, SW, S, SE, stay to the
    neighbouring cell. Task ``wheels``: the 3 x 3 grid of wheel speeds of the reference
    framework. Task ``gridworld``: the grid moves on the scene's cells without physics.

    ## Observation Space
    ``Discrete(n_states)``: the index of the factored state (``env.state_space`` converts it
    to features: cell (x, y) for ``grid``; x, y, heading, 3 sonar groups for ``wheels``).

    ## Rewards
    The paper's Eq. 6 with R = 10 (unless overridden): +R at the goal, -0.2 R when exactly
    one sonar reads inside the safe distance, -R when more do, 0 otherwise.

    ## Episode End
    ``terminated`` when the goal is reached; ``truncated`` by the registered time limit of
    3600 steps (``TimeLimit``). The two are never merged.

    ## Information
    ``info`` holds ``position`` (x, y) in metres, ``features`` (the state's feature tuple),
    ``heuristic`` (I(s'_a) for every action: metres from each action's predicted next
    position to the goal, what TOSL-iBSR needs), and, for the physical tasks, ``pose``
    (x, y, theta) and ``sonar`` (16 readings, metres); after a step also ``collision``. With a
    ``pose_source`` other than ``truth`` (docs/design.md §6.2) the observation, features and
    heuristic come from the estimated pose: ``info`` adds ``estimated_pose`` and, after a
    step, ``localisation_error`` (metres from the estimated to the true position), while
    ``position`` and ``pose`` stay the truth.

    ## Arguments
    ``scene`` (name, TOML path or Scene), ``task`` (``"grid"``, ``"wheels"`` or
    ``"gridworld"``), ``render_mode`` (``None`` or ``"rgb_array"``), and keyword overrides of
    the task's configuration (e.g. ``pose_source="mcl"``, ``odometry={"alpha": [...]}``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012 (Gymnasium's)

    def __init__(
        self,
        scene: str | _core.Scene = "maze4x4",
        task: str = "grid",
        render_mode: str | None = None,
        **task_params: Any,
    ) -> None:
        check_render_mode(render_mode, self.metadata["render_modes"])
        self.task = _core.Task(scene, task, task_params or None)
        self.state_space = self.task.state_space
        # Discrete spaces hold NumPy integers; this env returns plain ints, as CliffWalking does.
        self.observation_space = cast("spaces.Space[int]", spaces.Discrete(self.task.n_states))
        self.action_space = cast("spaces.Space[int]", spaces.Discrete(self.task.n_actions))
        self.render_mode = render_mode
        self._state: int | None = None
        self._estimates_pose = self.task.config.get("pose_source", "truth") != "truth"

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        super().reset(seed=seed)
        # The task's own randomness (sonar noise, ...) is seeded from the env's generator, so
        # reset(seed=s) reproduces the episode and later resets differ from one another.
        self._state = self.task.reset(int(self.np_random.integers(0, 2**63 - 1)))
        return self._state, self._info()

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        if self._state is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        a = checked_action(action, self.task.n_actions)
        state, reward, terminated, truncated, collision = self.task.step(a)
        self._state = state
        info = self._info()
        info["collision"] = collision
        if self._estimates_pose:
            info["localisation_error"] = float(self.task.localisation_errors[-1])
        return state, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """The current frame, (height, width, 3) uint8, when ``render_mode="rgb_array"``."""
        if self.render_mode == "rgb_array":
            return self.task.render()
        return None

    def _info(self) -> dict[str, Any]:
        assert self._state is not None
        info: dict[str, Any] = {
            "position": self.task.position,
            "features": self.state_space.features(self._state),
            "heuristic": self.task.heuristic(),
        }
        pose = self.task.pose
        if pose is not None:
            info["pose"] = pose
            info["sonar"] = self.task.sonar()
            if self._estimates_pose:
                info["estimated_pose"] = self.task.estimated_pose
        return info


def register_envs() -> None:
    """Registers every id of :data:`ENV_IDS` (idempotent)."""
    for env_id, scene, task in ENV_IDS:
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="ibsr.envs:NavigationEnv",
                vector_entry_point="ibsr.vector:NavigationVectorEnv",
                kwargs={"scene": scene, "task": task},
                max_episode_steps=EPISODE_STEPS,
            )
