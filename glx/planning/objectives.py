"""Planning objectives of the paper (eqs. 10-18), batched over restarts.

All rollouts shoot through the GP mean, ``x_{t+1} = mu(x_t, u_t)``: the
maximum-likelihood-observation assumption (eq. 15, ``DynamicsModel.mean_rollout``).
States are GP states. Entropies use the variance of an *observation* of the next
state (eq. 6 with the kernel of eq. 2, whose ``sigma_n^2 delta_ij`` term adds the
noise variance), which bounds ``ln sigma^2`` from below by ``ln sigma_n^2`` near
the data.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import torch
from torch import Tensor

from glx.models.base import DynamicsModel, gaussian_entropy
from glx.planning.baselines import conditional_information, log_variance_share
from glx.planning.covariances import ReferenceSet, half_logdet, segment_points


def point_entropy(model: DynamicsModel, f: Tensor, u: Tensor) -> Tensor:
    """Differential entropy of the prediction at one state-action pair (eqs. 8, 10, 12).

    Args:
        f: GP states `b x d_f`; u: actions `b x d_u`.

    Returns:
        `b`.
    """
    return model.entropy(f, u)


def trajectory_entropy(model: DynamicsModel, f0: Tensor, actions: Tensor,
                       start: int = 0) -> Tensor:
    """Sum of differential entropies along a mean rollout (eqs. 11, 16, 17; eq. 8 summed).

    ``sum_{t=start}^{T-1} H[f(x_t, u_t)]`` with ``x_{t+1} = mu(x_t, u_t)``. (Eq. 11 is
    written with variances; glx uses the entropy form of eqs. 16-17 for all.)

    Args:
        f0: start GP states `b x d_f`; actions `b x T x d_u`.
        start: the first step of the scored segment (the paper's problems: 0).

    Returns:
        `b`.
    """
    _, var = model.mean_rollout(f0, actions)
    return gaussian_entropy(var[:, start:]).sum(-1)


def reach_cost(model: DynamicsModel, f0: Tensor, actions: Tensor, target: Tensor,
               Q: Tensor, R: Tensor, Q_T: Tensor) -> Tensor:  # noqa: N803
    """Quadratic cost of steering to ``target`` through the GP mean (eqs. 14, 18).

    ``sum_{t=0}^{M-1} [(x_t - x*)' Q (x_t - x*) + u_t' R u_t] + (x_M - x*)' Q_T (x_M - x*)``
    with diagonal ``Q``, ``R``, ``Q_T``.

    Args:
        f0: start GP states `b x d_f`; actions `b x M x d_u`.
        target: GP-state target, `b x d_f` or `d_f`.
        Q, Q_T: diagonals of Q and Q_T, `d_f`; R: diagonal of R, `d_u`.

    Returns:
        `b`.
    """
    states, _ = model.mean_rollout(f0, actions, variance=False)  # the cost needs no variance
    err = states - (target[:, None] if target.ndim == 2 else target)
    running = (err[:, :-1] ** 2 * Q).sum((-1, -2)) + (actions**2 * R).sum((-1, -2))
    return running + (err[:, -1] ** 2 * Q_T).sum(-1)


def reach_residuals(model: DynamicsModel, f0: Tensor, actions: Tensor, target: Tensor,
                    Q: Tensor, R: Tensor, Q_T: Tensor) -> tuple[Tensor, Tensor]:  # noqa: N803
    """The reach cost of eqs. 14 and 18 as residuals: ``reach_cost = |r|^2``.

    ``r = [sqrt(Q) (x_t - x*) for t < M; sqrt(R) u_t for t < M; sqrt(Q_T) (x_M - x*)]``,
    with the Jacobian in the actions exact (``DynamicsModel.mean_rollout_jacobian``).

    Args:
        f0: start GP states `b x d_f`; actions `b x M x d_u`.
        target: GP-state target, `b x d_f` or `d_f`.
        Q, Q_T: diagonals of Q and Q_T, `d_f`; R: diagonal of R, `d_u`.

    Returns:
        ``(r, J)``: `b x m` and `b x m x (M d_u)` with ``m = M (d_f + d_u) + d_f``.
    """
    states, jac = model.mean_rollout_jacobian(f0, actions)  # b x (M+1) x d_f (x M d_u)
    return reach_residuals_of(states, jac, actions, target, Q, R, Q_T)


def reach_residuals_of(states: Tensor, jac: Tensor, actions: Tensor, target: Tensor,
                       Q: Tensor, R: Tensor, Q_T: Tensor) -> tuple[Tensor, Tensor]:  # noqa: N803
    """The residuals of eqs. 14 and 18 and their Jacobian in the actions from a
    trajectory's states `b x (M+1) x d_f` and their Jacobian `b x (M+1) x d_f x (M d_u)`
    (a mean rollout's, or a multiple-shooting linearisation's)."""
    b, horizon, d_u = actions.shape
    err = states - (target[:, None] if target.ndim == 2 else target)
    q, r_w, q_t = Q.sqrt(), R.sqrt(), Q_T.sqrt()
    residuals = torch.cat([(err[:, :-1] * q).reshape(b, -1),
                           (actions * r_w).reshape(b, -1), err[:, -1] * q_t], dim=-1)
    n = horizon * d_u
    jac_u = torch.diag_embed(r_w.repeat(horizon)).expand(b, n, n)
    jacobian = torch.cat([(jac[:, :-1] * q[:, None]).reshape(b, -1, n), jac_u,
                          jac[:, -1] * q_t[:, None]], dim=1)
    return residuals, jacobian


def trajectory_information(model: DynamicsModel, f0: Tensor, actions: Tensor,
                           start: int = 0) -> Tensor:
    """The information a trajectory's observations give about the GP (a log-determinant).

    ``sum_j 1/2 log det(I + Sigma_j(tau, tau) / s2_n,j)`` over the inputs
    ``tau = {(x_t, u_t) : start <= t < T}`` of the mean rollout (eq. 15), with
    ``Sigma_j`` the posterior covariance of output ``j`` under the current fit: the
    mutual information between the observations along ``tau`` and the GP, so
    correlated points count once. The entropy sum of eqs. 11, 16 and 17 is its
    diagonal (independent-points) form, up to constants.

    Args:
        f0: start GP states `b x d_f`; actions `b x T x d_u`.
        start: the first step of the scored segment.

    Returns:
        `b` (NaN where a matrix was not positive definite).
    """
    pts = segment_points(model, f0, actions, start)
    cov = model.covariance(pts, pts)  # b x m x T' x T'
    eye = torch.eye(cov.shape[-1], dtype=cov.dtype)
    return half_logdet(eye + cov / model.noise_variance()[:, None, None]).sum(-1)


def mutual_information(model: DynamicsModel, f0: Tensor, actions: Tensor,
                       reference: ReferenceSet, start: int = 0) -> Tensor:
    """What a trajectory's observations tell about the GP at a reference set.

    ``I(y_tau; f(Z_R) | D) = sum_j 1/2 [log det(Sigma_j(tau, tau) + s2_n,j I)
    - log det(Sigma_j(tau, tau) - Sigma_j(tau, R) Sigma_j(R, R)^-1 Sigma_j(R, tau)
    + s2_n,j I)]`` over the mean rollout's inputs ``tau`` (steps ``start`` on), with
    ``Sigma_j`` the posterior covariances under the current fit (Krause, Singh &
    Guestrin 2008; Capone et al. 2020). It is ``I(y_tau; f) - I(y_tau; f | f(Z_R))``:
    ``trajectory_information`` less what the observations tell beyond the reference set,
    so it tends to ``trajectory_information`` as ``Z_R`` pins the GP down along the
    rollout (``Sigma_j(tau, tau | R)`` well below ``s2_n,j``).

    Args:
        f0: start GP states `b x d_f`; actions `b x T x d_u`.
        reference: the reference set's factors under this fit.
        start: the first step of the scored segment.

    Returns:
        `b` (NaN where a matrix was not positive definite).
    """
    pts = segment_points(model, f0, actions, start)
    cov = model.covariance(pts, pts)  # b x m x T x T
    cross = model.covariance(pts, reference.points)  # b x m x T x R
    w = torch.linalg.solve_triangular(reference.chol, cross.transpose(-1, -2), upper=False)
    noise = model.noise_variance()[:, None, None] * torch.eye(cov.shape[-1], dtype=cov.dtype)
    conditioned = cov - w.transpose(-1, -2) @ w
    return (half_logdet(cov + noise) - half_logdet(conditioned + noise)).sum(-1)


#: ``(model, start GP states b x d_f, actions b x T x d_u) -> b``: a trajectory's value
TrajectoryObjective = Callable[[DynamicsModel, Tensor, Tensor], Tensor]

#: ``method.objective`` -> what a method maximises along its scored segment
TRAJECTORY_OBJECTIVES = {
    "entropy_sum": trajectory_entropy,  # the paper's: eq. 8 summed over the steps
    "logdet": trajectory_information,   # the segment's joint information (a log-det)
    "variance_sum": log_variance_share,  # uncertainty sampling (RHC's rhc_us), through its log
    # the segment's joint information given the observations before it (reach)
    "logdet_given_prefix": conditional_information,
}


def segment_objective(objective: str, start: int = 0) -> TrajectoryObjective:
    """The trajectory objective named ``objective`` (``TRAJECTORY_OBJECTIVES``), scored on
    the steps from ``start`` on; a one-line ``ValueError`` for an unknown name."""
    if objective not in TRAJECTORY_OBJECTIVES:
        raise ValueError(f"method.objective must be one of {list(TRAJECTORY_OBJECTIVES)}, got "
                         f"{objective!r}")
    return partial(TRAJECTORY_OBJECTIVES[objective], start=start)
