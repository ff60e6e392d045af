"""The ``Planner`` base: box-bounded minimisation of a batched torch objective."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import torch
from torch import Tensor

Objective = Callable[[Tensor], Tensor]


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
    tensor, each row independent of the others, differentiable by autograd.
    """

    @abstractmethod
    def minimize(self, objective: Objective, lower: Tensor, upper: Tensor,
                 generator: torch.Generator, initial: Tensor | None = None) -> PlanResult:
        """Minimise over ``lower <= x <= upper`` (`n` each).

        Args:
            initial: optional starting points `k x n` that replace the first ``k``
                random restarts.
        """
