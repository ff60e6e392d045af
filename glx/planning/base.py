"""The ``Planner`` base: box-bounded minimisation of a batched torch objective."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import Tensor

Objective = Callable[[Tensor], Tensor]
#: ``x`` (`b x n`) -> residuals `b x m` and their Jacobian `b x m x n`
Residuals = Callable[[Tensor], tuple[Tensor, Tensor]]


#: ``(f P x d_f, u P x d_u) -> (mu P x d_f, d mu / d f P x d_f x d_f, d mu / d u P x d_f x d_u)``
Linearisation = Callable[[Tensor, Tensor], tuple[Tensor, Tensor, Tensor]]


@dataclass(frozen=True)
class Steering:
    """A reach cost through the GP mean (eqs. 14, 18) in the form multiple shooting needs.

    ``sum_{t<M} [(x_t - x*)' Q (x_t - x*) + u_t' R u_t] + (x_M - x*)' Q_T (x_M - x*)``
    subject to ``x_{t+1} = mu(x_t, u_t)``, ``x_0 = f0``, with diagonal weights.

    Attributes:
        f0: the start GP state, `d_f`; target: the GP-state target, `d_f`.
        q, r, q_t: the diagonals of Q `d_f`, R `d_u` and Q_T `d_f`.
        horizon: ``M``.
        linearise: the mean and its Jacobians at a batch of points
            (``DynamicsModel.mean_jacobian``).
        rollout: the single-shooting mean rollout of actions `b x M x d_u` from ``f0``,
            `b x (M+1) x d_f`.
    """

    f0: Tensor
    target: Tensor
    q: Tensor
    r: Tensor
    q_t: Tensor
    horizon: int
    linearise: Linearisation
    rollout: Callable[[Tensor], Tensor]


@dataclass(frozen=True)
class SumOfSquares:
    """A problem whose objective is a sum of squares: ``cost(x) = |r(x)|^2``.

    Attributes:
        cost: the objective, `b x n` -> `b`, differentiable by autograd.
        residuals: ``r(x)`` and its Jacobian, for solvers that use the structure.
        steering: the same problem as a reach cost through dynamics, for solvers that
            shoot in parallel over time (``None``: none).
    """

    cost: Objective
    residuals: Residuals
    steering: Steering | None = None


@dataclass(frozen=True)
class PlanResult:
    """Outcome of one planning problem, in the shape of botorch's ``OptimizationResult``.

    Attributes:
        x: the best restart's solution, `n`.
        fval: its objective value (minimised).
        fvals: every restart's final value, `b`.
        iterations: L-BFGS-B iterations per restart, `b`.
        converged: restarts that stopped on a tolerance rather than ``maxiter``, `b`.
        runtime: wall time in seconds.
        defect: for a multiple-shooting solution, the best restart's largest remaining
            dynamics defect (``glx.planning.shooting``), else ``None``.
    """

    x: Tensor
    fval: float
    fvals: Tensor
    iterations: Tensor
    converged: Tensor
    runtime: float
    defect: float | None = None

    def summary(self, prefix: str) -> dict[str, float | list[float]]:
        """What to log: ``{prefix}/fval``, ``/iterations``, ``/time``, ``/defect`` (where
        there is one), ... and the per-restart values ``/fvals`` (a list: kept in
        ``metrics.jsonl`` only)."""
        out = {f"{prefix}/fval": self.fval,
               f"{prefix}/fvals": self.fvals.tolist(),
               f"{prefix}/fval_worst": float(self.fvals.max()),
               f"{prefix}/iterations": float(self.iterations.float().mean()),
               f"{prefix}/converged": float(self.converged.float().mean()),
               f"{prefix}/time": self.runtime}
        if self.defect is not None:
            out[f"{prefix}/defect"] = self.defect
        return out


class Planner(ABC):
    """Minimises ``objective`` over a box with several restarts; the best restart wins.

    Contract: ``objective`` maps a batch of decision vectors `b x n` to a `(b)`
    tensor, each row independent of the others, differentiable by autograd. A
    sum-of-squares problem (steering, eqs. 14 and 18) goes to ``minimize_squares``,
    which by default minimises its ``cost`` like any objective; a planner may use
    the residuals' structure instead.

    **What a planner receives.** Only the keys of its own config,
    ``conf/planner/<name>.yaml``; a method gets the built planner.
    """

    @abstractmethod
    def minimize(self, objective: Objective, lower: Tensor, upper: Tensor,
                 generator: torch.Generator, initial: Tensor | None = None) -> PlanResult:
        """Minimise over ``lower <= x <= upper`` (`n` each).

        Args:
            initial: optional starting points `k x n` that replace the first ``k``
                random restarts.
        """

    def minimize_squares(self, problem: SumOfSquares, lower: Tensor, upper: Tensor,
                         generator: torch.Generator, initial: Tensor | None = None
                         ) -> PlanResult:
        """Minimise ``problem.cost`` over the box (default: as any objective)."""
        return self.minimize(problem.cost, lower, upper, generator, initial)
