"""True dynamics: the ``System`` base, the cart-pole, MuJoCo (MJCF) systems and a toy.

The public names load on first use (PEP 562): ``glx.systems.dmc.supported_tasks``
(``system.task=list``) then imports neither torch nor the systems, about a second
of its under-3-second budget.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from glx.systems.base import System
    from glx.systems.cartpole import CartPole
    from glx.systems.joints import JointStateSystem, JointTask, MujocoSystem
    from glx.systems.mjcf import DmcSystem, MjcfSystem
    from glx.systems.physics import MujocoSim
    from glx.systems.reacher import Reacher2
    from glx.systems.toy import DoubleIntegrator

_HOMES = {"System": "base", "CartPole": "cartpole", "JointStateSystem": "joints",
          "JointTask": "joints", "MujocoSystem": "joints", "DmcSystem": "mjcf",
          "MjcfSystem": "mjcf", "MujocoSim": "physics", "Reacher2": "reacher",
          "DoubleIntegrator": "toy"}
__all__ = ["CartPole", "DmcSystem", "DoubleIntegrator", "JointStateSystem", "JointTask",
           "MjcfSystem", "MujocoSim", "MujocoSystem", "Reacher2", "System"]


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        return getattr(import_module(f"glx.systems.{_HOMES[name]}"), name)
    raise AttributeError(f"module 'glx.systems' has no attribute {name!r}")
