"""How a GP model's hyperparameter fit ends, falls back and is reported.

Shared by every model that fits hyperparameters (the exact and the sparse GP): a fit
that fails numerically keeps the run alive on the previous fit's hyperparameters (the initial ones
at the first fit); hyperparameters that give no Cholesky factor even with jitter are
replaced by the previous fit's; and the report recorded under ``fit`` in
``metrics.jsonl`` has the same keys whichever model and fitter produced it:

``status`` (a ``FitStatus`` value), ``message``, ``iterations``, ``fallback``
(``None``, ``"previous"`` or ``"initial"``), the fitter's own keys (the batched fit's
``best_start``), then ``mll``, ``jitter`` and ``hyperparameters`` of the model as it
now predicts.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any, TypeVar

import torch

from glx.errors import numerical_errors

log = logging.getLogger(__name__)

#: the model's hyperparameters, in whatever form the model keeps them
H = TypeVar("H")
#: a GP's ``(lengthscale m x D, outputscale m, noise m)``, in its scaled units
Hyper = tuple[torch.Tensor, torch.Tensor, torch.Tensor]


def in_row_chunks(fn: Callable[..., tuple[torch.Tensor, ...]], rows: int,
                  *batched: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """``fn(*batched)`` on at most ``rows`` rows at a time, its outputs concatenated.

    For a fit's objective whose rows (outputs x starts) are independent problems: the
    chunk bounds the buffers alive at once (``mll.CHUNK_BYTES``, ``sgpr.CHUNK_BYTES``).
    """
    n = len(batched[0])
    if n <= rows:
        return fn(*batched)
    parts = [fn(*(t[i:i + rows] for t in batched)) for i in range(0, n, rows)]
    return tuple(torch.cat(p) for p in zip(*parts, strict=True))


class FitStatus(StrEnum):
    """How a hyperparameter fit ended (after botorch's ``OptimizationStatus``).

    The values are the strings recorded in ``metrics.jsonl``.
    """

    #: L-BFGS-B met its own tolerance
    CONVERGED = "converged"
    #: L-BFGS-B stopped at its iteration (or evaluation) limit; the result is used
    MAXITER = "maxiter"
    #: L-BFGS-B stopped in its line search, routine near bounds; the result is used
    LINE_SEARCH = "line_search"
    #: another L-BFGS-B stop; the result is used
    STOPPED = "stopped"
    #: the fit raised, or its result gave no Cholesky factor: see ``fallback``
    FAILED = "failed"

    @classmethod
    def from_lbfgsb(cls, warnflag: int, message: str) -> FitStatus:
        """The status of one L-BFGS-B problem from scipy's ``warnflag`` and message.

        ``warnflag`` 0: converged; 1: iteration or evaluation limit; 2: another
        stop, named in ``message`` (``ABNORMAL_TERMINATION_IN_LNSRCH`` for the
        line search).
        """
        if warnflag == 0:
            return cls.CONVERGED
        if warnflag == 1:
            return cls.MAXITER
        return cls.LINE_SEARCH if "LNSRCH" in message else cls.STOPPED

    @classmethod
    def overall(cls, statuses: Iterable[FitStatus]) -> FitStatus:
        """One status for a fit of several problems: the most serious any of them had.

        ``failed``, then ``maxiter``, ``line_search``, ``stopped``; ``converged``
        only if every problem converged.
        """
        present = set(statuses)
        return next((s for s in _SEVERITY if s in present), cls.CONVERGED)


_SEVERITY = (FitStatus.FAILED, FitStatus.MAXITER, FitStatus.LINE_SEARCH, FitStatus.STOPPED)


@dataclass(frozen=True)
class FitOutcome:
    """What a fitter says about its run.

    Attributes:
        status: how it ended.
        message: the optimiser's message (or the error that made it fail).
        iterations: optimiser iterations (of the slowest problem).
        extra: the fitter's own report keys, e.g. ``best_start``.
    """

    status: FitStatus
    message: str = ""
    iterations: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


def fit_with_fallback(fit: Callable[[], tuple[H, FitOutcome]], apply: Callable[[H], None], *,
                      initial: H, previous: H | None,
                      n_train: int) -> tuple[FitOutcome, str | None]:
    """Run ``fit`` and ``apply`` its hyperparameters, falling back where either fails.

    Args:
        fit: the fitter, returning hyperparameters and its outcome. A numerical
            failure it raises (``glx.errors.numerical_errors``) is caught and
            logged: the ``previous`` hyperparameters are used, or ``initial`` where
            there are none. Any other exception is a bug and propagates.
        apply: makes the model predict with the given hyperparameters; raises
            ``torch.linalg.LinAlgError`` where they give no Cholesky factor even
            with jitter, and ``previous`` are then applied instead.
        initial, previous: the fit's fixed initial hyperparameters and the last
            fit's (``None`` at the first fit or where they no longer fit the data).
        n_train: the number of training points, for the log.

    Returns:
        ``(outcome, fallback)``: the outcome (``FitStatus.FAILED`` where a
        fallback was used) and ``None``, ``"previous"`` or ``"initial"``.

    Raises:
        torch.linalg.LinAlgError: if the hyperparameters finally applied (the
            previous or initial ones) give no factor either.
    """
    fallback = None
    try:
        hyper, outcome = fit()
    except numerical_errors() as err:  # keep the run alive, loudly
        fallback = "previous" if previous is not None else "initial"
        hyper = previous if previous is not None else initial
        outcome = FitOutcome(FitStatus.FAILED, f"{type(err).__name__}: {err}")
        log.warning("hyperparameter fit on N=%d failed (%s); using the %s "
                    "hyperparameters", n_train, outcome.message, fallback)
    try:
        apply(hyper)
    except torch.linalg.LinAlgError as err:
        if previous is None or hyper is previous:
            raise
        log.warning("fitted hyperparameters give no Cholesky factor even with jitter "
                    "(%s); using the previous fit's", err)
        outcome, fallback = replace(outcome, status=FitStatus.FAILED,
                                    message=f"LinAlgError: {err}"), "previous"
        apply(previous)
    return outcome, fallback


def fit_report(outcome: FitOutcome, fallback: str | None, *, mll: float, jitter: float,
               hyperparameters: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready report of a fit (the keys listed in the module docstring).

    Args:
        outcome, fallback: from ``fit_with_fallback``.
        mll: the model's objective at the hyperparameters in use (the exact GP:
            eq. 3 summed over outputs, in scaled units).
        jitter: the diagonal jitter its factor needed (0.0 where none).
        hyperparameters: per output lists, in the model's scaled units.
    """
    return {"status": outcome.status.value, "message": outcome.message,
            "iterations": outcome.iterations, "fallback": fallback, **outcome.extra,
            "mll": mll, "jitter": jitter, "hyperparameters": hyperparameters}
