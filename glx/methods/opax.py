"""OPAX: optimistic active exploration with hallucinated controls."""

from __future__ import annotations

import torch
from torch import Tensor

from glx.methods.base import Proposal, Replan, derived_horizon
from glx.methods.planned import PlannedMethod
from glx.models.base import DynamicsModel
from glx.planning.base import Planner
from glx.planning.baselines import optimistic_information, optimistic_rollout
from glx.systems.base import System
from glx.types import DTYPE


class Opax(PlannedMethod):
    """Optimistic active exploration (Sukhija, Treven, Sancaktar, Blaes, Coros & Krause,
    NeurIPS 2023).

    ``max_{u, eta} sum_t sum_j log(1 + sigma_j^2(x_t, u_t) / sigma_n,j^2)`` along the
    hallucinated rollout ``x_{t+1} = mu(x_t, u_t) + beta sigma(x_t, u_t) * eta_t`` from x0,
    ``eta_t in [-1, 1]^d_f`` a decision variable per step (the controls of an optimistic
    adversary within the model's confidence set; ``glx.planning.baselines``). Only the
    actions are executed. One rollout of ``T = rollout_length`` steps, open loop like
    the paper's methods unless ``execution.replan_every`` re-plans it from the observed
    state over the steps left.

    Args:
        rollout_length: actions per iteration; T: the horizon (``rollout_length``).
        planner: the optimiser.
        beta: the confidence set's width in standard deviations.
    """

    label, family, order = "opax", "information", 9
    from_field = True

    def __init__(self, *, rollout_length: int, planner: Planner, T: int | None = None,
                 beta: float = 2.0,
                 noise_floor: float = 0.0) -> None:
        super().__init__(rollout_length=rollout_length, planner=planner,
                         noise_floor=noise_floor)
        self.T = derived_horizon("T", T, rollout_length, f"rollout_length = {rollout_length}")
        if not float(beta) >= 0:
            raise ValueError(f"method.beta must be a number >= 0, got {beta!r}")
        self.beta = float(beta)

    def resolved_settings(self) -> dict[str, int]:
        return {"T": self.T}

    def _plan(self, model: DynamicsModel, system: System, f0: Tensor, steps: int,
              generator: torch.Generator) -> Proposal:
        d_u, d_f = system.d_u, system.d_f
        n = steps * d_u
        lower = torch.cat([system.u_min.repeat(steps), -torch.ones(steps * d_f, dtype=DTYPE)])
        upper = torch.cat([system.u_max.repeat(steps), torch.ones(steps * d_f, dtype=DTYPE)])

        def objective(z: Tensor) -> Tensor:
            b = len(z)
            return -optimistic_information(model, f0.expand(b, -1),
                                           z[:, :n].reshape(b, steps, d_u),
                                           z[:, n:].reshape(b, steps, d_f), self.beta)

        res = self.planner.minimize(objective, lower, upper, generator)
        actions, eta = res.x[:n].reshape(steps, d_u), res.x[n:].reshape(steps, d_f)
        with torch.no_grad():
            hallucinated, _ = optimistic_rollout(model, f0[None], actions[None], eta[None],
                                                 self.beta)
        return Proposal(actions=actions, info=res.summary("trajectory"), segment_start=0,
                        planned=hallucinated[0])

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        return self._plan(model, system, system.features(system.x0), self.T, generator)

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        return self._plan(model, system, system.features(situation.state),
                          situation.steps_left, generator)
