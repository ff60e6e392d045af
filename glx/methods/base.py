"""The ``Method`` base: proposes the action sequence to execute in one iteration."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import torch
from torch import Tensor

from glx.models.base import DynamicsModel
from glx.systems.base import System


@dataclass(frozen=True)
class Proposal:
    """What a method proposes for one iteration.

    Attributes:
        actions: the action sequence to apply from ``x0``, `H x d_u`.
        target: the state the method steers to (x* or x̄0) in system coordinates,
            `d_x`, or ``None``.
        info: scalars to log under ``plan/`` (objective values, iterations, times).
    """

    actions: Tensor
    target: Tensor | None = None
    info: dict[str, float] = field(default_factory=dict)


class Method(ABC):
    """An exploration method (paper §III).

    Contract: ``propose`` gets the model fitted on all data so far and returns
    exactly ``n_actions`` actions within the system's bounds, to be applied from
    ``x0``; every method on a system executes the same number (Table 1).
    """

    @property
    @abstractmethod
    def n_actions(self) -> int:
        """Actions executed per iteration."""

    @abstractmethod
    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        """Plan one iteration's actions."""
