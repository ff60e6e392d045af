"""Box-bounded nonlinear least squares, batched over restarts: projected Levenberg-Marquardt.

Why by hand: steering (eqs. 14, 18) is a sum of squares of residuals whose Jacobian
the model gives exactly (forward mode through the mean rollout). On the 3-link
reacher's steering problems Gauss-Newton steps converge in a median 23 iterations
(slowest of 8 starts) where L-BFGS-B, which sees only the gradient, takes 93; on the
cart-pole's 40-step swings they take about as many as L-BFGS-B, and half the problems
reach the 100-iteration cap. scipy's ``least_squares`` solves one problem at a time in
Python, where every function call is a whole rollout, while here all restarts share
each batched call. Measured in ``benchmarks/planning.py``
(``benchmarks/results/planning.md``).

The method (Nielsen's damping update; the active-set projection of projected
Gauss-Newton methods for bound constraints): at ``x`` with residuals ``r``, Jacobian
``J``, gradient ``g = J' r`` and ``H = J' J``, variables at a bound whose negative
gradient points out of the box are held; the others take the step solving
``(H + lambda diag(H)) delta = -g``, and the trial point is projected onto the box.
A trial that lowers ``1/2 |r|^2`` by a fair share of what the quadratic model
predicted is accepted and ``lambda`` shrinks; otherwise ``lambda`` grows. Each
restart stops on its own test and leaves the batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from glx.planning.base import Residuals


@dataclass(frozen=True)
class LeastSquaresResult:
    """Per restart: the final point `b x n`, ``|r|^2`` at it `b`, the iterations and
    whether the restart stopped on a tolerance (rather than ``maxiter``), `b` each."""

    x: Tensor
    cost: Tensor
    iterations: Tensor
    converged: Tensor


def _step(r: Tensor, jac: Tensor, x: Tensor, lower: Tensor, upper: Tensor,
          lam: Tensor, passes: int = 3) -> tuple[Tensor, Tensor]:
    """The projected, damped Gauss-Newton trial point and the model's predicted decrease
    of ``1/2 |r|^2`` along the step.

    Variables at a bound whose negative gradient points out of the box are held; a
    variable the step would carry across a bound is moved onto it and held, and the
    free ones are solved again (``passes`` times at most), so that clipping does not
    spoil the step of the others.
    """
    g = torch.einsum("bmn,bm->bn", jac, r)
    hess = jac.transpose(-1, -2) @ jac
    diag = hess.diagonal(dim1=-2, dim2=-1).clamp_min(1e-12)
    a = hess + torch.diag_embed(lam[:, None] * diag)
    held = ((x <= lower) & (g > 0)) | ((x >= upper) & (g < 0))
    fixed_step = torch.zeros_like(x)
    for _ in range(passes):
        free = (~held).to(x.dtype)
        rhs = -(g + (hess @ fixed_step[..., None])[..., 0]) * free
        a_free = a * free[:, :, None] * free[:, None, :] + torch.diag_embed(1.0 - free)
        chol, info = torch.linalg.cholesky_ex(a_free)
        delta = torch.cholesky_solve(rhs[..., None], chol)[..., 0]
        delta = torch.where(info[:, None] == 0, delta, rhs / diag)  # a safe fallback
        delta = delta * free + fixed_step
        trial = x + delta
        out = ~held & ((trial < lower) | (trial > upper))
        if not bool(out.any()):
            break
        clipped = torch.maximum(torch.minimum(trial, upper), lower)
        fixed_step = torch.where(out, clipped - x, fixed_step)
        held = held | out
    trial = torch.maximum(torch.minimum(x + delta, upper), lower)
    step = trial - x
    predicted = -(g * step).sum(-1) - 0.5 * (step * (hess @ step[..., None])[..., 0]).sum(-1)
    return trial, predicted


def solve_bounded(residuals: Residuals, x0: Tensor, lower: Tensor, upper: Tensor, *,
                  maxiter: int = 100, ftol: float = 1e-10, gtol: float = 1e-10,
                  lam0: float = 1e-3) -> LeastSquaresResult:
    """Minimise ``|r(x)|^2`` over ``lower <= x <= upper`` from each row of ``x0``.

    Args:
        residuals: residuals and Jacobian of a batch of points (rows independent).
        x0: starting points `b x n`, projected onto the box.
        lower, upper: bounds `n`.
        maxiter: iterations (trial steps) per restart.
        ftol: a restart stops when an accepted step lowers ``|r|^2`` by less than
            ``ftol`` times its value.
        gtol: a restart stops when its projected gradient's largest entry is below
            ``gtol`` times ``1 + |r|^2``.
        lam0: the initial damping.
    """
    x = torch.maximum(torch.minimum(x0.clone(), upper), lower)
    r, jac = (t.clone() for t in residuals(x))  # updated in place, row by row
    cost = (r * r).sum(-1)
    b = len(x)
    lam = torch.full((b,), lam0, dtype=x.dtype)
    nu = torch.full((b,), 2.0, dtype=x.dtype)
    iterations = torch.zeros(b, dtype=torch.long)
    converged = torch.zeros(b, dtype=torch.bool)
    running = torch.isfinite(cost)
    for _ in range(maxiter):
        idx = running.nonzero().flatten()
        if not len(idx):
            break
        # the running rows; while every restart runs, the tensors themselves (no gathers:
        # a step is bound by its op count, see glx.models.predictor._inputs)
        r_i, jac_i, x_i, cost_i, lam_i = ((r, jac, x, cost, lam) if len(idx) == b else
                                          (r[idx], jac[idx], x[idx], cost[idx], lam[idx]))
        g = torch.einsum("bmn,bm->bn", jac_i, r_i)
        projected = x_i - torch.maximum(torch.minimum(x_i - g, upper), lower)
        flat = projected.abs().amax(-1) <= gtol * (1 + cost_i)
        trial, predicted = _step(r_i, jac_i, x_i, lower, upper, lam_i)
        r_new, jac_new = residuals(trial)
        cost_new = (r_new * r_new).sum(-1)
        gain = 0.5 * (cost_i - cost_new)
        rho = gain / predicted.clamp_min(1e-300)
        accept = torch.isfinite(cost_new) & (gain > 0) & (rho > 1e-4)
        small = accept & (gain * 2 <= ftol * cost_i)
        iterations[idx] += 1
        a = idx[accept]
        x[a], r[a], jac[a], cost[a] = trial[accept], r_new[accept], jac_new[accept], \
            cost_new[accept]
        shrink = torch.clamp(1 - (2 * rho[accept] - 1) ** 3, min=1 / 3)
        lam[a], nu[a] = lam[a] * shrink, 2.0
        rejected = idx[~accept]
        lam[rejected], nu[rejected] = lam[rejected] * nu[rejected], nu[rejected] * 2
        # damping past 1e16: no step lowers the cost any more. Where the trials are finite
        # that is the floating-point floor of a minimum (converged); where they are not,
        # the residuals fail near x (stopped, not converged)
        stalled = lam[idx] > 1e16
        converged[idx[flat | small | (stalled & torch.isfinite(cost_new))]] = True
        running[idx[flat | small | stalled]] = False
    return LeastSquaresResult(x=x, cost=cost, iterations=iterations, converged=converged)
