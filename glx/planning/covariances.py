"""Joint posterior covariances along planned rollouts: what the information objectives
(``glx.planning.objectives``, ``glx.planning.baselines``) share."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor

from glx.models.base import DynamicsModel


def half_logdet(a: Tensor) -> Tensor:
    """``1/2 log det`` of positive-definite matrices `... x T x T` (NaN where not PD)."""
    chol, info = torch.linalg.cholesky_ex(a)
    half = chol.diagonal(dim1=-2, dim2=-1).log().sum(-1)
    return torch.where(info == 0, half, torch.full_like(half, float("nan")))


def segment_points(model: DynamicsModel, f0: Tensor, actions: Tensor, start: int) -> Any:
    """The covariance points of a mean rollout's inputs ``(x_t, u_t)``, ``t >= start``."""
    states, _ = model.mean_rollout(f0, actions, variance=False)
    return model.covariance_points(states[:, start:-1], actions[:, start:])


@dataclass(frozen=True)
class ReferenceSet:
    """Fixed inputs ``Z_R`` and the factors of their posterior covariance under one fit.

    Attributes:
        points: ``model.covariance_points`` of ``Z_R``.
        chol: Cholesky factors of ``Sigma_j(R, R)`` (with a relative jitter of
            ``JITTER`` on its diagonal), `m x R x R`.
    """

    points: Any
    chol: Tensor

    JITTER = 1e-8

    @classmethod
    def build(cls, model: DynamicsModel, f: Tensor, u: Tensor) -> ReferenceSet:
        """The reference set ``Z_R = (f, u)`` (`R x d_f`, `R x d_u`) under ``model``'s fit."""
        with torch.no_grad():
            points = model.covariance_points(f, u)
            cov = model.covariance(points, points)
            scale = cov.diagonal(dim1=-2, dim2=-1).mean(-1).clamp_min(1e-300)
            eye = torch.eye(cov.shape[-1], dtype=cov.dtype)
            chol, info = torch.linalg.cholesky_ex(cov + cls.JITTER * scale[:, None, None] * eye)
            if bool(info.any()):
                chol = torch.linalg.cholesky(cov + 1e-6 * scale[:, None, None] * eye)
        return cls(points, chol)
