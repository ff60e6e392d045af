"""L-BFGS-B with batched independent restarts, through botorch's batched port."""

from __future__ import annotations

import logging
import time

import numpy as np
import torch
from torch import Tensor

from glx.errors import PlanningError
from glx.optim import minimize_batched
from glx.planning.base import Objective, Planner, PlanResult
from glx.types import DTYPE

log = logging.getLogger(__name__)


class LbfgsbPlanner(Planner):
    """L-BFGS-B on a torch objective, all restarts solved in lock-step.

    botorch's ``fmin_l_bfgs_b_batched`` runs one independent L-BFGS-B per restart
    (own line search, own curvature memory, own stopping test) and evaluates the
    still-running ones in a single batched call, which is what a shooting
    objective vectorised over restarts wants. Gradients come from autograd.

    Args:
        restarts: random starting points, uniform in the box.
        maxiter: iterations per restart.
        ftol: relative decrease of the objective below which a restart stops.
        gtol: projected-gradient norm below which a restart stops.
        maxcor: L-BFGS memory.
    """

    def __init__(self, *, restarts: int = 8, maxiter: int = 200, ftol: float = 1e-9,
                 gtol: float = 1e-6, maxcor: int = 10) -> None:
        if int(restarts) < 1 or int(maxiter) < 1:
            raise ValueError(f"planner.restarts and planner.maxiter must be >= 1, got "
                             f"{restarts} and {maxiter}")
        self.restarts, self.maxiter = int(restarts), int(maxiter)
        self.ftol, self.gtol, self.maxcor = float(ftol), float(gtol), int(maxcor)

    def minimize(self, objective: Objective, lower: Tensor, upper: Tensor,
                 generator: torch.Generator, initial: Tensor | None = None) -> PlanResult:
        start = time.perf_counter()
        lower, upper = lower.to(DTYPE), upper.to(DTYPE)
        if not bool((lower <= upper).all()):
            raise ValueError("planner bounds need lower <= upper")
        x0 = lower + (upper - lower) * torch.rand(self.restarts, lower.numel(),
                                                  generator=generator, dtype=DTYPE)
        if initial is not None:
            k = min(len(initial), self.restarts)
            x0[:k] = torch.maximum(torch.minimum(initial[:k], upper), lower)

        def func(x: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return _value_and_grad(objective, torch.from_numpy(x))

        bounds = list(zip(lower.tolist(), upper.tolist(), strict=True))
        xs, fs, results = minimize_batched(func, x0.numpy(), bounds, maxiter=self.maxiter,
                                           ftol=self.ftol, gtol=self.gtol, maxcor=self.maxcor)
        if not bool(torch.isfinite(fs).any()):
            raise PlanningError(f"none of the {self.restarts} restarts reached a finite "
                                "objective value")
        best = int(torch.argmin(fs))
        return PlanResult(
            x=xs[best].clone(), fval=float(fs[best]), fvals=fs,
            iterations=torch.tensor([int(r["nit"]) for r in results]),
            converged=torch.tensor([int(r["status"]) == 0 for r in results]),
            runtime=time.perf_counter() - start)


def _value_and_grad(objective: Objective, x: Tensor) -> tuple[np.ndarray, np.ndarray]:
    """Objective values `b` and gradients `b x n`; rows whose evaluation raises get NaN.

    The batch is evaluated at once; only if that raises are the rows evaluated one
    by one, so one failing restart does not end the others.
    """
    try:
        return _batch_value_and_grad(objective, x)
    except Exception as err:
        log.warning("planner objective raised on a batch of %d (%s); evaluating the "
                    "restarts one by one", len(x), err)
    f, g = np.full(len(x), np.nan), np.zeros(tuple(x.shape))
    for i in range(len(x)):
        try:
            fi, gi = _batch_value_and_grad(objective, x[i:i + 1])
            f[i], g[i] = fi[0], gi[0]
        except Exception:  # noqa: S112 - this restart fails, the others go on
            continue
    return f, g


def _batch_value_and_grad(objective: Objective, x: Tensor) -> tuple[np.ndarray, np.ndarray]:
    xt = x.detach().clone().requires_grad_(True)
    f = objective(xt)
    if f.requires_grad:
        (g,) = torch.autograd.grad(f.sum(), xt, allow_unused=True, materialize_grads=True)
    else:  # e.g. an entropy under a model whose variance is constant
        g = torch.zeros_like(xt)
    return f.detach().numpy().astype(np.float64), g.numpy().astype(np.float64)
