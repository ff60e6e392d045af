"""glx's own exceptions: a refusal before any work, a numerical failure, an interrupted run.

The signal handling that raises ``RunInterrupted`` lives in ``glx.signals``.

**What falls back and what crashes.** The fit and the planner keep a run alive where a
computation gives no usable number (``numerical_errors``: no positive-definite factor,
every start of a problem non-finite) and say so in the records; any other exception —
a ``TypeError`` in a new objective, a wrong shape — is a bug, and it ends the run with
its traceback (``run.json``: ``failed``; the data collected so far are kept).
"""

from __future__ import annotations

import sys


class UsageError(ValueError):
    """Bad input, refused before any work: the message names the value and what is allowed.

    The command line prints it as one line (no traceback) and exits with status 2.
    """


class RunInterrupted(Exception):
    """SIGINT or SIGTERM ended a run after it saved what it had collected.

    Attributes:
        signum: the signal; ``exit_code`` is ``128 + signum`` (130, 143).
        last_iteration: the last completed iteration (0: only D_init).
    """

    def __init__(self, signum: int, last_iteration: int, run_dir: str) -> None:
        self.signum, self.last_iteration, self.run_dir = signum, last_iteration, run_dir
        super().__init__(f"interrupted by signal {signum} after iteration {last_iteration}; "
                         f"everything collected is saved in {run_dir}")

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


class NumericalError(ArithmeticError):
    """A computation gave no usable number: no start of a problem reached a finite value,
    no jitter gave a positive-definite factor."""


class PlanningError(NumericalError):
    """No restart of a planning problem ended at a finite objective value."""


#: the numerical exceptions of libraries glx may run under, by module: caught only where
#: that module is loaded (it cannot have raised otherwise), so none is imported for it
_LIBRARY_ERRORS = {"linear_operator.utils.errors": ("NotPSDError", "NanError"),
                   "botorch.exceptions.errors": ("ModelFittingError",)}


def numerical_errors() -> tuple[type[Exception], ...]:
    """The exceptions that mean a numerical failure, which the fit and the planner fall
    back on: ``ArithmeticError`` (``NumericalError``, ``FloatingPointError``,
    ``OverflowError``, ...), torch's ``LinAlgError`` (a Cholesky factor that does not
    exist), GPyTorch's ``NotPSDError`` and ``NanError``, and botorch's
    ``ModelFittingError`` (every attempt of ``fit_gpytorch_mll`` failed)."""
    import torch

    found: list[type[Exception]] = [ArithmeticError, torch.linalg.LinAlgError]
    for module, names in _LIBRARY_ERRORS.items():
        loaded = sys.modules.get(module)
        found += [getattr(loaded, n) for n in names if hasattr(loaded, n)]
    return tuple(found)
