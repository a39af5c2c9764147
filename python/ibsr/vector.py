"""A native Gymnasium vector env: N navigation tasks stepped in one call into Rust.

``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` returns a
:class:`NavigationVectorEnv` for every ibsr id. Its ``step`` checks the action batch, then
steps all N sub-envs across cores with the GIL released, writing observations, rewards,
flags and heuristics straight into fresh NumPy arrays (no per-env Python work). It gives
bit-identical results to ``gymnasium.vector.SyncVectorEnv`` over the single env
(:class:`ibsr.envs.NavigationEnv`) for the same seeds and actions: autoreset is Gymnasium's
``NEXT_STEP`` mode, and every sub-env draws its episode seeds from its own NumPy generator
exactly as the single env does.

>>> import gymnasium, numpy as np, ibsr
>>> envs = gymnasium.make_vec(
...     "ibsr/Maze4x4-v0", num_envs=4, vectorization_mode="vector_entry_point"
... )
>>> obs, info = envs.reset(seed=0)
>>> obs.shape, info["heuristic"].shape
((4,), (4, 9))
>>> obs, rewards, terminated, truncated, info = envs.step(np.array([0, 2, 4, 8]))
>>> rewards.dtype, terminated.dtype
(dtype('float64'), dtype('bool'))
>>> envs.close()
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ibsr import _core
from ibsr.envs import check_render_mode

__all__ = ["NavigationVectorEnv"]

#: The exclusive upper bound of the episode seeds the single env draws from its generator.
_SEED_BOUND = 2**63 - 1

#: The largest count the native layer takes (an int64).
_INT64_MAX = 2**63 - 1

#: What ``step`` returns: observations, rewards, terminated, truncated, info.
_StepResult = tuple[
    npt.NDArray[np.int64],
    npt.NDArray[np.float64],
    npt.NDArray[np.bool_],
    npt.NDArray[np.bool_],
    dict[str, Any],
]


class NavigationVectorEnv(VectorEnv[npt.NDArray[np.int64], npt.NDArray[np.int64], Any]):
    """``num_envs`` navigation tasks (see :class:`ibsr.envs.NavigationEnv`) as one vector env.

    ## Spaces
    ``single_observation_space`` is ``Discrete(n_states)`` and ``single_action_space``
    ``Discrete(n_actions)``; ``observation_space`` and ``action_space`` are their batched
    versions (``MultiDiscrete``, int64).

    ## Step
    ``step(actions)`` takes an integer array-like of shape ``(num_envs,)`` (any integer
    dtype) with every entry in ``0..n_actions`` (else ``ShapeMismatchError``,
    ``InvalidTypeError`` for a float, bool, str or object dtype, or ``ActionOutOfRangeError``,
    raised before any sub-env moves) and returns
    ``(observations, rewards, terminated, truncated, info)``: int64, float64, bool, bool
    arrays of shape ``(num_envs,)``, and ``info["heuristic"]``, the ``(num_envs, n_actions)``
    costs I(s'_a) (with Gymnasium's ``"_heuristic"`` mask).

    ## Autoreset
    ``metadata["autoreset_mode"]`` is ``AutoresetMode.NEXT_STEP``: the step after a sub-env's
    episode ended resets it (its action is ignored; reward 0, flags false). Episodes are
    truncated after ``max_episode_steps`` steps (the registered 3600 unless overridden).

    ## Seeding
    ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i`` (a list gives one seed per sub-env,
    ``None`` keeps each sub-env's generator), as ``SyncVectorEnv`` does.

    ## Threads
    ``reset``, ``step`` and ``render`` may be called from several threads: they take turns
    (one lock per env), so every call sees and leaves a consistent batch.

    ## Arguments
    ``num_envs``, ``scene``, ``task``, ``render_mode`` (``None`` or ``"rgb_array"``: ``render``
    returns one frame per sub-env), ``max_episode_steps``, and keyword overrides of the task's
    configuration, as for the single env.
    """

    metadata = {  # noqa: RUF012 (Gymnasium's)
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int,
        scene: str | _core.Scene = "maze4x4",
        task: str = "grid",
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        **task_params: Any,
    ) -> None:
        check_render_mode(render_mode, self.metadata["render_modes"])
        self._tasks = _core.VecTask(
            _checked_count("num_envs", num_envs),
            scene,
            task,
            task_params or None,
            None
            if max_episode_steps is None
            else _checked_count("max_episode_steps", max_episode_steps),
        )
        self.num_envs = self._tasks.num_envs
        self.state_space = self._tasks.state_space
        self.render_mode = render_mode
        self.single_observation_space = spaces.Discrete(self._tasks.n_states)
        self.single_action_space = spaces.Discrete(self._tasks.n_actions)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        # One generator per sub-env, as each single env has; created at the first reset.
        self._generators: list[np.random.Generator | None] = [None] * self.num_envs
        self._reset_seeds = np.zeros(self.num_envs, dtype=np.uint64)
        self._none_ended = np.zeros(self.num_envs, dtype=bool)
        self._none_ended.flags.writeable = False
        self._needs_reset = self._none_ended
        self._was_reset = False
        # Gymnasium's "every sub-env has this key" mask, the same for every step: one
        # read-only array instead of one per step.
        self._all_envs = np.ones(self.num_envs, dtype=bool)
        self._all_envs.flags.writeable = False
        # The batch step releases the GIL, and the Python bookkeeping around it (generators,
        # pending reset seeds) must change with the sub-tasks' state: calls take turns.
        self._lock = threading.Lock()

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[npt.NDArray[np.int64], dict[str, Any]]:
        """Resets every sub-env; ``seed`` as for ``SyncVectorEnv`` (``options`` are ignored,
        as the single env ignores them, except Gymnasium's ``"reset_mask"`` for resetting
        some sub-envs only, which is not supported: ``ConfigError``)."""
        if options is not None and "reset_mask" in options:
            # Ignoring it would reset every sub-env where the caller asked for some.
            raise _core.ConfigError(
                "`options['reset_mask']` (a reset of some sub-envs only) is not supported by "
                "the native vector env: reset all of them, or use vectorization_mode='sync'"
            )
        with self._lock:
            return self._reset(seed)

    def _reset(
        self, seed: int | Sequence[int | None] | None
    ) -> tuple[npt.NDArray[np.int64], dict[str, Any]]:
        """:meth:`reset`, with the lock held."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise _core.ShapeMismatchError(
                    f"shape mismatch for `seed`: expected {self.num_envs} seeds, got {len(seeds)}"
                )
        # Every new generator is made before any is replaced: a bad seed anywhere in the list
        # (negative, not an integer) leaves every sub-env's seeding as it was.
        fresh = {
            i: seeding.np_random(s)[0]
            for i, s in enumerate(seeds)
            if s is not None or self._generators[i] is None
        }
        super().reset(seed=seeds[0])
        for i in range(self.num_envs):
            if i in fresh:
                self._generators[i] = fresh[i]
                self._reset_seeds[i] = self._draw_seed(i)
            elif not self._needs_reset[i]:
                self._reset_seeds[i] = self._draw_seed(i)
            # else: the seed drawn for the autoreset this reset replaces is the next one.
        observations, heuristic = self._tasks.reset(self._reset_seeds)
        self._needs_reset = self._none_ended
        self._was_reset = True
        return observations, self._info(heuristic)

    def step(self, actions: npt.ArrayLike) -> _StepResult:
        """Steps every sub-env (or resets those whose episode ended at the last step)."""
        with self._lock:
            return self._step(actions)

    def _step(self, actions: npt.ArrayLike) -> _StepResult:
        """:meth:`step`, with the lock held."""
        if not self._was_reset:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        batch = self._checked_actions(actions)
        (observations, rewards, terminated, truncated, heuristic), ended = self._tasks.step(
            batch, self._reset_seeds
        )
        # The sub-envs whose episode ended are reset by the next step: draw their seeds now,
        # after a successful step, so that a rejected batch leaves the generators untouched.
        if ended:
            self._needs_reset = terminated | truncated
            for i in np.flatnonzero(self._needs_reset):
                self._reset_seeds[i] = self._draw_seed(int(i))
        elif self._needs_reset is not self._none_ended:
            self._needs_reset = self._none_ended
        return observations, rewards, terminated, truncated, self._info(heuristic)

    def render(self) -> tuple[npt.NDArray[np.uint8], ...] | None:
        """One (height, width, 3) uint8 frame per sub-env when ``render_mode="rgb_array"``."""
        if self.render_mode != "rgb_array":
            return None
        with self._lock:
            return tuple(self._tasks.render(i) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release: the sub-tasks are freed with the env."""

    def _draw_seed(self, i: int) -> int:
        """The next episode seed of sub-env ``i``, drawn as the single env draws it."""
        generator = self._generators[i]
        assert generator is not None
        return int(generator.integers(0, _SEED_BOUND))

    def _checked_actions(self, actions: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """The actions as a contiguous int64 array of shape (num_envs,); the range of each
        entry is checked in Rust, which names the first bad one."""
        if type(actions) is np.ndarray:
            array = actions
        else:
            try:
                array = np.asarray(actions)
            except (ValueError, TypeError) as e:  # ragged nesting, unreadable objects
                raise _core.InvalidTypeError(
                    f"`actions` must be an integer array of shape ({self.num_envs},): {e}"
                ) from e
        if array.shape != (self.num_envs,):
            raise _core.ShapeMismatchError(
                f"shape mismatch for `actions`: expected ({self.num_envs},), got {array.shape}"
            )
        if array.dtype.kind not in "iu":
            # As the single env: a bool is not an action (Gymnasium's MultiDiscrete would
            # cast it), nor is a float (not truncated) or a str (not parsed).
            raise _core.InvalidTypeError(
                f"invalid parameter `actions`: expected integers in 0..{self._tasks.n_actions}, "
                f"got dtype {array.dtype}"
            )
        if array.dtype == np.int64 and array.flags.c_contiguous:
            return array
        if array.dtype.kind == "u" and array.size and array.max() > np.iinfo(np.int64).max:
            raise _core.ActionOutOfRangeError(
                f"actions must lie in 0..{self._tasks.n_actions}, got {array.max()}"
            )
        return np.ascontiguousarray(array, dtype=np.int64)

    def _info(self, heuristic: npt.NDArray[np.float64]) -> dict[str, Any]:
        return {"heuristic": heuristic, "_heuristic": self._all_envs}


def _checked_count(name: str, value: object) -> int:
    """``value`` as a count of at least 1 (the native layer checks the upper bounds), or
    ``InvalidParameterError`` naming ``name``: not a bool, a float or a string
    (``InvalidTypeError``), and not an integer too large for the native layer (which would
    raise a bare ``OverflowError``)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise _core.InvalidTypeError(
            f"invalid parameter `{name}`: expected an integer, got {type(value).__name__}"
        )
    count = int(value)
    if count < 1:
        raise _core.InvalidParameterError(
            f"invalid parameter `{name}` = {count}: must be at least 1"
        )
    if count > _INT64_MAX:
        raise _core.InvalidParameterError(
            f"invalid parameter `{name}` = {count}: must be at most {_INT64_MAX}"
        )
    return count
