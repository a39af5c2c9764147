"""ibsr: reinforcement learning of mobile-robot navigation in unknown environments.

Tabular learners (Q-SR, TOSL-QBIASSR, TOSL-iBSR), a rapier2d simulator of a Pioneer 3-DX
with 16 sonar cones, and Gymnasium environments over it. The algorithms run in Rust
(``ibsr._core``); this package re-exports them and adds the Gymnasium layer.
"""

from ibsr._core import (
    ActionOutOfRangeError,
    Agent,
    BusyError,
    CancelledError,
    CancelToken,
    ConfigError,
    EnvError,
    IbsrError,
    InvalidFeaturesError,
    InvalidParameterError,
    InvalidTypeError,
    PersistError,
    QLearning,
    Scene,
    SceneError,
    ShapeMismatchError,
    StateOutOfRangeError,
    StateSpace,
    StateSpaceSizeError,
    Task,
    TrueOnlineSarsa,
    __version__,
    boltzmann,
    run_experiment,
)
from ibsr.envs import NavigationEnv, register_envs

register_envs()

__all__ = [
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
    "NavigationEnv",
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
    "__version__",
    "boltzmann",
    "run_experiment",
]
