"""Info: informative control trajectory (paper §III.A.2, eq. 11)."""

from __future__ import annotations

import torch

from glx.methods.base import Proposal, check_horizon
from glx.methods.planned import PlannedMethod
from glx.models.base import DynamicsModel
from glx.planning.base import Planner
from glx.systems.base import System


class Info(PlannedMethod):
    """Maximise the entropy sum along a ``T``-step mean rollout from ``x0`` (eq. 11).

    Executes ``T`` actions.
    """

    label, family, order = "info", "information", 2

    def __init__(self, *, T: int, planner: Planner) -> None:
        super().__init__(planner=planner)
        self.T = check_horizon("T", T)

    @property
    def rollout_length(self) -> int:
        return self.T

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        f0 = system.features(system.x0)
        _, actions, res = self.informative_trajectory(model, system, self.T, generator, f0=f0)
        return Proposal(actions=actions, info=res.summary("trajectory"))
