"""ibsr: reinforcement learning of mobile-robot navigation in unknown environments."""

from ibsr._core import __version__

__all__ = ["__version__"]
