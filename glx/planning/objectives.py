"""Planning objectives of the paper (eqs. 10-18), batched over restarts.

All rollouts shoot through the GP mean, ``x_{t+1} = mu(x_t, u_t)``: the
maximum-likelihood-observation assumption (eq. 15, ``DynamicsModel.mean_rollout``).
States are GP states. Entropies use the variance of an *observation* of the next
state (eq. 6 with the kernel of eq. 2, whose ``sigma_n^2 delta_ij`` term adds the
noise variance), which bounds ``ln sigma^2`` from below by ``ln sigma_n^2`` near
the data.
"""

from __future__ import annotations

import torch
from torch import Tensor

from glx.models.base import DynamicsModel, gaussian_entropy


def point_entropy(model: DynamicsModel, f: Tensor, u: Tensor) -> Tensor:
    """Differential entropy of the prediction at one state-action pair (eqs. 8, 10, 12).

    Args:
        f: GP states `b x d_f`; u: actions `b x d_u`.

    Returns:
        `b`.
    """
    return model.entropy(f, u)


def trajectory_entropy(model: DynamicsModel, f0: Tensor, actions: Tensor) -> Tensor:
    """Sum of differential entropies along a mean rollout (eqs. 11, 16, 17; eq. 8 summed).

    ``sum_{t=0}^{T-1} H[f(x_t, u_t)]`` with ``x_{t+1} = mu(x_t, u_t)``. (Eq. 11 is
    written with variances; glx uses the entropy form of eqs. 16-17 for all.)

    Args:
        f0: start GP states `b x d_f`; actions `b x T x d_u`.

    Returns:
        `b`.
    """
    _, var = model.mean_rollout(f0, actions)
    return gaussian_entropy(var).sum(-1)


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
    b, horizon, d_u = actions.shape
    states, jac = model.mean_rollout_jacobian(f0, actions)  # b x (M+1) x d_f (x M d_u)
    err = states - (target[:, None] if target.ndim == 2 else target)
    q, r_w, q_t = Q.sqrt(), R.sqrt(), Q_T.sqrt()
    residuals = torch.cat([(err[:, :-1] * q).reshape(b, -1),
                           (actions * r_w).reshape(b, -1), err[:, -1] * q_t], dim=-1)
    n = horizon * d_u
    jac_u = torch.diag_embed(r_w.repeat(horizon)).expand(b, n, n)
    jacobian = torch.cat([(jac[:, :-1] * q[:, None]).reshape(b, -1, n), jac_u,
                          jac[:, -1] * q_t[:, None]], dim=1)
    return residuals, jacobian
