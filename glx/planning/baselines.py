"""The field's exploration objectives, batched over restarts (beside the paper's, in
``glx.planning.objectives``).

* ``variance_share``: predictive variance as a share of the prior's, summed over outputs
  and steps — the uncertainty-sampling objective of greedy exploration (Buisson-Fenet,
  Solowjow & Trimpe, L4DC 2020: one step) and of receding-horizon curiosity
  (Schultheis, Belousov, Abdulsamad & Peters, CoRL 2019, ``rhc_us``: a trajectory),
  maximised through its log (``log_variance_share``: the same maximiser);
* ``optimistic_information``: OPAX's objective (Sukhija, Treven, Sancaktar, Blaes, Coros &
  Krause, NeurIPS 2023), ``sum_t sum_j log(1 + sigma_j^2 / sigma_n,j^2)`` along the
  hallucinated rollout ``x_{t+1} = mu + beta sigma * eta_t``, ``eta_t in [-1, 1]^d``;
* ``variance_reduction``: the expected reduction of the integrated predictive variance
  over a reference set (IMSPE; Cohn, Ghahramani & Jordan, JAIR 1996), per output
  ``tr[Sigma_R tau (Sigma_tau tau + s2_n I)^-1 Sigma_tau R]``, weighted;
* ``conditional_information``: the joint information of a rollout's last steps given the
  observations of its first ones (``method=reach`` with ``objective=logdet_given_prefix``).

Variances are latent (no noise) unless said; outputs are weighed by the model's own
scales, never by the evaluation's.
"""

from __future__ import annotations

import torch
from torch import Tensor

from glx.models.base import DynamicsModel
from glx.planning.covariances import ReferenceSet, half_logdet, segment_points


def variance_share(model: DynamicsModel, f0: Tensor, actions: Tensor,
                   start: int = 0) -> Tensor:
    """``sum_{t >= start} sum_j var_j(x_t, u_t) / prior_j`` along the mean rollout (eq. 15).

    ``var_j`` is output ``j``'s latent predictive variance and ``prior_j`` its prior
    variance (``DynamicsModel.prior_variance``), so each term lies in ``[0, 1]`` whatever
    the output's units: uncertainty sampling, with outputs counted alike.

    Args:
        f0: start GP states `b x d_f`; actions `b x T x d_u`.

    Returns:
        `b`.
    """
    _, var = model.mean_rollout(f0, actions)
    latent = (var - model.noise_variance()).clamp_min(0.0)
    return (latent[:, start:] / model.prior_variance()).sum((-1, -2))


def log_variance_share(model: DynamicsModel, f0: Tensor, actions: Tensor,
                       start: int = 0) -> Tensor:
    """``log variance_share``: the same maximiser, on the scale an optimiser's tolerances
    expect (near the data the shares are ~1e-4, their gradients below L-BFGS-B's ``gtol``),
    `b`."""
    return variance_share(model, f0, actions, start).clamp_min(1e-300).log()


def optimistic_rollout(model: DynamicsModel, f0: Tensor, actions: Tensor, eta: Tensor,
                       beta: float) -> tuple[Tensor, Tensor]:
    """The hallucinated rollout ``x_{t+1} = mu(x_t, u_t) + beta sigma(x_t, u_t) * eta_t``.

    Args:
        f0: `b x d_f`; actions: `b x T x d_u`; eta: `b x T x d_f`, each in ``[-1, 1]``.
        beta: the width of the optimism.

    Returns:
        ``(states b x (T+1) x d_f, latent variances b x T x d_f)``; differentiable.
    """
    noise = model.noise_variance()
    f, states, variances = f0, [f0], []
    for t in range(actions.shape[1]):
        mean, var = model.predict(f, actions[:, t])
        latent = (var - noise).clamp_min(1e-300)
        f = mean + beta * latent.sqrt() * eta[:, t]
        states.append(f)
        variances.append(latent)
    return torch.stack(states, 1), torch.stack(variances, 1)


def optimistic_information(model: DynamicsModel, f0: Tensor, actions: Tensor, eta: Tensor,
                           beta: float) -> Tensor:
    """OPAX's ``sum_t sum_j log(1 + sigma_j^2(x_t, u_t) / sigma_n,j^2)`` along the
    hallucinated rollout (``optimistic_rollout``), `b`."""
    _, latent = optimistic_rollout(model, f0, actions, eta, beta)
    return torch.log1p(latent / model.noise_variance()).sum((-1, -2))


def variance_reduction(model: DynamicsModel, f0: Tensor, actions: Tensor,
                       reference: ReferenceSet, weights: Tensor, start: int = 0) -> Tensor:
    """How much observing a rollout's inputs lowers the variance over a reference set.

    ``sum_j w_j tr[Sigma_j(R, tau) (Sigma_j(tau, tau) + s2_n,j I)^-1 Sigma_j(tau, R)]`` over
    the mean rollout's inputs ``tau`` (steps ``start`` on): the integrated variance at
    ``R`` before minus after the observations (IMSPE, up to the reference set's size).

    Args:
        reference: the reference set's points under this fit (``ReferenceSet``).
        weights: ``w_j`` per output, `d_f`.

    Returns:
        `b` (NaN where a matrix was not positive definite).
    """
    pts = segment_points(model, f0, actions, start)
    cov = model.covariance(pts, pts)  # b x m x T x T
    cross = model.covariance(pts, reference.points)  # b x m x T x R
    eye = torch.eye(cov.shape[-1], dtype=cov.dtype)
    chol, info = torch.linalg.cholesky_ex(cov + model.noise_variance()[:, None, None] * eye)
    w = torch.linalg.solve_triangular(chol, cross, upper=False)  # L^-1 Sigma(tau, R)
    reduced = (w * w).sum((-1, -2))  # b x m
    reduced = torch.where(info == 0, reduced, torch.full_like(reduced, float("nan")))
    return (reduced * weights).sum(-1)


def conditional_information(model: DynamicsModel, f0: Tensor, actions: Tensor,
                            start: int) -> Tensor:
    """The joint information of the rollout's steps ``start`` on, given observations at
    its steps before: ``sum_j 1/2 log det(I + Sigma_j(s | p) / s2_n,j)`` with
    ``Sigma_j(s | p) = Sigma_ss - Sigma_sp (Sigma_pp + s2_n I)^-1 Sigma_ps`` (the first
    steps' observations, which the iteration collects too, counted as known).

    Returns:
        `b` (NaN where a matrix was not positive definite).
    """
    points = segment_points(model, f0, actions, 0)
    cov = model.covariance(points, points)  # b x m x T x T
    noise = model.noise_variance()[:, None, None]
    if start == 0:
        seg = cov
    else:
        pp, ps, ss = cov[..., :start, :start], cov[..., :start, start:], cov[..., start:, start:]
        eye_p = torch.eye(start, dtype=cov.dtype)
        chol, bad = torch.linalg.cholesky_ex(pp + noise * eye_p)
        w = torch.linalg.solve_triangular(chol, ps, upper=False)
        seg = ss - w.transpose(-1, -2) @ w
    eye = torch.eye(seg.shape[-1], dtype=cov.dtype)
    out = half_logdet(eye + seg / noise).sum(-1)
    if start == 0:
        return out
    return torch.where((bad != 0).any(-1), torch.full_like(out, float("nan")), out)
