"""iGlob: improved global and local explorations (paper Algorithm 2)."""

from __future__ import annotations

import torch

from glx.methods.base import Proposal, Replan
from glx.methods.planned import GlobalLocalMethod
from glx.models.base import DynamicsModel
from glx.systems.base import System


class IGlob(GlobalLocalMethod):
    """Algorithm 2: ``(x̄0, ū_0..ū_{T-1})`` by eq. 17, then steer to ``x̄0`` in ``M``
    steps (eq. 18).

    Executes ``M + T`` actions: ``u_0..u_{M-1}, ū_0..ū_{T-1}`` (Table 1:
    ``M = rollout_length - T``). Re-planned from an observed state (closed loop): in the
    steering phase it keeps ``x̄0`` and ``ū`` and steers again over the steering steps
    left; in the local phase it plans the entropy sum anew from the observed state over
    the steps left (eq. 16's form), since ``ū`` was planned from ``x̄0``, not from there.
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

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        f, step, opening = system.features(situation.state), situation.step, situation.opening
        if step < self.M:  # still to steer: keep x̄0 and its local actions
            local = opening.actions[self.M:]
            steer, reach = self.steer(model, system, opening.target, self.M - step,
                                      generator, f0=f)
            return Proposal(actions=torch.cat([steer, local]), target=opening.target,
                            info=reach.summary("steer"), segment_start=self.M - step,
                            planned=opening.planned)
        _, local, traj = self.informative_trajectory(model, system, situation.steps_left,
                                                     generator, f0=f)
        return Proposal(actions=local, target=opening.target, info=traj.summary("trajectory"),
                        segment_start=0, planned=self.rollout_of(model, f, local))
