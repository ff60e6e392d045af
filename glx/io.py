"""Atomic file writes: every file a later step reads is replaced whole or not at all."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any


@contextmanager
def atomic_open(path: str | Path, mode: str = "wb") -> Iterator[IO]:
    """Write ``path`` through a temporary file in the same folder, then ``os.replace``.

    A kill during the write leaves the previous file intact (and a stray
    ``.<name>.tmp`` that the next write replaces): a later step never reads a
    half-written file.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, mode) as fh:
        yield fh
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def atomic_write(path: str | Path, write: Callable[[IO], Any], mode: str = "wb") -> None:
    """``write(file)`` into ``path`` atomically (see ``atomic_open``)."""
    with atomic_open(path, mode) as fh:
        write(fh)
