"""Property tests (hypothesis): the metrics' and the planner's invariants on arbitrary input."""

from __future__ import annotations

import math

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from glx.evaluation import exploration_ratio, rmse
from glx.planning import LbfgsbPlanner

D = torch.float64
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@st.composite
def predictions(draw):
    """``(pred, true)``: pred differs from true by 0 or by at least 1e-6 per entry."""
    n = draw(st.integers(1, 30))
    true = draw(arrays(np.float64, (n, 3), elements=finite))
    size = draw(arrays(np.float64, (n, 3), elements=st.floats(1e-6, 1e3)))
    sign = draw(arrays(np.int8, (n, 3), elements=st.sampled_from([-1, 0, 1])))
    return torch.from_numpy(true + sign * size), torch.from_numpy(true)


@settings(max_examples=60, deadline=None)
@given(predictions())
def test_rmse_is_non_negative_and_zero_only_for_a_perfect_model(pair):
    pred, true = pair
    err = rmse(pred, true)
    assert bool((err >= 0).all())
    assert torch.equal(rmse(true, true), torch.zeros(3, dtype=D))
    differs = (pred != true).any(0)
    assert bool((err[differs] > 0).all()) and bool((err[~differs] == 0).all())


@st.composite
def grids(draw):
    """Bin counts per dimension and visited states in (and around) the box [-1, 1]^g."""
    bins = draw(st.lists(st.integers(1, 6), min_size=1, max_size=5))
    n = draw(st.integers(1, 40))
    return bins, draw(arrays(np.float64, (n, len(bins)), elements=st.floats(-1.5, 1.5)))


@settings(max_examples=60, deadline=None)
@given(grids())
def test_exploration_ratio_is_a_fraction_that_never_decreases(case):
    bins, q = case
    q = torch.from_numpy(q)
    low, high = -torch.ones(len(bins), dtype=D), torch.ones(len(bins), dtype=D)
    ratios = [exploration_ratio(q[:k], low, high, bins) for k in range(1, len(q) + 1)]
    assert all(0.0 <= r <= 1.0 for r in ratios)
    assert ratios == sorted(ratios)
    # brute force: the distinct cells of the in-box states
    inside = ((q >= low) & (q <= high)).all(-1)
    cells = {tuple(min(int(math.floor((v + 1) / 2 * b)), b - 1) for v, b in zip(row, bins,
                                                                                 strict=True))
             for row in q[inside].tolist()}
    assert ratios[-1] == len(cells) / math.prod(bins)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 4).flatmap(lambda n: st.tuples(
    arrays(np.float64, n, elements=st.floats(-5, 5)),
    arrays(np.float64, n, elements=st.floats(0.01, 5)),
    arrays(np.float64, n, elements=st.floats(-10, 10)))), st.integers(0, 2**31 - 1))
def test_planned_points_stay_inside_arbitrary_bounds(box, seed):
    low, width, center = (torch.from_numpy(a) for a in box)
    high = low + width

    def objective(x):  # a quadratic whose minimum may lie outside the box
        return ((x - center) ** 2).sum(-1) + torch.sin(3 * x).sum(-1)

    res = LbfgsbPlanner(restarts=3, maxiter=30).minimize(
        objective, low, high, torch.Generator().manual_seed(seed))
    assert bool(((res.x >= low) & (res.x <= high)).all())
    assert math.isfinite(res.fval) and res.fval == float(res.fvals.min())
