"""glx's own exceptions: a refusal before any work, a failed plan, an interrupted run.

The signal handling that raises ``RunInterrupted`` lives in ``glx.signals``.
"""

from __future__ import annotations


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


class PlanningError(RuntimeError):
    """No restart of a planning problem ended at a finite objective value."""
