"""Eq. 3 for a batch of independent SE-ARD GPs, and its maximisation per problem.

Why by hand: GPyTorch + botorch's ``fit_gpytorch_mll`` optimise all outputs of a
batched GP as one problem, so every output runs until the slowest has converged,
and each evaluation goes through GPyTorch's module and linear-operator machinery.
Here eq. 3 is the few batched linear-algebra calls it is (kernel, Cholesky,
triangular solve), differentiated by autograd, and botorch's batched L-BFGS-B
(``fmin_l_bfgs_b_batched``) runs one independent problem per output and start:
each stops on its own test and leaves the batch. Measured in
``benchmarks/runtime.py`` (fit section) and ``benchmarks/results/runtime.md``.
It is checked against GPyTorch's ``ExactMarginalLogLikelihood`` in the tests.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from glx.errors import NumericalError
from glx.models.fitting import FitStatus, in_row_chunks
from glx.models.kernels import se_train_kernel
from glx.optim import minimize_batched
from glx.types import DTYPE


def log_marginal_likelihood(z: Tensor, y: Tensor, lengthscale: Tensor, outputscale: Tensor,
                            noise: Tensor) -> Tensor:
    """Eq. 3 for each of ``b`` independent GPs on the same inputs.

    ``-1/2 y' (K + sn2 I)^-1 y - 1/2 log|K + sn2 I| - N/2 log 2 pi``; NaN where
    ``K + sn2 I`` has no Cholesky factor. Differentiable (autograd).

    Args:
        z: inputs `N x D`; y: targets `b x N`.
        lengthscale: `b x D`; outputscale, noise: `b`.

    Returns:
        `b`.
    """
    n = z.shape[-2]
    k = se_train_kernel(z, lengthscale, outputscale)[0] + noise[:, None, None] * torch.eye(
        n, dtype=z.dtype)
    chol, info = torch.linalg.cholesky_ex(k)
    alpha = torch.cholesky_solve(y[..., None], chol)[..., 0]
    mll = (-0.5 * (y * alpha).sum(-1) - chol.diagonal(dim1=-2, dim2=-1).log().sum(-1)
           - 0.5 * n * math.log(2 * math.pi))
    return torch.where(info == 0, mll, torch.full_like(mll, float("nan")))


#: rows of a batch evaluated together by ``mll_and_grad``: about four `N x N`
#: float64 buffers per row are alive at once, kept under this many bytes. Small
#: chunks are faster, not only leaner: their buffers stay in cache, and past 32 MB
#: glibc maps every buffer anew (each page then faults on first touch): about 25 %
#: off an evaluation at N = 205 and at N = 1500 (``docs/performance.md``), the same
#: numbers bit for bit
CHUNK_BYTES = 8 * 2**20


@torch.no_grad()
def mll_and_grad(z: Tensor, y: Tensor, log_params: Tensor) -> tuple[Tensor, Tensor]:
    """Eq. 3 and its gradient in ``log_params = [log l_1..l_D, log sf2, log sn2]``.

    The gradient in closed form, ``d eq.3 / d theta = 1/2 tr(W dK/d theta)`` with
    ``W = alpha alpha' - K^-1``: ``dK/d log sf2 = K_se``, ``dK/d log sn2 = sn2 I``,
    ``dK/d log l_d = K_se * (z_d - z_d')^2 / l_d^2``; the last is summed with two
    matmuls. Autograd through the Cholesky factor gives the same numbers at 2-5x
    the cost; the `N x N` work is done in place, since at a few hundred points
    and more these elementwise passes, not the Cholesky factor, bound the time.
    Rows are processed in chunks of at most ``CHUNK_BYTES``.

    Args:
        z: inputs `N x D`; y: targets `b x N`; log_params: `b x (D+2)`.

    Returns:
        ``(mll, grad)``: `b` and `b x (D+2)`; NaN rows where K has no Cholesky factor.
    """
    n = z.shape[-2]
    rows = max(1, CHUNK_BYTES // (4 * 8 * n * n))
    return in_row_chunks(lambda y_, p_: _mll_and_grad_rows(z, y_, p_), rows, y, log_params)


def _mll_and_grad_rows(z: Tensor, y: Tensor, log_params: Tensor) -> tuple[Tensor, Tensor]:
    n, d = z.shape[-2], z.shape[-1]
    e = log_params.exp()
    ls, sf2, sn2 = e[:, :d], e[:, d], e[:, d + 1]
    k, zs = se_train_kernel(z, ls, sf2)  # K_se, in place under no_grad
    k.diagonal(dim1=-2, dim2=-1).add_(sn2[:, None])  # K = K_se + sn2 I
    chol, info = torch.linalg.cholesky_ex(k)
    ok = info == 0
    if not bool(ok.all()):  # a failed factor is partial: invert a harmless stand-in
        chol[~ok] = torch.eye(n, dtype=chol.dtype)
    alpha = torch.cholesky_solve(y[..., None], chol)  # b x N x 1
    mll = (-0.5 * (y * alpha[..., 0]).sum(-1) - chol.diagonal(dim1=-2, dim2=-1).log().sum(-1)
           - 0.5 * n * math.log(2 * math.pi))
    w = torch.cholesky_inverse(chol)
    del chol
    w = torch.baddbmm(w, alpha, alpha.transpose(-1, -2), beta=-1.0)  # alpha alpha' - K^-1
    w_diag = w.diagonal(dim1=-2, dim2=-1).clone()
    a = w.mul_(k)  # W * K: W * K_se off the diagonal
    a.diagonal(dim1=-2, dim2=-1).sub_(w_diag * sn2[:, None])  # now W * K_se everywhere
    del k
    g_ls = (zs**2 * a.sum(-1)[:, :, None]).sum(-2) - (zs * torch.bmm(a, zs)).sum(-2)
    g_sf = 0.5 * a.sum((-1, -2))
    g_sn = 0.5 * sn2 * w_diag.sum(-1)
    grad = torch.cat([g_ls, g_sf[:, None], g_sn[:, None]], dim=-1)
    mll = torch.where(ok, mll, torch.full_like(mll, float("nan")))
    return mll, torch.where(ok[:, None], grad, torch.nan)


#: ``(output of each row b, log-parameters b x P) -> (objective b, gradient b x P)``: what
#: a fit maximises for each row (an output's problem from one start), in torch
RowObjective = Callable[[Tensor, Tensor], tuple[Tensor, Tensor]]


@dataclass(frozen=True)
class FitResult:
    """The best start of each output's problem.

    Attributes:
        lengthscale: `m x D`; outputscale, noise: `m` (the GP's scaled units).
        mll: the objective per output at those values (eq. 3, or the sparse GP's
            bound), `m`.
        iterations: L-BFGS-B iterations of the winning start, `m`.
        status: how each output's winning start ended (from scipy's L-BFGS-B
            ``warnflag`` and message, ``FitStatus.from_lbfgsb``).
        messages: scipy's message per output.
        best_start: index of the winning start per output, `m`.
    """

    lengthscale: Tensor
    outputscale: Tensor
    noise: Tensor
    mll: Tensor
    iterations: list[int]
    status: list[FitStatus]
    messages: list[str]
    best_start: list[int]

    @property
    def hyper(self) -> tuple[Tensor, Tensor, Tensor]:
        """``(lengthscale, outputscale, noise)``."""
        return self.lengthscale, self.outputscale, self.noise


def maximise(objective: RowObjective, starts: Tensor, bounds: Tensor, *, n: int,
             maxiter: int = 500, ftol: float = 1e-9, gtol: float = 1e-5,
             maxcor: int = 10) -> FitResult:
    """Maximise ``objective`` for each output from several starts, each an independent
    L-BFGS-B problem (botorch's batched port, ``glx.optim``); the best start per output wins.

    Parameters are optimised as logs, ``[log l_1..l_D, log sf2, log sn2]``, within
    box bounds (L-BFGS-B handles them directly); L-BFGS-B minimises ``-objective / n``.
    The exact GP passes eq. 3 (``maximise_mll``), the sparse GP Titsias' bound.

    Args:
        objective: the value to maximise and its gradient for a batch of rows.
        starts: initial parameters `m x S x (D+2)`, not logs.
        bounds: `(D+2) x 2`, ``[low, high]`` per parameter, not logs.
        n: the number of training points (the objective's scale).

    Raises:
        glx.errors.NumericalError: where every start of an output ended non-finite.
    """
    m, s, p = starts.shape
    d = p - 2
    log_bounds = bounds.to(DTYPE).log()
    theta0 = starts.to(DTYPE).log().clamp(log_bounds[:, 0], log_bounds[:, 1]).reshape(m * s, p)

    def func(x: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        value, grad = objective(torch.from_numpy(rows) // s, torch.from_numpy(x))
        return (-value / n).numpy().copy(), (-grad / n).numpy().copy()

    xs, fs, results = minimize_batched(func, theta0.numpy(),
                                       [tuple(b) for b in log_bounds.tolist()],
                                       maxiter=maxiter, ftol=ftol, gtol=gtol, maxcor=maxcor)
    loss = fs.reshape(m, s)
    best = loss.argmin(dim=1)
    rows = torch.arange(m) * s + best
    value = -loss[torch.arange(m), best] * n
    failed = (~torch.isfinite(value)).nonzero().flatten().tolist()
    if failed:
        raise NumericalError("no start reached a finite objective (a positive-definite "
                             f"factor) for outputs {failed}")
    theta = xs[rows].exp()
    return FitResult(
        lengthscale=theta[:, :d], outputscale=theta[:, d], noise=theta[:, d + 1], mll=value,
        iterations=[int(results[r]["nit"]) for r in rows.tolist()],
        status=[FitStatus.from_lbfgsb(int(results[r]["status"]), str(results[r]["message"]))
                for r in rows.tolist()],
        messages=[str(results[r]["message"]) for r in rows.tolist()],
        best_start=best.tolist())


def maximise_mll(z: Tensor, y: Tensor, starts: Tensor, bounds: Tensor, *,
                 maxiter: int = 500) -> FitResult:
    """Maximise eq. 3 for each output from several starts (``maximise`` with
    ``mll_and_grad``).

    Args:
        z: inputs `N x D`; y: targets `m x N`.
        starts: initial parameters `m x S x (D+2)`, not logs.
        bounds: `(D+2) x 2`, ``[low, high]`` per parameter, not logs.
    """
    return maximise(lambda out, theta: mll_and_grad(z, y[out], theta), starts, bounds,
                    n=len(z), maxiter=maxiter)
