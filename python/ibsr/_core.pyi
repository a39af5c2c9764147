"""Typed stubs of the compiled module ``ibsr._core`` (kept exact: ``make stubtest``)."""

import os
from collections.abc import Callable, Sequence
from typing import Any, ClassVar, Literal, TypeAlias, final

import numpy as np
import numpy.typing as npt

_ArrayLike: TypeAlias = npt.ArrayLike
_FloatArray: TypeAlias = npt.NDArray[np.float64]
_Frame: TypeAlias = npt.NDArray[np.uint8]
# Literal names for completion; any str is accepted and validated at run time.
_GoalMode: TypeAlias = Literal["latch", "restart", "continue"] | str

__all__ = [
    "LIMITS",
    "ActionOutOfRangeError",
    "Agent",
    "BusyError",
    "CancelToken",
    "CancelledError",
    "ConfigError",
    "EnvError",
    "IbsrError",
    "InvalidFeaturesError",
    "InvalidParameterError",
    "InvalidTypeError",
    "PersistError",
    "QLearning",
    "Scene",
    "SceneError",
    "ShapeMismatchError",
    "StateOutOfRangeError",
    "StateSpace",
    "StateSpaceSizeError",
    "Task",
    "TrueOnlineSarsa",
    "VecTask",
    "__version__",
    "boltzmann",
    "run_experiment",
]

__version__: str
#: The largest sizes the API accepts: runs, episodes, steps, steps_per_run, threads.
LIMITS: dict[str, int]

class IbsrError(Exception):
    """Base class of every error raised by ibsr."""

class InvalidParameterError(IbsrError, ValueError): ...
class InvalidTypeError(InvalidParameterError, TypeError): ...
class StateOutOfRangeError(IbsrError, ValueError): ...
class ActionOutOfRangeError(IbsrError, ValueError): ...
class InvalidFeaturesError(IbsrError, ValueError): ...
class StateSpaceSizeError(IbsrError, ValueError): ...
class ShapeMismatchError(IbsrError, ValueError): ...
class ConfigError(IbsrError, ValueError): ...
class SceneError(IbsrError, ValueError): ...
class EnvError(IbsrError): ...
class PersistError(IbsrError): ...
class BusyError(IbsrError, RuntimeError): ...
class CancelledError(IbsrError): ...

@final
class CancelToken:
    """Stops the runs of the ``run_experiment`` calls it is passed to (``cancel=``)."""

    def __new__(cls) -> CancelToken: ...
    def cancel(self) -> None: ...
    @property
    def cancelled(self) -> bool: ...

@final
class StateSpace:
    """A state space of n discrete input variables with sizes k_1..k_n (first fastest)."""

    def __new__(cls, sizes: Sequence[int]) -> StateSpace: ...
    @property
    def n_states(self) -> int: ...
    @property
    def n_inputs(self) -> int: ...
    @property
    def sizes(self) -> tuple[int, ...]: ...
    def index(self, features: Sequence[int]) -> int: ...
    def features(self, index: int) -> tuple[int, ...]: ...
    def bias(self, q: _ArrayLike, state: int) -> _FloatArray: ...
    def __len__(self) -> int: ...
    def __eq__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

@final
class QLearning:
    """Tabular Q-learning; ``update`` ignores ``next_action`` (off-policy)."""

    def __new__(
        cls,
        n_states: int,
        n_actions: int,
        *,
        alpha: float = 0.1,
        gamma: float = 0.9,
        q0: _ArrayLike | None = None,
    ) -> QLearning: ...
    def update(
        self,
        state: int,
        action: int,
        reward: float,
        next_state: int,
        next_action: int,
        terminal: bool,
    ) -> None: ...
    def end_episode(self) -> None: ...
    @property
    def q(self) -> _FloatArray: ...
    @q.setter
    def q(self, value: _ArrayLike) -> None: ...
    @property
    def n_states(self) -> int: ...
    @property
    def n_actions(self) -> int: ...
    @property
    def alpha(self) -> float: ...
    @property
    def gamma(self) -> float: ...

