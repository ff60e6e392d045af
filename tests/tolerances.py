"""Tolerances that say what they tolerate: float64 rounding, derived from what is compared.

Two float64 computations of one quantity that round differently — another summation
order, a batch of another size (BLAS blocks it otherwise), a vectorised transcendental
function, another formula for the same value — agree only up to a bound set by the
quantities involved, and that bound differs from CPU to CPU in what it reaches, never
in its size. Each helper below is such a bound; a test names the one that applies and
what it is applied to. Exact equality is kept only where both sides run the same
operations on the same numbers (IEEE arithmetic then gives the same bits on any CPU).

``EPS`` is float64's machine epsilon (2.2e-16): one rounding of ``x`` is at most
``EPS |x| / 2``. The bounds are the textbook ones (Higham, *Accuracy and Stability of
Numerical Algorithms*, 2002: sums §4, dot products §3.1, triangular solves and Cholesky
§8, §10), with the stated margin for the constants those bounds leave out.
"""

from __future__ import annotations

import torch

EPS = torch.finfo(torch.float64).eps


def ulps(magnitude: float, operations: float = 1.0) -> float:
    """``operations`` roundings of values of size ``magnitude``: elementwise formulas
    compared with another order of the same few operations, or with typed constants."""
    return float(operations) * EPS * float(magnitude)


def reordered_sum(terms: int, abs_sum: float) -> float:
    """Two sums of the same ``terms`` values in different orders differ by at most
    ``(terms - 1) EPS sum |x_i|`` (each within ``(terms - 1) EPS/2 sum |x_i|`` of the
    exact sum); also a dot product's, with ``abs_sum = sum |a_i b_i|``."""
    return max(terms - 1, 1) * EPS * float(abs_sum)


def conditioned(cond: float, size: int, magnitude: float, margin: float = 4.0) -> float:
    """Two backward-stable solves (Cholesky, triangular) of a system of ``size`` unknowns
    with condition number ``cond`` give solutions of size ``magnitude`` that differ by at
    most about ``2 size cond EPS magnitude``; ``margin`` covers the constants."""
    return margin * 2 * size * float(cond) * EPS * float(magnitude)


def condition_number(a: torch.Tensor) -> float:
    """The largest 2-norm condition number of a batch of symmetric positive-definite
    matrices `... x n x n` (from their eigenvalues)."""
    ev = torch.linalg.eigvalsh(a)
    return float((ev[..., -1] / ev[..., 0].clamp_min(1e-300)).max())
