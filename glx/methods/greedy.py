"""Greedy: one step at a time, the action whose next prediction is most uncertain."""

from __future__ import annotations

import torch
from torch import Tensor

from glx.methods.base import Proposal, Replan
from glx.methods.planned import PlannedMethod
from glx.models.base import DynamicsModel
from glx.planning.base import Planner
from glx.planning.baselines import log_variance_share
from glx.systems.base import System


class Greedy(PlannedMethod):
    """Greedy uncertainty sampling (Buisson-Fenet, Solowjow & Trimpe, L4DC 2020).

    At every step, from the observed state ``x_t``, the action maximising the next
    prediction's variance share ``sum_j var_j(x_t, u) / prior_j``
    (``glx.planning.baselines.variance_share`` over one step, maximised through its log),
    under the model
    conditioned on every transition the iteration has seen so far (hyperparameters held
    until the iteration's refit). Closed loop by nature: it re-plans every step
    (``replan_every = 1``, whatever ``execution.replan_every`` says). A proposal holds the
    greedy action for the steps left, which the next step's re-plan replaces.

    Args:
        rollout_length: actions per iteration.
        planner: the optimiser of the one-step problem (over the action bounds).
    """

    label, family, order = "greedy", "information", 7
    from_field = True
    replan_every = 1

    def __init__(self, *, rollout_length: int, planner: Planner,
                 noise_floor: float = 0.0) -> None:
        super().__init__(rollout_length=rollout_length, planner=planner,
                         noise_floor=noise_floor)

    def _next(self, model: DynamicsModel, system: System, f: Tensor, steps: int,
              generator: torch.Generator) -> Proposal:
        def objective(u: Tensor) -> Tensor:
            return -log_variance_share(model, f.expand(len(u), -1), u[:, None, :])

        res = self.planner.minimize(objective, system.u_min, system.u_max, generator)
        return Proposal(actions=res.x[None].expand(steps, -1).clone(),
                        info=res.summary("greedy"), segment_start=0)

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        return self._next(model, system, system.features(system.x0), self.rollout_length,
                          generator)

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        return self._next(model, system, system.features(situation.state),
                          situation.steps_left, generator)
