"""Uniform random exploration: the baseline that needs no model."""

from __future__ import annotations

import torch

from glx.methods.base import Method, Proposal
from glx.models.base import DynamicsModel
from glx.systems.base import System


class Random(Method):
    """Actions drawn uniformly from the action bounds, ignoring the model.

    Args:
        horizon: actions per iteration (Table 1's per-iteration sample count).
    """

    def __init__(self, *, horizon: int, planner=None) -> None:
        if int(horizon) < 1:
            raise ValueError(f"method.horizon must be >= 1, got {horizon}")
        self.horizon = int(horizon)

    @property
    def n_actions(self) -> int:
        return self.horizon

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        return Proposal(actions=system.sample_actions(self.horizon, generator))
