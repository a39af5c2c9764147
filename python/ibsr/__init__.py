"""ibsr: reinforcement learning of mobile-robot navigation in unknown environments.

Tabular learners (Q-SR, TOSL-QBIASSR, TOSL-iBSR), a rapier2d simulator of a Pioneer 3-DX
with 16 sonar cones, and Gymnasium environments over it. The algorithms run in Rust
(``ibsr._core``); this package re-exports them and adds the Gymnasium layer.
"""

from ibsr._core import (
    ActionOutOfRangeError,
    ConfigError,
    EnvError,
    IbsrError,
    InvalidFeaturesError,
    InvalidParameterError,
    PersistError,
    QLearning,
    SceneError,
    ShapeMismatchError,
    StateOutOfRangeError,
    StateSpace,
    StateSpaceSizeError,
    TrueOnlineSarsa,
    __version__,
    boltzmann,
)

__all__ = [
    "ActionOutOfRangeError",
    "ConfigError",
    "EnvError",
    "IbsrError",
    "InvalidFeaturesError",
    "InvalidParameterError",
    "PersistError",
    "QLearning",
    "SceneError",
    "ShapeMismatchError",
    "StateOutOfRangeError",
    "StateSpace",
    "StateSpaceSizeError",
    "TrueOnlineSarsa",
    "__version__",
    "boltzmann",
]
