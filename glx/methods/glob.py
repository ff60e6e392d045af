"""Glob: global and local explorations (paper Algorithm 1)."""

from __future__ import annotations

import torch

from glx.methods.base import Proposal
from glx.methods.planned import GlobalLocalMethod
from glx.models.base import DynamicsModel
from glx.systems.base import System


class Glob(GlobalLocalMethod):
    """Algorithm 1: ``z*`` by eq. 12, steer ``M`` steps (eq. 14), ``x_{M+1}`` by eq. 15,
    then explore ``T`` steps (eq. 16).

    Executes ``M + 1 + T`` actions: ``u_0..u_{M-1}, u*, u_{M+1}..u_{M+T}`` (Table 1:
    ``M = rollout_length - 1 - T``).
    """

    label, family, order = "glob", "global-local", 3
    in_paper = True
    EXTRA = 1  # u*

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        x_star, u_star, point = self.informative_point(model, system, generator)
        steer, reach = self.steer(model, system, x_star, self.M, generator)
        head = torch.cat([steer, u_star[None]])
        with torch.no_grad():  # eq. 15: x_{M+1} under the model
            states, _ = model.mean_rollout(system.features(system.x0)[None], head[None],
                                           variance=False)
        _, local, traj = self.informative_trajectory(model, system, self.T, generator,
                                                     f0=states[0, -1])
        return Proposal(actions=torch.cat([head, local]), target=x_star,
                        info={**point.summary("point"), **reach.summary("steer"),
                              **traj.summary("trajectory"), "entropy_target": -point.fval},
                        segment_start=self.M,
                        planned=self.rollout_of(model, states[0, -1], local))
