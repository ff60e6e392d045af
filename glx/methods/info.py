"""Info: informative control trajectory (paper §III.A.2, eq. 11)."""

from __future__ import annotations

import torch

from glx.methods.base import Proposal, Replan, derived_horizon
from glx.methods.planned import PlannedMethod
from glx.models.base import DynamicsModel
from glx.planning.base import Planner
from glx.planning.objectives import segment_objective
from glx.systems.base import System


class Info(PlannedMethod):
    """Maximise the entropy sum along a ``T``-step mean rollout from ``x0`` (eq. 11).

    Executes ``T = rollout_length`` actions (Table 1). ``objective="logdet"`` maximises
    the trajectory's joint information instead (``glx.planning.trajectory_information``):
    the entropy sum counts correlated points of a lingering trajectory as independent.
    """

    label, family, order = "info", "information", 2
    in_paper = True

    def __init__(self, *, rollout_length: int, planner: Planner, T: int | None = None,
                 objective: str = "entropy_sum",
                 noise_floor: float = 0.0) -> None:
        super().__init__(rollout_length=rollout_length, planner=planner,
                         noise_floor=noise_floor)
        self.T = derived_horizon("T", T, rollout_length, f"rollout_length = {rollout_length}")
        self.objective, self.score = objective, segment_objective(objective)

    def resolved_settings(self) -> dict[str, int]:
        return {"T": self.T}

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        f0 = system.features(system.x0)
        _, actions, res = self.informative_trajectory(model, system, self.T, generator, f0=f0,
                                                      score=self.score)
        return Proposal(actions=actions, info=res.summary("trajectory"), segment_start=0,
                        planned=self.rollout_of(model, f0, actions))

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        """Eq. 11 from the observed state over the steps left (a shrinking horizon)."""
        f = system.features(situation.state)
        _, actions, res = self.informative_trajectory(model, system, situation.steps_left,
                                                      generator, f0=f, score=self.score)
        return Proposal(actions=actions, info=res.summary("trajectory"), segment_start=0,
                        planned=self.rollout_of(model, f, actions))
