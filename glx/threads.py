"""The run's threads: torch's intra-op threads and the BLAS libraries' thread pools."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch
from threadpoolctl import threadpool_limits


@contextmanager
def thread_limits(threads: int | None) -> Iterator[None]:
    """Cap torch's intra-op threads and the BLAS libraries' threads (``None``: leave them).

    scipy's L-BFGS-B (the planner's and the fit's) makes thousands of tiny BLAS calls,
    and an idle-spinning OpenBLAS thread pool makes each many times slower (measured in
    ``docs/performance.md``; the numbers are the same either way). threadpoolctl caps
    only the libraries loaded so far, so scipy's own BLAS is loaded first
    (``scipy.optimize``, which the fit and the planner import on first use).
    """
    import scipy.optimize  # noqa: F401

    if threads:
        torch.set_num_threads(int(threads))
    with threadpool_limits(limits=int(threads) if threads else None, user_api="blas"):
        yield
