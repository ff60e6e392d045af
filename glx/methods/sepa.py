"""Sepa: separated search and control (paper §III.A.1, after Buisson-Fenet et al.)."""

from __future__ import annotations

import torch

from glx.methods.base import Proposal, Replan, derived_horizon
from glx.methods.planned import PlannedMethod, Weight
from glx.models.base import DynamicsModel
from glx.planning.base import Planner
from glx.systems.base import System


class Sepa(PlannedMethod):
    """Find ``z* = (x*, u*)`` by eq. 10, steer to ``x*`` in ``M`` steps (eq. 14 form), apply ``u*``.

    Executes ``M + 1`` actions (Table 1: ``M = rollout_length - 1``). Re-planned from an
    observed state (closed loop), it keeps its target ``x*`` and ``u*`` and steers again
    over the steps left (a shrinking horizon).
    """

    label, family, order = "sepa", "separate", 1
    in_paper = True

    def __init__(self, *, rollout_length: int, planner: Planner, M: int | None = None,
                 Q: Weight = 1.0, R: Weight = 0.01, Q_T: Weight = 10.0,
                 noise_floor: float = 0.0) -> None:
        super().__init__(rollout_length=rollout_length, planner=planner, Q=Q, R=R, Q_T=Q_T,
                         noise_floor=noise_floor)
        self.M = derived_horizon("M", M, rollout_length - 1,
                                 f"rollout_length - 1 = {rollout_length - 1}")

    def resolved_settings(self) -> dict[str, int]:
        return {"M": self.M}

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        x_star, u_star, point = self.informative_point(model, system, generator)
        steer, reach = self.steer(model, system, x_star, self.M, generator)
        return Proposal(actions=torch.cat([steer, u_star[None]]), target=x_star,
                        info={**point.summary("point"), **reach.summary("steer"),
                              "entropy_target": -point.fval},
                        segment_start=self.M, planned=system.features(x_star)[None])

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        opening, left = situation.opening, situation.steps_left
        u_star = opening.actions[-1:]
        if left == 1:
            return Proposal(actions=u_star, target=opening.target)
        steer, reach = self.steer(model, system, opening.target, left - 1, generator,
                                  f0=system.features(situation.state))
        return Proposal(actions=torch.cat([steer, u_star]), target=opening.target,
                        info=reach.summary("steer"), segment_start=left - 1)
