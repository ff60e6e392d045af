"""An exact posterior conditioned on more data without a refit: the block update of
``ExactPredictor``'s factors (closed-loop execution, ``DynamicsModel.condition``)."""

from __future__ import annotations

import torch
from torch import Tensor

from glx.models.kernels import se_cross_kernel, se_kernel
from glx.models.predictor import ExactPredictor, _cholesky


def extended(pred: ExactPredictor, x_new: Tensor, y: Tensor) -> ExactPredictor:
    """``pred``'s posterior conditioned on more training points, its hyperparameters held.

    The Cholesky factor grows by a block, ``L' = [[L, 0], [B, C]]`` with
    ``B = K_21 L^-T`` and ``C C' = K_22 + s_n^2 I - B B'``, and its inverse by
    ``[[L^-1, 0], [-C^-1 B L^-1, C^-1]]``: ``O(N^2 k)`` for ``k`` new points, where a
    rebuild costs ``O(N^3)``. The noise (and any jitter the factor needed) is held.

    Args:
        x_new: the new raw inputs, `k x D`.
        y: the targets of every point, old then new, in the GP's units, `m x (N+k)`.
    """
    xs2 = torch.addcmul(-pred.center, x_new[None], pred.weight[:, None, :])  # m x k x D
    sq2 = (xs2 * xs2).sum(-1)
    noise = pred.noise_var / pred.var_scale  # the GP's units, jitter included
    k12 = se_cross_kernel(pred.x_scaled, pred.x_sq, xs2, sq2, pred.outputscale)
    k22 = se_kernel(xs2, sq2, pred.outputscale)
    eye = torch.eye(len(x_new), dtype=x_new.dtype)
    b = k12.transpose(-1, -2) @ pred.chol_inv_t  # m x k x N
    chol, _ = _cholesky(k22 + noise[:, None, None] * eye - b @ b.transpose(-1, -2))
    c_inv = torch.linalg.solve_triangular(chol, eye.expand_as(chol), upper=False)
    chol_inv = pred.chol_inv_t.transpose(-1, -2)
    lower = -(c_inv @ b) @ chol_inv  # m x k x N
    n, k = chol_inv.shape[-1], len(x_new)
    full = chol_inv.new_zeros(len(noise), n + k, n + k)
    full[:, :n, :n], full[:, n:, :n], full[:, n:, n:] = chol_inv, lower, c_inv
    chol_inv_t = full.transpose(-1, -2).contiguous()
    out = pred.var_scale.sqrt()
    alpha = (chol_inv_t @ (full @ y[..., None]))[..., 0] * out[:, None]
    return ExactPredictor(torch.cat([pred.x_scaled, xs2], 1), pred.center,
                          torch.cat([pred.x_sq, sq2], 1), pred.weight, pred.outputscale,
                          alpha, chol_inv_t, pred.var_scale, pred.noise_var,
                          pred.log_likelihood, pred.jitter)
