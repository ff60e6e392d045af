"""MI: the trajectory that tells the most about the GP where the model is scored."""

from __future__ import annotations

import torch
from torch import Tensor

from glx.methods.base import Proposal, Replan, check_horizon, split_horizons
from glx.methods.planned import PlannedMethod
from glx.models.base import DynamicsModel
from glx.planning.base import Planner
from glx.planning.objectives import ReferenceSet, mutual_information
from glx.systems.base import System


class ReferenceDraw:
    """Where a reference set ``Z_R`` comes from: ``n`` state-action pairs uniform in the
    evaluation box and the action bounds, drawn from ``seed`` once per system, or, with
    ``redraw``, from ``seed`` and the model's training-set size at the iteration's
    opening plan (a new set each iteration, the same again for a resumed run; a
    closed-loop re-plan keeps its iteration's set, ``keep``)."""

    def __init__(self, n: int, seed: int, redraw: bool) -> None:
        self.n, self.seed, self.redraw = n, seed, redraw
        self._cache: tuple[System, int, Tensor, Tensor] | None = None

    def inputs(self, system: System, model: DynamicsModel | None = None,
               keep: bool = False) -> tuple[Tensor, Tensor]:
        if keep and self._cache is not None and self._cache[0] is system:
            return self._cache[2], self._cache[3]
        key = model.n_train if (self.redraw and model is not None) else -1
        if self._cache is None or self._cache[0] is not system or self._cache[1] != key:
            gen = torch.Generator().manual_seed(self.seed if key < 0 else
                                                self.seed * 1_000_003 + key)
            states = system.sample_states(self.n, gen)
            actions = system.sample_actions(self.n, gen)
            self._cache = (system, key, system.features(states), actions)
        return self._cache[2], self._cache[3]


class MutualInformation(PlannedMethod):
    """Maximise the mutual information between a trajectory's observations and the GP at
    a fixed reference set (Krause, Singh & Guestrin 2008; Capone et al. 2020).

    ``max_u I(y_tau; f(Z_R) | D)`` (``glx.planning.mutual_information``) over the
    inputs ``tau`` of a mean rollout from ``x0`` (eq. 15): its last ``T`` of
    ``M + T`` steps (``M = 0``: the whole rollout, Info's form). ``Z_R`` is
    ``n_reference`` state-action pairs drawn once per run, uniform in the evaluation
    box and the action bounds, from ``reference_seed`` (a seed of its own, never the
    evaluation's samples; ``reference_seed: ${seed}`` draws it per run seed, and
    ``redraw`` anew at every iteration): information about where the model is scored,
    rather than the entropy that the GP's saturating variance makes largest at the
    box's corners. The reference set's covariance factors are computed once per fit.

    Args:
        T: steps scored; M: steps before them (unset: ``M = 0``, ``T`` the whole
            rollout; set one and the other follows).
        planner: the optimiser.
        n_reference: ``R``, points in the reference set.
        reference_seed: the seed the reference set is drawn from.
        redraw: draw the reference set anew at every iteration (from ``reference_seed``
            and the number of training points, so a resumed run draws the same).
    """

    label, family, order = "mi", "information", 6

    def __init__(self, *, rollout_length: int, planner: Planner, M: int | None = None,
                 T: int | None = None, n_reference: int = 256,
                 reference_seed: int = 4242, redraw: bool = False,
                 noise_floor: float = 0.0) -> None:
        super().__init__(rollout_length=rollout_length, planner=planner,
                         noise_floor=noise_floor)
        self.M, self.T = split_horizons(rollout_length, 0, M, T, kept="M", default=0,
                                        minimum_M=0)
        self.reference = ReferenceDraw(check_horizon("n_reference", n_reference),
                                       int(reference_seed), bool(redraw))

    def resolved_settings(self) -> dict[str, int]:
        return {"M": self.M, "T": self.T}

    def reference_inputs(self, system: System, model: DynamicsModel | None = None,
                         keep: bool = False) -> tuple[Tensor, Tensor]:
        """``Z_R``: GP states `R x d_f` and actions `R x d_u` (``ReferenceDraw``)."""
        return self.reference.inputs(system, model, keep)

    def propose(self, model: DynamicsModel, system: System,
                generator: torch.Generator) -> Proposal:
        return self._plan(model, system, generator, system.features(system.x0),
                          self.rollout_length, self.M, keep=False)

    def replan(self, model: DynamicsModel, system: System, generator: torch.Generator,
               situation: Replan) -> Proposal:
        """The rest of the rollout from the observed state; the scored segment's start
        kept where it was (from the re-plan on, once it has begun)."""
        return self._plan(model, system, generator, system.features(situation.state),
                          situation.steps_left, max(0, self.M - situation.step), keep=True)

    def _plan(self, model: DynamicsModel, system: System, generator: torch.Generator,
              f0: Tensor, steps: int, start: int, keep: bool) -> Proposal:
        reference = ReferenceSet.build(model, *self.reference_inputs(system, model, keep))

        def score(m: DynamicsModel, f: Tensor, actions: Tensor) -> Tensor:
            return mutual_information(m, f, actions, reference, start=start)

        _, actions, res = self.informative_trajectory(model, system, steps, generator, f0=f0,
                                                      score=score)
        return Proposal(actions=actions, info=res.summary("trajectory"), segment_start=start,
                        planned=self.rollout_of(model, f0, actions)[start:])
