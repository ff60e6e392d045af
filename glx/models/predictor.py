"""Exact GP prediction from cached factors: the linear algebra of eqs. 5 and 6.

Pure torch, no GPyTorch: a shooting planner calls the model thousands of times in
sequence, and GPyTorch's posterior re-enters its linear-operator machinery on every
call. Why by hand: speed — called step by step this predictor was about 20x faster
than GPyTorch's posterior on a 41-step rollout with gradients, and the fused rollout
about 2x faster again (``docs/performance.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import torch
from torch import Tensor

from glx.models.kernels import (
    centre,
    se_cross_kernel,
    se_cross_kernel_biased,
    se_cross_kernel_log,
    se_kernel,
)


@dataclass(frozen=True)
class CovariancePoints:
    """What the posterior covariance (eq. 6 between points) needs of a set of inputs.

    Attributes:
        zs: centred scaled inputs, `... x m x P x D`; sq: their squared norms,
            `... x m x P`.
        v: ``L^-1 k(X, z)``, `... x m x N x P`, so that the posterior covariance is
            ``k(a, b) - v_a' v_b``.
    """

    zs: Tensor
    sq: Tensor
    v: Tensor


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
        xs, center, x_sq = centre(x[None] * weight[:, None, :])
        k = se_kernel(xs, x_sq, outputscale)  # eq. 2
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

    def __call__(self, z: Tensor, variance: bool = True) -> tuple[Tensor, Tensor | None]:
        """Latent mean and variance at inputs ``z`` (`B x D`), each `B x m`, in output units.

        Add ``noise_var`` for the variance of an observation. ``variance=False``
        skips the variance (``None``), the step's largest matmul. Differentiable
        in ``z`` through a hand-written backward (``_PredictStep``).
        """
        return _PredictStep.apply(z, self, variance)

    # views and derived factors of the hot loop, computed once per predictor
    @cached_property
    def _weight3(self) -> Tensor:
        return self.weight[:, None, :]

    @cached_property
    def _x_scaled_t(self) -> Tensor:
        return self.x_scaled.transpose(-1, -2).contiguous()

    @cached_property
    def _neg_center(self) -> Tensor:
        return -self.center

    @cached_property
    def _alpha_rows(self) -> Tensor:
        return self.alpha[:, None, :]

    @cached_property
    def _x_sq3(self) -> Tensor:
        return self.x_sq[:, None, :]

    @cached_property
    def _log_outputscale3(self) -> Tensor:
        return self.outputscale.log()[:, None, None]

    @cached_property
    def _bias3(self) -> Tensor:  # log sf2 - |x_n|^2 / 2, for se_cross_kernel_biased
        return (self.outputscale.log()[:, None] - 0.5 * self.x_sq)[:, None, :]

    @cached_property
    def _chol_inv(self) -> Tensor:
        return self.chol_inv_t.transpose(-1, -2).contiguous()

    @cached_property
    def _alpha3(self) -> Tensor:
        return self.alpha[..., None]

    def _forward(self, z: Tensor, variance: bool):
        """The prediction's tensors, in as few ops as possible (no autograd here).

        Returns ``(mean m x B, latent var m x B or None, zs, k, v, positive)``.
        """
        zs = torch.addcmul(self._neg_center, z[None], self._weight3)  # m x B x D
        k = se_cross_kernel_log(zs, self._x_scaled_t, self._x_sq3,
                                self._log_outputscale3)  # eq. 2, m x B x N
        mean = torch.bmm(k, self._alpha3)[..., 0]
        if not variance:
            return mean, None, zs, k, None, None
        v = torch.bmm(k, self.chol_inv_t)  # m x B x N
        latent = self.outputscale[:, None] - (v * v).sum(-1)
        return mean, latent.clamp_min(0.0), zs, k, v, latent > 0

    def mean_rollout(self, f0: Tensor, actions: Tensor, delta: Tensor | None,
                     variance: bool) -> tuple[Tensor, Tensor | None]:
        """``x_{t+1} = mu(x_t, u_t)`` (+ ``delta * x_t``), the whole rollout as one op.

        Args:
            f0: `b x d_f`; actions: `b x H x d_u`; delta: `d_f` mask of outputs
                predicted as differences, or ``None``.

        Returns:
            States `b x (H+1) x d_f` and latent variances `b x H x d_f` (output
            units, no noise) or ``None``; differentiable through ``_Rollout``.
        """
        return _Rollout.apply(f0, actions, self, delta, variance)

    def covariance_points(self, z: Tensor) -> CovariancePoints:
        """The terms of ``covariance`` for inputs ``z`` (`... x P x D`), differentiable."""
        zs = torch.addcmul(self._neg_center, z[..., None, :, :], self._weight3)  # ... m x P x D
        sq = (zs * zs).sum(-1)
        kx = se_cross_kernel(self.x_scaled, self.x_sq, zs, sq, self.outputscale)  # m x N x P
        return CovariancePoints(zs, sq, self._chol_inv @ kx)

    def covariance(self, a: CovariancePoints, b: CovariancePoints) -> Tensor:
        """Posterior covariance of the latent outputs between two point sets (eq. 6),
        ``k(a, b) - k(a, X) (K + s_n^2 I)^-1 k(X, b)``, in output units,
        `... x m x A x B` (the noise is not included)."""
        k = se_cross_kernel(a.zs, a.sq, b.zs, b.sq, self.outputscale)
        return (k - a.v.transpose(-1, -2) @ b.v) * self.var_scale[:, None, None]

    def mean_and_jacobian(self, z: Tensor) -> tuple[Tensor, Tensor]:
        """The latent mean at inputs ``z`` (`B x D`) and its Jacobian in ``z``, all at once.

        ``d mu_j / d z = weight_j * (sum_n c_n xs_n - (sum_n c_n) zs)`` with
        ``c_n = alpha_jn k_jn``, one matmul more than the mean (no autograd).

        Returns:
            ``(mean B x m, jacobian B x m x D)``, in output units.
        """
        zs = torch.addcmul(self._neg_center, z[None], self._weight3)  # m x B x D
        k = se_cross_kernel_biased(zs, self._x_scaled_t, self._bias3)  # eq. 2, m x B x N
        mean = torch.bmm(k, self._alpha3)[..., 0]
        c = k.mul_(self._alpha_rows)
        dzs = torch.baddbmm(zs * -mean[..., None], c, self.x_scaled)  # m x B x D
        return mean.transpose(0, 1), (dzs * self._weight3).transpose(0, 1)

    def mean_rollout_jacobian(self, f0: Tensor, actions: Tensor, delta: Tensor | None
                              ) -> tuple[Tensor, Tensor]:
        """The mean rollout and ``d x_t / d (u_0..u_{H-1})`` by forward mode.

        Each step's input Jacobian of the mean, ``d mu_j / d z = weight_j *
        (sum_n c_n xs_n - (sum_n c_n) zs)`` with ``c_n = alpha_jn k_jn`` (one more
        matmul than the mean), is chained through time:
        ``J_{t+1} = (A_t + diag(delta)) J_t + B_t E_t`` with ``A_t``, ``B_t`` its
        state and action blocks and ``E_t`` placing ``u_t``'s columns.

        Returns:
            States `b x (H+1) x d_f` and their Jacobian `b x (H+1) x d_f x (H d_u)`.
        """
        b, horizon, d_u = actions.shape
        d_f = f0.shape[-1]
        f, jac = f0, f0.new_zeros(b, d_f, horizon * d_u)
        states, jacobians = [f0], [jac]
        inputs = _inputs(f0, actions)
        eye_delta = torch.diag(delta) if delta is not None else None
        for t in range(horizon):
            z = inputs[t]
            z[:, :d_f] = f
            mean, _, zs, k, _, _ = self._forward(z, variance=False)
            c = k.mul_(self._alpha_rows)
            dzs = torch.baddbmm(zs * -mean[..., None], c, self.x_scaled)  # m x b x D
            grad = (dzs * self._weight3).transpose(0, 1)  # b x m x D
            step = grad[..., :d_f]
            nxt = mean.transpose(0, 1)
            if delta is not None:
                step = step + eye_delta
                nxt = nxt + f * delta
            jac = torch.bmm(step, jac)
            jac[..., t * d_u:(t + 1) * d_u] += grad[..., d_f:]
            states.append(nxt)
            jacobians.append(jac)
            f = nxt
        return torch.stack(states, dim=1), torch.stack(jacobians, dim=1)

    def _backward(self, zs: Tensor, k: Tensor, v: Tensor | None, positive: Tensor | None,
                  grad_mean: Tensor | None, grad_var: Tensor | None) -> Tensor:
        """d loss / d z of one prediction, from the loss's gradients in mean and variance.

        ``d mu / d k = alpha``, ``d sigma^2 / d k = -2 L^-T L^-1 k`` and
        ``d k_n / d z = k_n (x_n - z) * weight^2``, summed with two matmuls.
        """
        if grad_mean is not None:  # d loss / d k, m x B x N
            g = grad_mean.transpose(0, 1)[..., None] * self.alpha[:, None, :]
        else:
            g = torch.zeros_like(k)
        if v is not None and grad_var is not None:
            s = grad_var.transpose(0, 1) * self.var_scale[:, None] * positive
            g = g.addcmul_(s[..., None], torch.bmm(v, self._chol_inv), value=-2.0)
        c = g.mul_(k)
        dzs = torch.baddbmm(zs * -c.sum(-1, keepdim=True), c, self.x_scaled)  # m x B x D
        return (dzs * self._weight3).sum(0)


def _inputs(f0: Tensor, actions: Tensor) -> Tensor:
    """The rollout's GP inputs ``(x_t, u_t)`` as one `H x b x (d_f + d_u)` buffer with
    the actions filled in; each step writes its state into row ``t``.

    Why: a step is bound by its op count, and a ``torch.cat([f, u_t])`` per step was its
    costliest op (torch.profiler, b = 8, N = 205); one copy into a buffer is cheaper, by
    6 % of a steering solve with the gathers ``solve_bounded`` skips
    (``docs/performance.md``), the same numbers bit for bit.
    """
    b, horizon, d_u = actions.shape
    inputs = actions.new_empty(horizon, b, f0.shape[-1] + d_u)
    inputs[..., f0.shape[-1]:] = actions.transpose(0, 1)
    return inputs


class _Rollout(torch.autograd.Function):
    """A whole mean rollout with its gradient by hand-written backpropagation in time.

    Why by hand: the planner's objectives are rollouts of 10-61 steps, and at a
    few hundred training points a step costs what its op count costs. Recording
    each step for autograd (a node, saved tensors, the engine's bookkeeping) is
    a large share of that; here the forward runs without any graph and the
    backward walks the steps once: ``d/d f_t = dz_t[f] + delta * d/d f_{t+1}``,
    ``d/d u_t = dz_t[u]``, with ``dz_t`` from ``ExactPredictor._backward``.
    Measured in ``benchmarks/runtime.py`` (planner inner loop).
    """

    @staticmethod
    def forward(ctx, f0: Tensor, actions: Tensor, pred: ExactPredictor,
                delta: Tensor | None, variance: bool):
        f, states, variances, saved = f0, [f0], [], []
        inputs, d_f = _inputs(f0, actions), f0.shape[-1]
        for t in range(actions.shape[1]):
            z = inputs[t]
            z[:, :d_f] = f
            mean, var, zs, k, v, positive = pred._forward(z, variance)
            nxt = mean.transpose(0, 1)
            if delta is not None:
                nxt = nxt + f * delta
            states.append(nxt)
            if variance:
                variances.append(var.transpose(0, 1) * pred.var_scale)
            saved.append((zs, k, v, positive))
            f = nxt
        ctx.pred, ctx.delta, ctx.variance, ctx.steps = pred, delta, variance, saved
        ctx.d_f = f0.shape[-1]
        out_var = torch.stack(variances, dim=1) if variance else None
        return torch.stack(states, dim=1), out_var

    @staticmethod
    def backward(ctx, grad_states: Tensor | None, grad_var: Tensor | None):
        pred, delta, d_f = ctx.pred, ctx.delta, ctx.d_f
        steps = ctx.steps
        if grad_states is None:
            grad_states = torch.zeros(steps[0][0].shape[1], len(steps) + 1, d_f,
                                      dtype=steps[0][0].dtype)
        carry = grad_states[:, -1]
        grad_actions = []
        for t in range(len(steps) - 1, -1, -1):
            zs, k, v, positive = steps[t]
            gv = grad_var[:, t] if (ctx.variance and grad_var is not None) else None
            dz = pred._backward(zs, k, v, positive, carry, gv)
            grad_actions.append(dz[:, d_f:])
            carry = grad_states[:, t] + dz[:, :d_f] + (carry * delta if delta is not None else 0)
        return carry, torch.stack(grad_actions[::-1], dim=1), None, None, None


class _PredictStep(torch.autograd.Function):
    """One exact-GP prediction (eqs. 5, 6) with its gradient in closed form.

    Why by hand: at a few hundred training points a prediction costs what its op
    count costs, not its FLOPs. Autograd records ~35 small ops per prediction
    and replays as many backwards; ``ExactPredictor._backward`` is five.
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
        zs, k, v, positive = ctx.saved_tensors
        gv = grad_var if ctx.variance else None
        return ctx.pred._backward(zs, k, v, positive, grad_mean, gv), None, None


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
