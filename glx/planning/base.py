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


@dataclass(frozen=True)
class SumOfSquares:
    """A problem whose objective is a sum of squares: ``cost(x) = |r(x)|^2``.

    Attributes:
        cost: the objective, `b x n` -> `b`, differentiable by autograd.
        residuals: ``r(x)`` and its Jacobian, for solvers that use the structure.
    """

    cost: Objective
    residuals: Residuals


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
    """

    x: Tensor
    fval: float
    fvals: Tensor
    iterations: Tensor
    converged: Tensor
    runtime: float

    def summary(self, prefix: str) -> dict[str, float | list[float]]:
        """What to log: ``{prefix}/fval``, ``/iterations``, ``/time``, ... and the
        per-restart values ``/fvals`` (a list: kept in ``metrics.jsonl`` only)."""
        return {f"{prefix}/fval": self.fval,
                f"{prefix}/fvals": self.fvals.tolist(),
                f"{prefix}/fval_worst": float(self.fvals.max()),
                f"{prefix}/iterations": float(self.iterations.float().mean()),
                f"{prefix}/converged": float(self.converged.float().mean()),
                f"{prefix}/time": self.runtime}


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
