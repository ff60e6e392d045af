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
