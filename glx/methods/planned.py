"""Shared pieces of the model-based methods: the three planning problems of §III."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import torch
from torch import Tensor

from glx.methods.base import Method, split_horizons
from glx.models.base import DynamicsModel
from glx.models.views import NoiseFloor
from glx.planning.base import Planner, PlanResult, Steering, SumOfSquares
from glx.planning.objectives import (
    TrajectoryObjective,
    point_entropy,
    reach_cost,
    reach_residuals,
    trajectory_entropy,
)
from glx.systems.base import System
from glx.types import DTYPE

Weight = float | Sequence[float]


class PlannedMethod(Method):
    """A method that plans through the GP with a ``Planner``.

    Its config names the planner, ``planner: ${planner}``, so the ``planner=``
    group (and overrides such as ``planner.restarts=4``) configures it.

    Args:
        rollout_length: actions executed per iteration (``Method``).
        planner: the optimiser.
        noise_floor: ``eps`` of the planning noise floor ``(eps s_j)^2`` on output ``j``
            (``glx.models.views.NoiseFloor``; 0, the default: the fitted noise as it is).
        Q, R, Q_T: weights of the reach cost (eqs. 14, 18). A scalar ``w`` means
            ``w * diag(1 / s_i^2)``, with ``s_i`` the half-range of GP-state (or
            action) dimension ``i`` over the evaluation box, so the cost is measured
            in normalised units; a list gives that diagonal's multipliers per
            dimension. GP-state dimensions the model leaves out of its input
            (invariant dimensions) get weight 0: the target says nothing there.
    """

    def __init__(self, *, rollout_length: int, planner: Planner, Q: Weight = 1.0,
                 R: Weight = 0.01, Q_T: Weight = 10.0, noise_floor: float = 0.0) -> None:
        super().__init__(rollout_length=rollout_length)
        if planner is None:
            raise ValueError(f"{type(self).__name__} needs a planner (planner=lbfgsb)")
        if not float(noise_floor) >= 0:
            raise ValueError(f"method.noise_floor must be a number >= 0, got {noise_floor!r}")
        self.planner = planner
        self.Q, self.R, self.Q_T = Q, R, Q_T
        self.noise_floor = float(noise_floor)

    def planning_model(self, model: DynamicsModel) -> Any:
        return NoiseFloor.of(model, self.noise_floor)

    # ------------------------------------------------------------- helpers
    @staticmethod
    def _diag(w: Weight, scale: Tensor, name: str) -> Tensor:
        w_t = torch.as_tensor(w, dtype=DTYPE)
        if w_t.ndim == 0:
            w_t = w_t.expand_as(scale)
        if w_t.shape != scale.shape or bool((w_t < 0).any()):
            raise ValueError(f"method.{name} must be a non-negative scalar or a list of "
                             f"{scale.numel()} weights, got {w}")
        return w_t / scale**2

    def weights(self, system: System, model: DynamicsModel) -> tuple[Tensor, Tensor, Tensor]:
        """Diagonals of Q, R and Q_T."""
        scale = system.normalising_scale(model.ignored_inputs)
        uscale = (system.u_max - system.u_min) / 2
        return (self._diag(self.Q, scale, "Q"), self._diag(self.R, uscale, "R"),
                self._diag(self.Q_T, scale, "Q_T"))

    @staticmethod
    def rollout_of(model: DynamicsModel, f_start: Tensor, actions: Tensor) -> Tensor:
        """The GP states a plan assumes: the mean rollout of ``actions`` (`T x d_u`) from
        ``f_start`` (`d_f`), `(T+1) x d_f` (for ``Proposal.planned``)."""
        with torch.no_grad():
            return model.mean_rollout(f_start[None], actions[None], variance=False)[0][0]

    def _action_box(self, system: System, n: int) -> tuple[Tensor, Tensor]:
        return system.u_min.repeat(n), system.u_max.repeat(n)

    # ------------------------------------------------------------ problems
    def informative_point(self, model: DynamicsModel, system: System,
                          gen: torch.Generator) -> tuple[Tensor, Tensor, PlanResult]:
        """``z* = argmax H[f(z)]`` over the evaluation box and action bounds (eqs. 10, 12).

        Returns:
            ``(x*, u*, result)`` with ``x*`` in system coordinates.
        """
        nb = len(system.box_names)
        alo, ahi = self._action_box(system, 1)

        def objective(z: Tensor) -> Tensor:
            f = system.features(system.from_box(z[:, :nb]))
            return -point_entropy(model, f, z[:, nb:])

        res = self.planner.minimize(objective, torch.cat([system.box_low, alo]),
                                    torch.cat([system.box_high, ahi]), gen)
        return system.from_box(res.x[:nb]), res.x[nb:], res

    def informative_trajectory(self, model: DynamicsModel, system: System, T: int,
                               gen: torch.Generator, f0: Tensor | None = None,
                               score: TrajectoryObjective | None = None
                               ) -> tuple[Tensor | None, Tensor, PlanResult]:
        """Maximise ``score`` (default the entropy sum) of a T-step mean rollout (eqs. 11, 16, 17).

        Args:
            f0: fixed start GP state (eqs. 11, 16); ``None`` makes the start state
                a decision variable bounded by the evaluation box (eq. 17).
            score: what is maximised, ``score(model, start states b x d_f, actions
                b x T x d_u) -> b``; default (``None``) the entropy sum, the paper's.

        Returns:
            ``(x̄0, actions T x d_u, result)``; ``x̄0`` (system coordinates) is
            ``None`` when ``f0`` was given.
        """
        score = score if score is not None else trajectory_entropy
        nb = 0 if f0 is not None else len(system.box_names)
        alo, ahi = self._action_box(system, T)
        lower, upper = alo, ahi
        if f0 is None:
            lower, upper = torch.cat([system.box_low, alo]), torch.cat([system.box_high, ahi])

        def objective(z: Tensor) -> Tensor:
            start = (f0.expand(len(z), -1) if f0 is not None
                     else system.features(system.from_box(z[:, :nb])))
            return -score(model, start, z[:, nb:].reshape(len(z), T, -1))

        res = self.planner.minimize(objective, lower, upper, gen)
        x_bar = system.from_box(res.x[:nb]) if f0 is None else None
        return x_bar, res.x[nb:].reshape(T, -1), res

    def steer(self, model: DynamicsModel, system: System, target: Tensor, M: int,
              gen: torch.Generator, f0: Tensor | None = None) -> tuple[Tensor, PlanResult]:
        """Actions ``u_0..u_{M-1}`` driving the GP mean from ``x0`` to ``target`` (eqs. 14, 18).

        Args:
            target: system-coordinate target state, `d_x`.
            f0: the start GP state (default ``x0``'s; a closed-loop re-plan starts where
                the system was observed).

        Returns:
            ``(actions M x d_u, result)``.
        """
        Q, R, Q_T = self.weights(system, model)
        f0 = system.features(system.x0) if f0 is None else f0
        f_target = system.features(target).detach()

        def cost(z: Tensor) -> Tensor:
            return reach_cost(model, f0.expand(len(z), -1), z.reshape(len(z), M, -1),
                              f_target, Q, R, Q_T)

        def residuals(z: Tensor) -> tuple[Tensor, Tensor]:
            return reach_residuals(model, f0.expand(len(z), -1), z.reshape(len(z), M, -1),
                                   f_target, Q, R, Q_T)

        def rollout(actions: Tensor) -> Tensor:
            with torch.no_grad():
                return model.mean_rollout(f0.expand(len(actions), -1), actions,
                                          variance=False)[0]

        steering = Steering(f0, f_target, Q, R, Q_T, M, model.mean_jacobian, rollout)
        lower, upper = self._action_box(system, M)
        zero = torch.zeros(1, lower.numel(), dtype=DTYPE)
        res = self.planner.minimize_squares(SumOfSquares(cost, residuals, steering), lower,
                                            upper, gen, initial=zero)
        return res.x.reshape(M, -1), res


class GlobalLocalMethod(PlannedMethod):
    """Global search, ``M`` steering steps and ``T`` local exploration steps (§III.B-C).

    The common shape of Glob (Algorithm 1) and iGlob (Algorithm 2); a new
    global-local variant subclasses it, states ``EXTRA`` (actions executed besides
    the two phases) and implements ``propose``. The horizons follow from the rollout
    length, ``M + EXTRA + T = rollout_length``: unset, ``T`` is the paper's
    ``LOCAL_STEPS`` (Table 1) and ``M`` the rest; set one, and the other follows.
    """

    #: the paper's local horizon T (Table 1: 10 on every system)
    LOCAL_STEPS: ClassVar[int] = 10
    #: actions executed besides the M steering and T local steps
    EXTRA: ClassVar[int] = 0
    #: the least M (0 where the T-step segment may start at x0)
    MIN_M: ClassVar[int] = 1

    def __init__(self, *, rollout_length: int, planner: Planner, M: int | None = None,
                 T: int | None = None, Q: Weight = 1.0, R: Weight = 0.01,
                 Q_T: Weight = 10.0,
                 noise_floor: float = 0.0) -> None:
        super().__init__(rollout_length=rollout_length, planner=planner, Q=Q, R=R, Q_T=Q_T,
                         noise_floor=noise_floor)
        self.M, self.T = split_horizons(rollout_length, self.EXTRA, M, T, kept="T",
                                        default=self.LOCAL_STEPS, minimum_M=self.MIN_M)

    def resolved_settings(self) -> dict[str, Any]:
        return {"M": self.M, "T": self.T}
