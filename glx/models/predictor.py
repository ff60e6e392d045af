"""Exact GP prediction from cached factors: the linear algebra of eqs. 5 and 6.

Pure torch, no GPyTorch: a shooting planner calls the model thousands of times in
sequence, and GPyTorch's posterior re-enters its linear-operator machinery on every
call. On a 41-step mean rollout with gradients (8 restarts, N = 205) this predictor
took 36 ms against 622 ms for GPyTorch's posterior (``python benchmarks/speed.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass(frozen=True)
class ExactPredictor:
    """Fast exact GP prediction from cached factors (eqs. 5, 6).

    Built once per fit. For each output ``j`` it keeps the scaled training inputs
    ``X / l_j``, ``alpha_j = (K_j + s_n^2 I)^{-1} y_j`` and ``L_j^{-1}`` where
    ``L_j L_j^T = K_j + s_n^2 I``. A prediction is then three batched matmuls,
    differentiable in the test inputs: GPyTorch's posterior re-enters its
    linear-operator machinery on every call, which is 10-20x slower for the
    thousands of sequential calls a shooting planner makes.
    Input and output scalings are folded into the cached factors, so a call
    costs no extra normalisation.

    Shapes: ``m`` outputs, ``N`` training points, ``D`` inputs.
    """

    x_scaled: Tensor  # m x N x D, centred
    center: Tensor  # m x 1 x D
    x_sq: Tensor  # m x N
    weight: Tensor  # m x D: input_scale / lengthscale
    outputscale: Tensor  # m
    alpha: Tensor  # m x N, times output_scale
    chol_inv_t: Tensor  # m x N x N, L^{-T}
    var_scale: Tensor  # m: output_scale^2
    noise_var: Tensor  # m: noise variance (plus any jitter) in output units
    log_likelihood: Tensor  # m: eq. 3 per output, in the GP's units
    jitter: float  # added to the noise variance where K + s_n^2 I was not positive definite

    @classmethod
    def build(cls, x: Tensor, y: Tensor, lengthscale: Tensor, outputscale: Tensor,
              noise: Tensor, *, input_scale: Tensor | None = None,
              output_scale: Tensor | None = None) -> ExactPredictor:
        """Factorise once.

        Args:
            x: training inputs, `N x D`.
            y: training targets in the GP's units, `m x N`.
            lengthscale: `m x D`, in units of ``x * input_scale``; ``inf`` for an
                input the GP does not use.
            outputscale, noise: signal and noise variances in the GP's units, `m`.
            input_scale: the GP sees ``x * input_scale`` (plus a shift, which an
                SE kernel does not feel), `D`; default 1.
            output_scale: predictions are ``output_scale`` times the GP's, `m`;
                default 1.
        """
        m = y.shape[0]
        ones = torch.ones((), dtype=x.dtype)
        weight = (input_scale if input_scale is not None else ones) / lengthscale
        out = output_scale if output_scale is not None else ones.expand(m)
        xs = x[None] * weight[:, None, :]
        # Centring before the |a|^2 + |b|^2 - 2ab expansion limits cancellation.
        center = xs.mean(dim=1, keepdim=True)
        xs = xs - center
        x_sq = (xs**2).sum(-1)
        k = cls._kernel(xs, xs, x_sq, x_sq, outputscale)
        n = x.shape[0]
        eye = torch.eye(n, dtype=x.dtype)
        chol, jitter = _cholesky(k + noise[:, None, None] * eye)
        alpha = torch.cholesky_solve(y[..., None], chol)[..., 0]
        chol_inv = torch.linalg.solve_triangular(chol, eye.expand_as(chol), upper=False)
        # eq. 3: -1/2 y' K^-1 y - 1/2 log|K| - N/2 log 2 pi, with log|K| = 2 sum log diag L
        log_lik = (-0.5 * (y * alpha).sum(-1) - chol.diagonal(dim1=-2, dim2=-1).log().sum(-1)
                   - 0.5 * n * math.log(2 * math.pi))
        return cls(xs, center, x_sq, weight, outputscale, alpha * out[:, None],
                   chol_inv.transpose(-1, -2), out**2, (noise + jitter) * out**2, log_lik,
                   jitter)

    @staticmethod
    def _kernel(a: Tensor, b: Tensor, a_sq: Tensor, b_sq: Tensor, outputscale: Tensor):
        sq = a_sq[..., :, None] + b_sq[..., None, :] - 2 * a @ b.transpose(-1, -2)
        return outputscale[:, None, None] * torch.exp(-0.5 * sq.clamp_min(0.0))

    def __call__(self, z: Tensor, variance: bool = True) -> tuple[Tensor, Tensor | None]:
        """Latent mean and variance at inputs ``z`` (`B x D`), each `B x m`, in output units.

        Add ``noise_var`` for the variance of an observation. ``variance=False``
        skips the variance (``None``), the step's largest matmul. Differentiable
        in ``z`` through a hand-written backward (``_PredictStep``).
        """
        return _PredictStep.apply(z, self, variance)

    def _forward(self, z: Tensor, variance: bool):
        zs = z[None] * self.weight[:, None, :] - self.center  # m x B x D
        k = self._kernel(zs, self.x_scaled, (zs**2).sum(-1), self.x_sq, self.outputscale)
        mean = (k @ self.alpha[..., None])[..., 0]
        if not variance:
            return mean, None, zs, k, None, None
        v = k @ self.chol_inv_t  # m x B x N
        latent = self.outputscale[:, None] - (v**2).sum(-1)
        return mean, latent.clamp_min(0.0), zs, k, v, latent > 0


class _PredictStep(torch.autograd.Function):
    """One exact-GP prediction with its gradient in closed form (eqs. 5, 6).

    Why by hand: a shooting planner chains tens of these steps per objective
    evaluation, and at a few hundred training points each step costs what its
    op count costs, not what its FLOPs cost. Autograd records ~35 small ops per
    step and replays as many backwards; this backward is five:
    ``d mu / d k = alpha``, ``d sigma^2 / d k = -2 L^-T L^-1 k``, and
    ``d k_n / d z = k_n (x_n - z) / l^2``, summed with two matmuls. Measured on a
    41-step cart-pole rollout, 8 restarts, N = 205: see benchmarks/results/runtime.md.
    """

    @staticmethod
    def forward(ctx, z: Tensor, pred: ExactPredictor, variance: bool):
        mean, var, zs, k, v, positive = pred._forward(z, variance)
        ctx.pred, ctx.variance = pred, variance
        ctx.save_for_backward(zs, k, v, positive)
        out_var = None if var is None else (var.transpose(0, 1) * pred.var_scale)
        return mean.transpose(0, 1), out_var

    @staticmethod
    def backward(ctx, grad_mean: Tensor | None, grad_var: Tensor | None):
        pred = ctx.pred
        zs, k, v, positive = ctx.saved_tensors
        g = torch.zeros_like(k)  # d loss / d k, m x B x N
        if grad_mean is not None:
            g = g + grad_mean.transpose(0, 1)[..., None] * pred.alpha[:, None, :]
        if ctx.variance and grad_var is not None:
            s = grad_var.transpose(0, 1) * pred.var_scale[:, None] * positive
            g = g - 2 * s[..., None] * (v @ pred.chol_inv_t.transpose(-1, -2))
        c = g * k
        dzs = c @ pred.x_scaled - c.sum(-1, keepdim=True) * zs  # m x B x D
        return (dzs * pred.weight[:, None, :]).sum(0), None, None


_cholesky_ex = torch.linalg.cholesky_ex  # one name to patch when testing the fallbacks
#: relative jitters tried, in turn, where a kernel matrix is not positive definite
JITTERS = (1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4)


def _cholesky(k: Tensor) -> tuple[Tensor, float]:
    """Cholesky factors of a batch `m x N x N`; escalate a diagonal jitter on failure.

    Returns the factors and the jitter added to every diagonal (0.0 when none was
    needed), ``JITTERS`` times the largest diagonal entry. Raises
    ``torch.linalg.LinAlgError`` if even the largest jitter fails.
    """
    chol, info = _cholesky_ex(k)
    if not bool(info.any()):
        return chol, 0.0
    eye = torch.eye(k.shape[-1], dtype=k.dtype)
    scale = float(k.diagonal(dim1=-2, dim2=-1).abs().max())
    for rel in JITTERS:
        chol, info = _cholesky_ex(k + rel * scale * eye)
        if not bool(info.any()):
            return chol, rel * scale
    raise torch.linalg.LinAlgError(
        f"kernel matrix not positive definite even with jitter {JITTERS[-1] * scale:.3g}")