@final
class TrueOnlineSarsa:
    """Tabular true online Sarsa(lambda) with exact dutch traces (optionally truncated)."""

    def __new__(
        cls,
        n_states: int,
        n_actions: int,
        *,
        alpha: float = 0.1,
        gamma: float = 0.9,
        lam: float = 0.9,
        q0: _ArrayLike | None = None,
        trace_mode: Literal["exact", "truncated"] | str = "exact",
        max_states: int = 21,
        min_trace: float = 0.01,
    ) -> TrueOnlineSarsa: ...
    def update(
        self,
        state: int,
        action: int,
        reward: float,
        next_state: int,
        next_action: int,
        terminal: bool,
    ) -> None: ...
    def end_episode(self) -> None: ...
    def trace(self, state: int, action: int) -> float: ...
    @property
    def q(self) -> _FloatArray: ...
    @q.setter
    def q(self, value: _ArrayLike) -> None: ...
    @property
    def n_active_traces(self) -> int: ...
    @property
    def n_states(self) -> int: ...
    @property
    def n_actions(self) -> int: ...
    @property
    def alpha(self) -> float: ...
    @property
    def gamma(self) -> float: ...
    @property
    def lam(self) -> float: ...
    @property
    def trace_mode(self) -> Literal["exact", "truncated"]: ...

def boltzmann(z: _ArrayLike, temperature: float) -> _FloatArray:
    """Boltzmann (softmax) probabilities of scores ``z`` at ``temperature`` (0: greedy)."""

_AgentName: TypeAlias = (
    Literal[
        "q-sr",
        "tosl-qbiassr",
        "tosl-ibsr",
        "tosl-ibsr-paper",
        "tosl-ibsr-signfix",
        "tosl-ibsr-alpha0",
        "tosl-ibsr-alpha0-argmax",
        "q-ibsr",
        "tosl-sr",
        "tosl-ibsr-noqbias",
        "tosl-ibsr-noanneal",
    ]
    | str
)
_RunDict: TypeAlias = dict[str, Any]

@final
class Agent:
    """A tabular learner plus its action selector, built by preset name with overrides."""

    def __new__(
        cls,
        name_or_config: _AgentName | dict[str, Any],
        space_or_env: StateSpace | Task | Any,
        *,
        n_actions: int | None = None,
        seed: int = 0,
        **overrides: Any,
    ) -> Agent: ...
    @staticmethod
    def presets() -> list[str]: ...
    @staticmethod
    def preset_config(name: str) -> dict[str, Any]: ...
    def begin_episode(self) -> None: ...
    def end_trajectory(self) -> None: ...
    def act(self, state: int, heuristic: _ArrayLike | None = None) -> int: ...
    def learn(
        self,
        state: int,
        action: int,
        reward: float,
        next_state: int,
        next_action: int,
        terminal: bool,
    ) -> None: ...
    def train(
        self,
        env: Task | Any,
        episodes: int = 6,
        steps: int = 3600,
        seed: int = 0,
        goal_mode: _GoalMode = "latch",
        *,
        latch_steps: int = 5,
        record_trajectory: bool = False,
        measure_time: bool = True,
    ) -> _RunDict: ...
    def evaluate(
        self,
        env: Task | Any,
        episodes: int = 1,
        steps: int = 3600,
        seed: int = 0,
        *,
        policy: Literal["agent", "greedy"] | str = "agent",
    ) -> dict[str, Any]: ...
    @property
    def q(self) -> _FloatArray: ...
    def bias(self, state: int) -> _FloatArray: ...
    @property
    def temperature(self) -> float: ...
    @property
    def config(self) -> dict[str, Any]: ...
    @property
    def name(self) -> str: ...
    @property
    def state_space(self) -> StateSpace: ...
    @property
    def n_actions(self) -> int: ...
    def save(self, path: str | os.PathLike[str]) -> None: ...
    @staticmethod
    def load(path: str | os.PathLike[str]) -> Agent: ...
    def to_bytes(self) -> bytes: ...
    @staticmethod
    def from_bytes(data: bytes | bytearray) -> Agent: ...
    def __reduce__(self) -> tuple[Any, tuple[bytes]]: ...

