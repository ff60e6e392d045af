"""Glob: global and local explorations (paper Algorithm 1)."""

from __future__ import annotations

import torch
from torch import Tensor

from glx.methods.base import Proposal, Replan
from glx.methods.planned import GlobalLocalMethod
from glx.models.base import DynamicsModel
from glx.systems.base import System


class Glob(GlobalLocalMethod):
    """Algorithm 1: ``z*`` by eq. 12, steer ``M`` steps (eq. 14), ``x_{M+1}`` by eq. 15,
    then explore ``T`` steps (eq. 16).

    Executes ``M + 1 + T`` actions: ``u_0..u_{M-1}, u*, u_{M+1}..u_{M+T}`` (Table 1:
    ``M = rollout_length - 1 - T``). Re-planned from an observed state (closed loop): in
    the steering phase it keeps ``x*`` and ``u*``, steers again over the steering steps
    left and plans the local phase anew from the predicted ``x_{M+1}``; in the local
    phase it plans eq. 16 anew from the observed state over the steps left.
    """

    label, family, order = "glob", "global-local", 3
    in_paper = True
    EXTRA = 1  # u*

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        x_star, u_star, point = self.informative_point(model, system, generator)
        proposal = self._steer_then_explore(model, system, generator, x_star, u_star,
                                            system.features(system.x0), self.M)
        return Proposal(actions=proposal.actions, target=x_star,
                        info={**point.summary("point"), **proposal.info,
                              "entropy_target": -point.fval},
                        segment_start=self.M, planned=proposal.planned)

    def _steer_then_explore(self, model: DynamicsModel, system: System,
                            generator: torch.Generator, x_star: Tensor, u_star: Tensor,
                            f0: Tensor, steps: int) -> Proposal:
        """Steer to ``x_star`` in ``steps`` (eq. 14), apply ``u*``, predict ``x_{M+1}``
        (eq. 15) and explore ``T`` steps from it (eq. 16)."""
        info = {}
        head = u_star[None]
        if steps:
            steer, reach = self.steer(model, system, x_star, steps, generator, f0=f0)
            head, info = torch.cat([steer, head]), reach.summary("steer")
        with torch.no_grad():  # eq. 15: x_{M+1} under the model
            states, _ = model.mean_rollout(f0[None], head[None], variance=False)
        _, local, traj = self.informative_trajectory(model, system, self.T, generator,
                                                     f0=states[0, -1])
        return Proposal(actions=torch.cat([head, local]), target=x_star,
                        info={**info, **traj.summary("trajectory")}, segment_start=steps,
                        planned=self.rollout_of(model, states[0, -1], local))

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        f, step = system.features(situation.state), situation.step
        opening = situation.opening
        if step <= self.M:  # still to steer (or to apply u*): keep x* and u*
            return self._steer_then_explore(model, system, generator, opening.target,
                                            opening.actions[self.M], f, self.M - step)
        _, local, traj = self.informative_trajectory(model, system, situation.steps_left,
                                                     generator, f0=f)
        return Proposal(actions=local, target=opening.target, info=traj.summary("trajectory"),
                        segment_start=0, planned=self.rollout_of(model, f, local))
