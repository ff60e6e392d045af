"""Independent box-bounded L-BFGS-B problems solved together, safe at non-finite points.

Both the planner (``glx.planning.lbfgsb``) and the hyperparameter fit
(``glx.models.mll``) hand botorch's batched L-BFGS-B port one independent problem
per row; this is the one place that decides what it sees where an objective is NaN
or infinite.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch
from torch import Tensor

NONFINITE = 1e30  # what L-BFGS-B sees where the objective is NaN or infinite

#: ``(x rows b x n, indices of those rows in the batch) -> (f b, grad b x n)``, numpy
BatchFunc = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def minimize_batched(func: BatchFunc, x0: np.ndarray, bounds: Sequence[tuple[float, float]],
                     *, maxiter: int, ftol: float, gtol: float,
                     maxcor: int) -> tuple[Tensor, Tensor, list[dict]]:
    """One L-BFGS-B per row of ``x0`` (`b x n`), each with its own stopping test.

    ``func`` is called on the rows still running. A row whose value or gradient is
    not finite sees a flat plateau far above any real value (``NONFINITE``, zero
    gradient): its line search backs off, and it stops where it starts if it starts
    there, while the other rows go on unaffected.

    Returns:
        ``(x, f, results)``: final points `b x n`, final values `b` (``inf`` for a
        row that ended at a non-finite point), and scipy's result dict per row.
    """
    def safe(x: np.ndarray, batch_indices=None) -> tuple[np.ndarray, np.ndarray]:
        idx = np.arange(len(x)) if batch_indices is None else np.asarray(batch_indices)
        f, g = func(np.ascontiguousarray(x), idx)
        bad = ~(np.isfinite(f) & np.isfinite(g).all(-1))
        f[bad], g[bad] = NONFINITE, 0.0
        return f, g

    xs, fs, results = batched_lbfgsb()(
        safe, x0, bounds=list(bounds), maxiter=maxiter, factr=None, ftol=ftol, pgtol=gtol,
        maxcor=maxcor, pass_batch_indices=True)
    fs = torch.from_numpy(np.asarray(fs, dtype=np.float64))
    fs = torch.where(torch.isfinite(fs) & (fs < NONFINITE / 2), fs,
                     torch.full_like(fs, float("inf")))
    return torch.from_numpy(xs), fs, results


def batched_lbfgsb() -> Callable[..., Any]:
    """botorch's ``fmin_l_bfgs_b_batched``, imported on first use.

    Importing botorch (and with it gpytorch) takes about half a second, which building
    and checking a run's components need not wait for; a run imports it once they are
    built, before its first iteration (``glx.run``), so that the first fit's time
    measures the fit, not the import.
    """
    from botorch.optim.batched_lbfgs_b import fmin_l_bfgs_b_batched

    return fmin_l_bfgs_b_batched
