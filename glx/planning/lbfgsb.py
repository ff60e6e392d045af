"""L-BFGS-B with batched independent restarts, through botorch's batched port."""

from __future__ import annotations

import logging
import time

import numpy as np
import torch
from torch import Tensor

from glx.errors import PlanningError, numerical_errors
from glx.optim import minimize_batched
from glx.planning.base import Objective, Planner, PlanResult, SumOfSquares
from glx.planning.least_squares import solve_bounded
from glx.planning.shooting import solve_shooting
from glx.types import DTYPE

log = logging.getLogger(__name__)
#: the solvers of sum-of-squares problems (``planner.least_squares``)
SOLVERS = ("ms", "lm", "lbfgsb")


class LbfgsbPlanner(Planner):
    """L-BFGS-B on a torch objective, all restarts solved together; sums of squares
    (steering) by multiple shooting or bounded Levenberg-Marquardt.

    botorch's ``fmin_l_bfgs_b_batched`` runs one independent L-BFGS-B per restart
    (own line search, own curvature memory, own stopping test) and evaluates the
    still-running ones in a single batched call, which is what a shooting
    objective vectorised over restarts wants. Gradients come from autograd.
    A ``SumOfSquares`` problem is solved from ``lm_restarts`` starts by lifted
    Gauss-Newton multiple shooting where it states its dynamics (``least_squares="ms"``,
    ``glx.planning.shooting``; otherwise as ``"lm"``), by single-shooting
    Levenberg-Marquardt (``"lm"``, ``glx.planning.least_squares``: glx 0.2's), or like
    any objective (``"lbfgsb"``, the paper's formulation of glx < 0.2).

    Args:
        restarts: random starting points, uniform in the box.
        maxiter: iterations per restart.
        ftol: relative decrease of the objective below which a restart stops.
        gtol: projected-gradient norm below which a restart stops.
        maxcor: L-BFGS memory.
        least_squares: ``lm`` or ``lbfgsb``: the solver of sum-of-squares problems.
        lm_restarts, lm_maxiter: starts (the given initial points first, then
            uniform random ones) and iterations per start of the LM solver.
        lm_ftol: an LM start stops when a step lowers the sum of squares by less than
            this share of it.
    """

    def __init__(self, *, restarts: int = 8, maxiter: int = 200, ftol: float = 1e-9,
                 gtol: float = 1e-6, maxcor: int = 10, least_squares: str = "lm",
                 lm_restarts: int = 8, lm_maxiter: int = 100, lm_ftol: float = 1e-10,
                 ms_maxiter: int = 20, ms_ftol: float = 1e-10, ms_dtol: float = 1e-8) -> None:
        for name, value in (("restarts", restarts), ("maxiter", maxiter),
                            ("lm_restarts", lm_restarts), ("lm_maxiter", lm_maxiter),
                            ("ms_maxiter", ms_maxiter)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"planner.{name} must be an integer >= 1, got {value!r}")
        if least_squares not in SOLVERS:
            raise ValueError(f"planner.least_squares must be one of {', '.join(SOLVERS)}, got "
                             f"{least_squares!r}")
        self.restarts, self.maxiter = int(restarts), int(maxiter)
        self.ftol, self.gtol, self.maxcor = float(ftol), float(gtol), int(maxcor)
        self.least_squares = least_squares
        self.lm_restarts, self.lm_maxiter = int(lm_restarts), int(lm_maxiter)
        self.lm_ftol = float(lm_ftol)
        self.ms_maxiter, self.ms_ftol, self.ms_dtol = int(ms_maxiter), float(ms_ftol), \
            float(ms_dtol)

    def minimize(self, objective: Objective, lower: Tensor, upper: Tensor,
                 generator: torch.Generator, initial: Tensor | None = None) -> PlanResult:
        start = time.perf_counter()
        lower, upper = lower.to(DTYPE), upper.to(DTYPE)
        x0 = _starts(self.restarts, lower, upper, generator, initial)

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


    def minimize_squares(self, problem: SumOfSquares, lower: Tensor, upper: Tensor,
                         generator: torch.Generator, initial: Tensor | None = None
                         ) -> PlanResult:
        if self.least_squares == "lbfgsb":
            return self.minimize(problem.cost, lower, upper, generator, initial)
        start = time.perf_counter()
        lower, upper = lower.to(DTYPE), upper.to(DTYPE)
        x0 = _starts(self.lm_restarts, lower, upper, generator, initial)
        defect = None
        with torch.no_grad():
            if self.least_squares == "ms" and problem.steering is not None:
                res = solve_shooting(problem.steering, x0, lower, upper,
                                     maxiter=self.ms_maxiter, ftol=self.ms_ftol,
                                     dtol=self.ms_dtol)
                # the executed actions are scored by their own single-shooting rollout
                cost = problem.cost(res.x)
                defect = res.defect
            else:
                res = solve_bounded(problem.residuals, x0, lower, upper,
                                    maxiter=self.lm_maxiter, ftol=self.lm_ftol)
                cost = res.cost
        if not bool(torch.isfinite(cost).any()):
            raise PlanningError(f"none of the {self.lm_restarts} starts reached a finite "
                                "sum of squares")
        cost = torch.where(torch.isfinite(cost), cost, torch.inf)
        best = int(torch.argmin(cost))
        return PlanResult(x=res.x[best].clone(), fval=float(cost[best]), fvals=cost,
                          iterations=res.iterations, converged=res.converged,
                          runtime=time.perf_counter() - start,
                          defect=None if defect is None else float(defect[best]))


def _starts(n: int, lower: Tensor, upper: Tensor, generator: torch.Generator,
            initial: Tensor | None) -> Tensor:
    """``n`` starting points uniform in the box, the first ones replaced by ``initial``."""
    if not bool((lower <= upper).all()):
        raise ValueError("planner bounds need lower <= upper")
    x0 = lower + (upper - lower) * torch.rand(n, lower.numel(), generator=generator,
                                              dtype=DTYPE)
    if initial is not None:
        k = min(len(initial), n)
        x0[:k] = torch.maximum(torch.minimum(initial[:k], upper), lower)
    return x0


def _value_and_grad(objective: Objective, x: Tensor) -> tuple[np.ndarray, np.ndarray]:
    """Objective values `b` and gradients `b x n`; rows whose evaluation fails
    numerically (``glx.errors.numerical_errors``) get NaN, and L-BFGS-B backs off them.

    The batch is evaluated at once; only if that fails are the rows evaluated one by
    one, so one failing restart does not end the others. Any other exception is a bug
    in the objective and propagates.
    """
    numerical = numerical_errors()
    try:
        return _batch_value_and_grad(objective, x)
    except numerical as err:
        log.warning("planner objective failed on a batch of %d (%s: %s); evaluating the "
                    "restarts one by one", len(x), type(err).__name__, err)
    f, g = np.full(len(x), np.nan), np.zeros(tuple(x.shape))
    for i in range(len(x)):
        try:
            fi, gi = _batch_value_and_grad(objective, x[i:i + 1])
            f[i], g[i] = fi[0], gi[0]
        except numerical:  # noqa: S112 - this restart fails, the others go on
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
