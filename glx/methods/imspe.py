"""IMSPE: the rollout that most reduces the predictive variance where the model is scored."""

from __future__ import annotations

import torch
from torch import Tensor

from glx.methods.base import Proposal, Replan, check_horizon, derived_horizon
from glx.methods.mi import ReferenceDraw
from glx.methods.planned import PlannedMethod
from glx.models.base import DynamicsModel
from glx.planning.base import Planner
from glx.planning.baselines import variance_reduction
from glx.planning.covariances import ReferenceSet
from glx.systems.base import System


class Imspe(PlannedMethod):
    """Integrated variance reduction at a reference set (IMSPE; Cohn, Ghahramani & Jordan,
    JAIR 1996), over one rollout from x0.

    ``max_u sum_j w_j tr[Sigma_j(R, tau) (Sigma_j(tau, tau) + s2_n,j I)^-1 Sigma_j(tau, R)]``
    over the mean rollout's inputs ``tau`` (eq. 15; ``glx.planning.baselines``): how much
    the rollout's observations lower the predictive variance summed over the reference
    set ``Z_R`` — uniform in the evaluation box and the action bounds, as ``mi``'s, drawn
    per run seed by default (``ReferenceDraw``). ``mi`` counts nats; this counts variance,
    and weighs output ``j`` by ``w_j = 1 / s_j^2`` with ``s_j`` its spread over the training
    targets (``DynamicsModel.target_spread``), so every output counts in its own scale as
    the error ÷ random does — from what the method may know, never the evaluation's data.

    Args:
        rollout_length: actions per iteration; T: the horizon (``rollout_length``).
        planner: the optimiser.
        n_reference: ``R``, points in the reference set.
        reference_seed: the seed the reference set is drawn from (its YAML: the run's).
        redraw: draw the reference set anew at every iteration.
    """

    label, family, order = "imspe", "information", 10
    from_field = True

    def __init__(self, *, rollout_length: int, planner: Planner, T: int | None = None,
                 n_reference: int = 256, reference_seed: int = 0,
                 redraw: bool = False,
                 noise_floor: float = 0.0) -> None:
        super().__init__(rollout_length=rollout_length, planner=planner,
                         noise_floor=noise_floor)
        self.T = derived_horizon("T", T, rollout_length, f"rollout_length = {rollout_length}")
        self.reference = ReferenceDraw(check_horizon("n_reference", n_reference),
                                       int(reference_seed), bool(redraw))

    def resolved_settings(self) -> dict[str, int]:
        return {"T": self.T}

    def _plan(self, model: DynamicsModel, system: System, f0: Tensor, steps: int,
              generator: torch.Generator, keep: bool = False) -> Proposal:
        reference = ReferenceSet.build(model, *self.reference.inputs(system, model, keep))
        weights = 1.0 / model.target_spread().clamp_min(1e-12) ** 2

        def score(m: DynamicsModel, f: Tensor, actions: Tensor) -> Tensor:
            return variance_reduction(m, f, actions, reference, weights)

        _, actions, res = self.informative_trajectory(model, system, steps, generator, f0=f0,
                                                      score=score)
        return Proposal(actions=actions, info=res.summary("trajectory"), segment_start=0,
                        planned=self.rollout_of(model, f0, actions))

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        return self._plan(model, system, system.features(system.x0), self.T, generator)

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        return self._plan(model, system, system.features(situation.state),
                          situation.steps_left, generator, keep=True)
