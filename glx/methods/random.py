"""Uniform random exploration: the baseline that needs no model."""

from __future__ import annotations

import torch

from glx.methods.base import Method, Proposal, Replan
from glx.models.base import DynamicsModel
from glx.systems.base import System


class Random(Method):
    """Actions drawn uniformly from the action bounds, ignoring the model.

    Args:
        rollout_length: actions per iteration (Table 1's per-iteration sample count).
    """

    label, family, order = "random", "baseline", 0

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        return Proposal(actions=system.sample_actions(self.rollout_length, generator))

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        return Proposal(actions=system.sample_actions(situation.steps_left, generator))
