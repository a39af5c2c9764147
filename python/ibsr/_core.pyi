"""Typed stubs of the compiled module ``ibsr._core`` (kept exact: ``make stubtest``)."""

from collections.abc import Sequence
from typing import ClassVar, Literal, TypeAlias, final

import numpy as np
import numpy.typing as npt

_ArrayLike: TypeAlias = npt.ArrayLike
_FloatArray: TypeAlias = npt.NDArray[np.float64]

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

__version__: str

class IbsrError(Exception):
    """Base class of every error raised by ibsr."""

class InvalidParameterError(IbsrError, ValueError): ...
class StateOutOfRangeError(IbsrError, ValueError): ...
class ActionOutOfRangeError(IbsrError, ValueError): ...
class InvalidFeaturesError(IbsrError, ValueError): ...
class StateSpaceSizeError(IbsrError, ValueError): ...
class ShapeMismatchError(IbsrError, ValueError): ...
class ConfigError(IbsrError, ValueError): ...
class SceneError(IbsrError, ValueError): ...
class EnvError(IbsrError): ...
class PersistError(IbsrError): ...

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
    def features(self, state: int) -> tuple[int, ...]: ...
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
        trace_mode: Literal["exact", "truncated"] = "exact",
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
