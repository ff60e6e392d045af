"""True dynamics: the ``System`` base and the paper's systems."""

from glx.systems.base import System
from glx.systems.cartpole import CartPole

__all__ = ["CartPole", "System"]
