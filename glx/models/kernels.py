"""The squared-exponential ARD kernel of eq. 2, for the fit, eq. 3 and the predictor.

``k(z, z') = sf2 exp(-1/2 |(z - z') / l|^2)`` (eq. 2 without its noise term), with
distances as GPyTorch computes them: inputs divided by the length-scales and centred,
then the ``|a|^2 + |b|^2 - 2 a.b`` expansion, clamped at zero. Three forms:

* ``se_kernel``: the training kernel ``K`` (`b x N x N`) that the fit
  (``mll.mll_and_grad``), the reference eq. 3 (``mll.log_marginal_likelihood``) and
  the predictor's factor (``ExactPredictor.build``) all use;
* ``se_cross_kernel``: between two sets of points, out of place (autograd-safe),
  for posterior covariances between trajectories and reference sets;
* ``se_cross_kernel_log``: the predictor's test-time kernel in its hot loop, which
  adds ``log sf2`` inside the exponential instead of multiplying by ``sf2`` after it.
  That saves one `b x N` pass per prediction but rounds differently from
  ``sf2 * exp(.)``, so it is a separate function: merging the two would change
  every planned trajectory in the last bits;
* ``se_cross_kernel_biased``: the same kernel for many test points at once (multiple
  shooting linearises every step of every start in one call), with the training
  points' ``log sf2 - |x|^2 / 2`` cached: three passes over the `b x N` buffer instead
  of six, where those passes, not the product, bound the time.
"""

from __future__ import annotations

import torch
from torch import Tensor


def centre(zs: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Centre scaled inputs over their points; centring limits the expansion's cancellation.

    Args:
        zs: inputs already divided by the length-scales, `b x N x D`.

    Returns:
        ``(zs - c, c, sq)``: the centred inputs `b x N x D`, the centre ``c``
        `b x 1 x D`, and the squared norms of the centred inputs `b x N`.
    """
    c = zs.mean(dim=-2, keepdim=True)
    zs = zs - c
    return zs, c, (zs**2).sum(-1)


def se_kernel(zs: Tensor, sq: Tensor, outputscale: Tensor, *,
              zero_diagonal: bool = False) -> Tensor:
    """The training kernel matrix of eq. 2 (without noise) from centred scaled inputs.

    Args:
        zs: centred scaled inputs, `b x N x D` (from ``centre``).
        sq: their squared norms, `b x N`.
        outputscale: signal variances ``sf2``, `b`.
        zero_diagonal: set the distances on the diagonal to exact zeros, as
            GPyTorch does for a training kernel (the fit and eq. 3). The predictor
            builds its factor without it; the two agree to rounding.

    Returns:
        `b x N x N`. Computed in place on one buffer (at a few hundred points the
        elementwise passes, not the Cholesky factor, bound the fit's time), except
        the final ``sf2`` product where autograd needs ``exp``'s output.
    """
    k = torch.baddbmm(sq[:, :, None] + sq[:, None, :], zs, zs.transpose(-1, -2), alpha=-2.0)
    k.clamp_min_(0.0)
    if zero_diagonal:
        k.diagonal(dim1=-2, dim2=-1).zero_()
    k = k.mul_(-0.5).exp_()
    s = outputscale[:, None, None]
    return k * s if k.requires_grad else k.mul_(s)


def se_train_kernel(z: Tensor, lengthscale: Tensor,
                    outputscale: Tensor) -> tuple[Tensor, Tensor]:
    """Eq. 2's kernel matrix (without noise) on shared inputs for a batch of problems.

    Args:
        z: inputs, `N x D` (shared) or `b x N x D`.
        lengthscale: `b x D`; outputscale: `b`.

    Returns:
        ``(K, zs)``: `b x N x N` with exact zeros on the diagonal's distances, and
        the centred scaled inputs `b x N x D` (the fit's gradient uses them).
    """
    zs, _, sq = centre(z / lengthscale[:, None, :])
    return se_kernel(zs, sq, outputscale, zero_diagonal=True), zs


def se_cross_kernel(a: Tensor, a_sq: Tensor, b: Tensor, b_sq: Tensor,
                    outputscale: Tensor) -> Tensor:
    """Eq. 2's kernel between two point sets (without noise), differentiable.

    Args:
        a, b: centred scaled inputs (one centre for both), `... x m x A x D` and
            `... x m x B x D` (leading dimensions broadcast).
        a_sq, b_sq: their squared norms, `... x m x A` and `... x m x B`.
        outputscale: ``sf2``, `m`.

    Returns:
        `... x m x A x B`.
    """
    d2 = a_sq[..., :, None] + b_sq[..., None, :] - 2 * a @ b.transpose(-1, -2)
    return outputscale[:, None, None] * torch.exp(-0.5 * d2.clamp_min(0.0))


def se_cross_kernel_log(zs: Tensor, x_scaled_t: Tensor, x_sq: Tensor,
                        log_outputscale: Tensor) -> Tensor:
    """Eq. 2's test-to-training kernel in the predictor's fused log-space form.

    ``exp(-1/2 d2 + log sf2)``, in place on one buffer; not autograd-safe in
    general and meant for ``ExactPredictor``'s hand-differentiated forward. Kept
    apart from ``se_kernel`` because it rounds differently (see the module
    docstring).

    Args:
        zs: centred scaled test inputs, `m x B x D`.
        x_scaled_t: centred scaled training inputs, transposed, `m x D x N`.
        x_sq: their squared norms, `m x 1 x N`.
        log_outputscale: ``log sf2``, `m x 1 x 1`.

    Returns:
        `m x B x N`.
    """
    sq = torch.baddbmm((zs * zs).sum(-1, keepdim=True) + x_sq, zs, x_scaled_t, alpha=-2)
    return sq.clamp_min_(0.0).mul_(-0.5).add_(log_outputscale).exp_()


def se_cross_kernel_biased(zs: Tensor, x_scaled_t: Tensor, bias: Tensor) -> Tensor:
    """Eq. 2's test-to-training kernel as ``exp(z.x - |z|^2 / 2 + bias)``, in place.

    Args:
        zs: centred scaled test inputs, `m x B x D`.
        x_scaled_t: centred scaled training inputs, transposed, `m x D x N`.
        bias: ``log sf2 - |x_n|^2 / 2`` per training point, `m x 1 x N`.

    Returns:
        `m x B x N`; without ``se_cross_kernel_log``'s clamp of the squared distance at
        zero, so an entry may exceed ``sf2`` by a rounding.
    """
    k = torch.baddbmm(bias, zs, x_scaled_t)
    return k.add_((zs * zs).sum(-1, keepdim=True), alpha=-0.5).exp_()
