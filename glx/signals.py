"""SIGINT and SIGTERM inside a run: stop, then save what was collected.

The signal may arrive during a write; glx writes every file atomically (``glx.io``),
so an interrupted write leaves the previous version, never half a file. An
iteration's bookkeeping (its record in ``metrics.jsonl`` and TensorBoard, the model,
the checkpoint), like the run's last TensorBoard write, runs ``uninterrupted``: a
signal there stops the run once it is done. TensorBoard's writer hands events to a
thread through a queue, and a ``Stop`` raised inside its ``put`` can leave the
queue's count of unfinished items wrong; the writer's thread then fails, and closing
the writer raises that failure in place of the ``Stop`` (the run would end "failed",
status 1, instead of "interrupted").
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


class _Held:
    """The main thread's ``uninterrupted`` depth and the signal it holds back."""

    depth = 0
    pending: int | None = None


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """Turn SIGINT and SIGTERM into ``Stop`` for the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        if _Held.depth:
            _Held.pending = signum  # raised when the uninterrupted block ends
            return
        raise Stop(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    _Held.pending = None
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        _Held.pending = None


@contextmanager
def uninterrupted() -> Iterator[None]:
    """Hold a SIGINT/SIGTERM's ``Stop`` back until the block has run to its end.

    For writes that must be whole or not begun; the block should be short (a
    second signal inside it is held back too, not escalated).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _Held.depth += 1
    try:
        yield
    finally:
        _Held.depth -= 1
    if not _Held.depth and _Held.pending is not None:
        signum, _Held.pending = _Held.pending, None
        raise Stop(signum)
