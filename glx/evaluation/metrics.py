"""The paper's evaluation criteria (§IV.B), as plain tensor functions."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor


def rmse(pred: Tensor, true: Tensor) -> Tensor:
    """Root mean square error per dimension (eqs. 20, 23).

    Args:
        pred, true: `N x d`.

    Returns:
        `d`.
    """
    return (pred - true).pow(2).mean(0).sqrt()


def mape(pred: Tensor, true: Tensor, eps: float = 1e-6) -> Tensor:
    """Mean absolute percentage error per dimension (eqs. 21, 24), as a fraction.

    The paper's formula ``mean |(pred - true) / true|``. The only guard is that
    ``|true|`` is floored at ``eps`` so an exact zero does not divide; true values
    near zero still inflate MAPE, exactly as the formula does.

    Args:
        pred, true: `N x d`.

    Returns:
        `d`.
    """
    return ((pred - true).abs() / true.abs().clamp_min(eps)).mean(0)


def exploration_ratio(q: Tensor, low: Tensor, high: Tensor, bins: Sequence[int]) -> float:
    """Fraction of grid cells visited (eq. 25).

    The box ``[low, high]`` is cut into ``bins`` equal cells per dimension; a state
    visits the cell it falls in. States outside the box visit no cell. Cells are
    counted as distinct index rows and the total with Python integers, so the
    ratio is exact for any number of grid dimensions (a flat cell index would
    overflow int64 beyond about 18 ten-bin dimensions).

    Args:
        q: visited states in grid coordinates, `N x g`.
        low, high: the box, `g` each.
        bins: cells per dimension, `g`.
    """
    bins_t = torch.as_tensor(list(bins))
    inside = ((q >= low) & (q <= high)).all(-1)
    q = q[inside]
    idx = ((q - low) / (high - low) * bins_t).floor().long()
    idx = torch.minimum(idx, bins_t - 1)  # the upper edge belongs to the last cell
    n_visited = torch.unique(idx, dim=0).shape[0] if len(idx) else 0
    return n_visited / math.prod(int(b) for b in bins)


def nlpd(mean: Tensor, var: Tensor, true: Tensor) -> Tensor:
    """Negative log predictive density per dimension, the mean over points of
    ``1/2 log(2 pi var) + (true - mean)^2 / (2 var)``: low where the model is accurate
    *and* its variance says how accurate (calibrated), unlike the RMSE.

    Args:
        mean, var: the predictive mean and variance (of an observation), `N x d`.
        true: `N x d`.

    Returns:
        `d`.
    """
    var = var.clamp_min(1e-300)
    return (0.5 * torch.log(2 * math.pi * var) + 0.5 * (true - mean) ** 2 / var).mean(0)


def calibration(z: Tensor, distance: Tensor, edges: Sequence[float]) -> dict[str, list]:
    """Standardised errors binned by distance from the data: where a model is
    over-confident (``rms_z`` above 1) and where under-confident (below 1).

    Args:
        z: standardised errors ``(true - mean) / sd``, `N x d` (pooled over dimensions).
        distance: each point's distance to the nearest training input, `N`.
        edges: the bins' lower edges, ascending (the last bin is open).

    Returns:
        ``{"edges": edges, "n": points per bin, "rms_z": RMS of z per bin (None: empty)}``.
    """
    lower = torch.as_tensor(list(edges), dtype=distance.dtype)
    which = torch.bucketize(distance, lower, right=True) - 1
    n, rms = [], []
    for b in range(len(lower)):
        zb = z[which == b]
        n.append(int(len(zb)))
        rms.append(float(zb.pow(2).mean().sqrt()) if len(zb) else None)
    return {"edges": [float(e) for e in lower], "n": n, "rms_z": rms}
