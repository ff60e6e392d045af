"""Reach: a global-local method whose informative segment starts where the system can get."""

from __future__ import annotations

import torch

from glx.methods.base import Proposal, Replan
from glx.methods.planned import GlobalLocalMethod
from glx.models.base import DynamicsModel
from glx.planning.base import Planner
from glx.planning.objectives import segment_objective
from glx.systems.base import System


class Reach(GlobalLocalMethod):
    """One ``(M + T)``-step mean rollout from ``x0`` with every action free, maximising
    the information of its last ``T`` steps.

    ``max_{u_0..u_{M+T-1}} I(steps M..M+T-1)`` with ``x_0 = x0`` and
    ``x_{t+1} = mu(x_t, u_t)`` (eq. 15): by default the joint information of the last
    ``T`` steps (``objective="logdet"``, ``glx.planning.trajectory_information``), or
    the entropy sum of eqs. 16-17 scored on them, ``sum_{t=M}^{M+T-1} H[f(x_t, u_t)]``
    (``objective="entropy_sum"``; on the 3-link reacher it learned markedly worse,
    ``benchmarks/results/method_design.md``). Unlike iGlob (eqs. 17, 18) no start state
    is a free variable: the segment begins wherever the model says the first ``M``
    actions take the system, so nothing is planned from a state the model cannot
    reach, and no steering target can lie out of reach. The horizons are iGlob's
    (``M + T`` actions executed, ``T`` = 10 unless set, ``M`` the rest; ``M`` may be 0).

    Args:
        M: steps before the scored segment; T: steps scored.
        planner: the optimiser.
        objective: ``logdet`` or ``entropy_sum``.
    """

    label, family, order = "reach", "global-local", 5
    MIN_M = 0

    def __init__(self, *, rollout_length: int, planner: Planner, M: int | None = None,
                 T: int | None = None, objective: str = "logdet",
                 noise_floor: float = 0.0) -> None:
        super().__init__(rollout_length=rollout_length, planner=planner, M=M, T=T,
                         noise_floor=noise_floor)
        self.objective, self.score = objective, segment_objective(objective, start=self.M)

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        f0 = system.features(system.x0)
        _, actions, res = self.informative_trajectory(model, system, self.rollout_length,
                                                      generator, f0=f0, score=self.score)
        return Proposal(actions=actions, info=res.summary("trajectory"), segment_start=self.M,
                        planned=self.rollout_of(model, f0, actions)[self.M:])

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        """The rest of the rollout from the observed state, its last ``T`` steps scored
        (all of them once fewer are left)."""
        f, left = system.features(situation.state), situation.steps_left
        start = max(0, left - self.T)
        _, actions, res = self.informative_trajectory(
            model, system, left, generator, f0=f,
            score=segment_objective(self.objective, start=start))
        return Proposal(actions=actions, info=res.summary("trajectory"), segment_start=start,
                        planned=self.rollout_of(model, f, actions)[start:])
