"""SIGINT and SIGTERM inside a run: stop, then save what was collected.

The signal may arrive during a write; glx writes every file atomically (``glx.io``),
so an interrupted write leaves the previous version, never half a file.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class Stop(BaseException):
    """Raised by glx's SIGINT/SIGTERM handler inside a run.

    A ``BaseException``, so that no ``except Exception`` on the way (a fit's or a
    planner's fallback) swallows it; the run turns it into ``RunInterrupted``.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """Turn SIGINT and SIGTERM into ``Stop`` for the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        raise Stop(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