@final
class Scene:
    """Area, walls and obstacles, start pose and goal (metres, origin bottom-left)."""

    @staticmethod
    def builtin(name: str) -> Scene: ...
    @staticmethod
    def builtin_names() -> list[str]: ...
    @staticmethod
    def load(path: str | os.PathLike[str]) -> Scene: ...
    @staticmethod
    def from_toml(text: str, origin: str = "<string>") -> Scene: ...
    @staticmethod
    def resolve(name_or_path: str) -> Scene: ...
    @staticmethod
    def generate(
        kind: Literal["scatter", "maze", "office"] | str,
        width: float,
        height: float,
        density: float,
        seed: int = 0,
        *,
        cell_size: float = 0.5,
        reserve_route: bool = True,
        movers: int = 0,
        mover_speed: float = 0.4,
    ) -> Scene: ...
    @staticmethod
    def generated_kinds() -> list[str]: ...
    @staticmethod
    def from_ros_map(
        yaml_path: str | os.PathLike[str],
        *,
        start: Sequence[float],
        goal: tuple[float, float],
        goal_radius: float = 0.5,
        cell_size: float = 0.5,
        name: str = "ros_map",
        unknown_is_occupied: bool = True,
    ) -> Scene: ...
    def to_toml(self) -> str: ...
    def save(self, path: str | os.PathLike[str]) -> None: ...
    def render(
        self,
        *,
        robot: Sequence[float] | None = None,
        sonar: _ArrayLike | None = None,
        trajectory: _ArrayLike | None = None,
        pixels_per_metre: float | None = None,
        margin: int = 12,
        show_cells: bool = True,
        show_start: bool = True,
        time: float = 0.0,
    ) -> _Frame:
        """The scene (and optional robot, sonar cones, trajectory) as an RGB uint8 frame."""
    def save_png(
        self,
        path: str | os.PathLike[str],
        *,
        robot: Sequence[float] | None = None,
        sonar: _ArrayLike | None = None,
        trajectory: _ArrayLike | None = None,
        pixels_per_metre: float | None = None,
        margin: int = 12,
        show_cells: bool = True,
        show_start: bool = True,
        time: float = 0.0,
    ) -> None:
        """Writes ``render(...)`` as a PNG file, atomically (e.g. a run's trajectory)."""
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def width(self) -> float: ...
    @property
    def height(self) -> float: ...
    @property
    def cell_size(self) -> float: ...
    @property
    def enclosed(self) -> bool: ...
    @property
    def start(self) -> tuple[float, float, float]: ...
    @property
    def goal(self) -> tuple[float, float, float]: ...
    @property
    def obstacles(self) -> list[dict[str, Any]]: ...
    @property
    def movers(self) -> list[dict[str, Any]]:
        """Moving obstacles: shape and size, waypoints, speed, mode (loop/bounce), phase."""
    def mover_positions(self, t: float) -> list[tuple[float, float]]:
        """Every mover's centre at simulated time ``t`` (s), in the order of ``movers``."""
    @property
    def colliders(self) -> list[dict[str, Any]]: ...
    @property
    def grid_shape(self) -> tuple[int, int]: ...
    def __eq__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]
    def __reduce__(self) -> tuple[Any, tuple[str, str]]: ...
    def __copy__(self) -> Scene: ...
    def __deepcopy__(self, memo: Any, /) -> Scene: ...

@final
class Task:
    """A navigation task: reset/step from Python, or trained on in Rust."""

    def __new__(
        cls,
        scene: Scene | str | os.PathLike[str] | None = None,
        task: Literal["grid", "wheels", "gridworld"] | str = "grid",
        params: dict[str, Any] | None = None,
    ) -> Task: ...
    @staticmethod
    def kinds() -> list[str]: ...
    @staticmethod
    def gridworld(text: str, cell_size: float = 0.5, reward: float = 10.0) -> Task: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...
    @property
    def kind(self) -> Literal["gridworld", "grid", "wheels"]: ...
    @property
    def state_space(self) -> StateSpace: ...
    @property
    def n_states(self) -> int: ...
    @property
    def n_actions(self) -> int: ...
    def reset(self, seed: int) -> int: ...
    def step(self, action: int) -> tuple[int, float, bool, bool, bool]: ...
    def heuristic(self) -> _FloatArray: ...
    def optimal_moves(self) -> int | None:
        """The least number of moves from the start to the goal on the task's own cell graph
        (None: unreachable); the wheels task raises ``InvalidParameterError``."""
    @property
    def position(self) -> tuple[float, float]: ...
    @property
    def pose(self) -> tuple[float, float, float] | None: ...
    @property
    def estimated_pose(self) -> tuple[float, float, float] | None: ...
    @property
    def localisation_errors(self) -> _FloatArray: ...
    def render(
        self,
        *,
        pixels_per_metre: float | None = None,
        margin: int = 12,
        show_cells: bool = True,
        show_start: bool = True,
    ) -> _Frame: ...
    def sonar(self) -> _FloatArray | None: ...
    @property
    def trajectory(self) -> _FloatArray: ...
    @property
    def action_names(self) -> list[str]: ...
    @property
    def scene(self) -> Scene | None: ...
    @property
    def config(self) -> dict[str, Any]: ...

