"""iGlob: improved global and local explorations (paper Algorithm 2)."""

from __future__ import annotations

import torch

from glx.methods.base import Proposal
from glx.methods.planned import PlannedMethod, Weight, _check_horizon
from glx.models.base import DynamicsModel
from glx.planning.base import Planner
from glx.systems.base import System


class IGlob(PlannedMethod):
    """Algorithm 2: ``(x̄0, ū_0..ū_{T-1})`` by eq. 17, then steer to ``x̄0`` in ``M``
    steps (eq. 18).

    Executes ``M + T`` actions: ``u_0..u_{M-1}, ū_0..ū_{T-1}``.
    """

    def __init__(self, *, M: int, T: int, planner: Planner, Q: Weight = 1.0,
                 R: Weight = 0.01, Q_T: Weight = 10.0) -> None:
        super().__init__(planner=planner, Q=Q, R=R, Q_T=Q_T)
        self.M, self.T = _check_horizon("M", M), _check_horizon("T", T)

    @property
    def n_actions(self) -> int:
        return self.M + self.T

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        x_bar, local, traj = self.informative_trajectory(model, system, self.T, generator)
        steer, reach = self.steer(model, system, x_bar, self.M, generator)
        return Proposal(actions=torch.cat([steer, local]), target=x_bar,
                        info={**traj.summary("trajectory"), **reach.summary("steer"),
                              "entropy_local": -traj.fval})
