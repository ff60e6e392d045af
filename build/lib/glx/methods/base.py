"""The ``Method`` base: proposes the action sequence to execute in one iteration."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import torch
from torch import Tensor

from glx.models.base import DynamicsModel
from glx.systems.base import System


def check_horizon(name: str, value: int, minimum: int = 1) -> int:
    """``value`` as an int, or a ``ValueError`` naming ``method.<name>`` and the minimum."""
    if int(value) < minimum:
        raise ValueError(f"method.{name} must be an integer >= {minimum}, got {value}")
    return int(value)


@dataclass(frozen=True)
class Proposal:
    """What a method proposes for one iteration.

    Attributes:
        actions: the action sequence to apply from ``x0``, `rollout_length x d_u`.
        target: the state the method steers to (x* or x̄0) in system coordinates,
            `d_x`, or ``None``.
        info: what to log under ``plan/``: scalars (objective values, iterations,
            times; also in TensorBoard) and per-restart lists (``metrics.jsonl`` only).
    """

    actions: Tensor
    target: Tensor | None = None
    info: dict[str, float | list[float]] = field(default_factory=dict)


class Method(ABC):
    """An exploration method (paper §III).

    **What a method receives.** The run builds it as ``instantiate(cfg.method)``:
    only the keys of its own config, ``conf/method/<name>.yaml`` (its horizons,
    interpolated from the system's ``horizons.<name>`` entry of Table 1, and its
    weights). A method that plans names its planner there (``planner: ${planner}``,
    see ``PlannedMethod``); the run passes nothing else.

    **What it does.** ``propose`` gets the model fitted on all data so far and
    returns exactly ``rollout_length`` actions within the system's bounds, to be
    applied from ``x0``. Every method on a system executes the same number
    (Table 1); the run refuses a method whose ``rollout_length`` differs from the
    config's before any work.
    """

    @property
    @abstractmethod
    def rollout_length(self) -> int:
        """Actions executed per iteration."""

    @abstractmethod
    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        """Plan one iteration's actions; ``generator`` drives any randomness."""