@final
class VecTask:
    """``num_envs`` tasks stepped as one batch across cores (``ibsr.vector``'s engine).

    ``reset`` returns new arrays of observations (int64 (N,)) and heuristics (float64
    (N, n_actions)); ``step`` new observations, rewards (float64), terminated / truncated
    (bool) and heuristics, and the number of episodes that ended. A sub-task whose
    episode ended is reset by the next step with its ``reset_seeds`` entry.
    """

    def __new__(
        cls,
        num_envs: int,
        scene: Scene | str | os.PathLike[str] | None = None,
        task: Literal["grid", "wheels", "gridworld"] | str = "grid",
        params: dict[str, Any] | None = None,
        max_episode_steps: int | None = None,
    ) -> VecTask: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def n_actions(self) -> int: ...
    @property
    def n_states(self) -> int: ...
    @property
    def state_space(self) -> StateSpace: ...
    @property
    def max_episode_steps(self) -> int | None: ...
    def reset(self, seeds: npt.NDArray[np.uint64]) -> tuple[npt.NDArray[np.int64], _FloatArray]: ...
    def step(
        self, actions: npt.NDArray[np.int64], reset_seeds: npt.NDArray[np.uint64]
    ) -> tuple[
        tuple[
            npt.NDArray[np.int64],
            _FloatArray,
            npt.NDArray[np.bool_],
            npt.NDArray[np.bool_],
            _FloatArray,
        ],
        int,
    ]: ...
    def render(
        self,
        index: int,
        *,
        pixels_per_metre: float | None = None,
        margin: int = 12,
        show_cells: bool = True,
        show_start: bool = True,
    ) -> _Frame: ...

def run_experiment(
    scene: Scene | str | os.PathLike[str],
    task: str,
    agent: str,
    agent_params: dict[str, Any] | None = None,
    *,
    n_runs: int,
    seed: int,
    episodes: int = 6,
    steps: int = 3600,
    goal_mode: _GoalMode = "latch",
    task_params: dict[str, Any] | None = None,
    threads: int | None = None,
    record_trajectory: bool = True,
    progress: Callable[[int], object] | None = None,
    first_run: int = 0,
    latch_steps: int = 5,
    cancel: CancelToken | None = None,
) -> list[_RunDict]:
    """Independent seeded runs in parallel in Rust (GIL released); one dict per run.

    Run i uses seeds derived from (``seed``, i); ``first_run = k`` runs runs k..k + n_runs
    of the batch, each with its own seeds (a chunk of a longer study). The ``"latch"`` goal
    mode stops after more than ``latch_steps`` consecutive goal steps (5: the reference
    framework; 0: at the first arrival).

    Keys of each dict: ``rewards``, ``average_reward`` (episodes, steps) float64;
    ``reached_goal`` (episodes,) bool; ``first_goal_step`` (episodes,) int64 (-1: never);
    ``collisions``, ``traps``, ``goal_steps``, ``learning_steps`` (episodes,) int64;
    ``path_length``, ``total_reward``, ``final_average_reward`` (episodes,) float64;
    ``localisation_error`` (episodes,) float64, the mean per step, only for a task whose
    ``pose_source`` is not ``truth``;
    ``trajectory`` (episodes, steps + 1, 2) float64 when recorded (row k: the position after
    k steps; back at the start after a restart); ``cpu_learner_s``,
    ``cpu_env_s``, ``cpu_total_s`` float (CPU time of the run's thread, s) and
    ``wall_learner_s``, ``wall_env_s``, ``wall_total_s`` float (wall time, s); ``steps`` int;
    ``seed`` int; ``agent`` str.
    """
