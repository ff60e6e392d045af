"""iGlob: improved global and local explorations (paper Algorithm 2)."""

from __future__ import annotations

import torch

from glx.methods.base import Proposal
from glx.methods.planned import GlobalLocalMethod
from glx.models.base import DynamicsModel
from glx.systems.base import System


class IGlob(GlobalLocalMethod):
    """Algorithm 2: ``(x̄0, ū_0..ū_{T-1})`` by eq. 17, then steer to ``x̄0`` in ``M``
    steps (eq. 18).

    Executes ``M + T`` actions: ``u_0..u_{M-1}, ū_0..ū_{T-1}`` (Table 1:
    ``M = rollout_length - T``).
    """

    label, family, order = "iglob", "global-local", 4
    in_paper = True

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        x_bar, local, traj = self.informative_trajectory(model, system, self.T, generator)
        steer, reach = self.steer(model, system, x_bar, self.M, generator)
        return Proposal(actions=torch.cat([steer, local]), target=x_bar,
                        info={**traj.summary("trajectory"), **reach.summary("steer"),
                              "entropy_local": -traj.fval}, segment_start=self.M,
                        planned=self.rollout_of(model, system.features(x_bar), local))
