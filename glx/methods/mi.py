"""MI: the trajectory that tells the most about the GP where the model is scored."""

from __future__ import annotations

import torch
from torch import Tensor

from glx.methods.base import Proposal, check_horizon, split_horizons
from glx.methods.planned import PlannedMethod
from glx.models.base import DynamicsModel
from glx.planning.base import Planner
from glx.planning.objectives import ReferenceSet, mutual_information
from glx.systems.base import System


class MutualInformation(PlannedMethod):
    """Maximise the mutual information between a trajectory's observations and the GP at
    a fixed reference set (Krause, Singh & Guestrin 2008; Capone et al. 2020).

    ``max_u I(y_tau; f(Z_R) | D)`` (``glx.planning.mutual_information``) over the
    inputs ``tau`` of a mean rollout from ``x0`` (eq. 15): its last ``T`` of
    ``M + T`` steps (``M = 0``: the whole rollout, Info's form). ``Z_R`` is
    ``n_reference`` state-action pairs drawn once per run, uniform in the evaluation
    box and the action bounds, from ``reference_seed`` (a seed of its own, never the
    evaluation's samples): information about where the model is scored, rather
    than the entropy that the GP's saturating variance makes largest at the box's
    corners. The reference set's covariance factors are computed once per fit.

    Args:
        T: steps scored; M: steps before them (unset: ``M = 0``, ``T`` the whole
            rollout; set one and the other follows).
        planner: the optimiser.
        n_reference: ``R``, points in the reference set.
        reference_seed: the seed the reference set is drawn from.
    """

    label, family, order = "mi", "information", 6

    def __init__(self, *, rollout_length: int, planner: Planner, M: int | None = None,
                 T: int | None = None, n_reference: int = 256,
                 reference_seed: int = 4242) -> None:
        super().__init__(rollout_length=rollout_length, planner=planner)
        self.M, self.T = split_horizons(rollout_length, 0, M, T, kept="M", default=0,
                                        minimum_M=0)
        self.n_reference = check_horizon("n_reference", n_reference)
        self.reference_seed = int(reference_seed)
        self._reference: tuple[System, Tensor, Tensor] | None = None

    def resolved_settings(self) -> dict[str, int]:
        return {"M": self.M, "T": self.T}

    def reference_inputs(self, system: System) -> tuple[Tensor, Tensor]:
        """``Z_R``: GP states `R x d_f` and actions `R x d_u`, drawn once per system."""
        if self._reference is None or self._reference[0] is not system:
            gen = torch.Generator().manual_seed(self.reference_seed)
            states = system.sample_states(self.n_reference, gen)
            actions = system.sample_actions(self.n_reference, gen)
            self._reference = (system, system.features(states), actions)
        return self._reference[1], self._reference[2]

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        reference = ReferenceSet.build(model, *self.reference_inputs(system))

        def score(m: DynamicsModel, start: Tensor, actions: Tensor) -> Tensor:
            return mutual_information(m, start, actions, reference, start=self.M)

        f0 = system.features(system.x0)
        _, actions, res = self.informative_trajectory(model, system, self.rollout_length,
                                                      generator, f0=f0, score=score)
        return Proposal(actions=actions, info=res.summary("trajectory"), segment_start=self.M,
                        planned=self.rollout_of(model, f0, actions)[self.M:])
