"""True dynamics: the ``System`` base, the cart-pole and MuJoCo (MJCF) systems."""

from glx.systems.base import System
from glx.systems.cartpole import CartPole
from glx.systems.dmc import DmcSystem
from glx.systems.mjcf import MjcfSystem, MujocoSim, MujocoSystem
from glx.systems.reacher import Reacher2

__all__ = ["CartPole", "DmcSystem", "MjcfSystem", "MujocoSim", "MujocoSystem", "Reacher2",
           "System"]
