"""Checks of a system's settings: each bad value is one ``ValueError`` naming its key.

numpy only (no torch), so that ``glx.systems.dmc.supported_tasks`` stays quick to
import. A non-finite value (nan, inf) would otherwise surface far from its cause: a
box with an infinite side samples only infinite states, a NaN ``x0`` a rollout of
NaNs, a NaN velocity limit a box that is not ordered.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def finite_number(key: str, value: Any, *, positive: bool = False) -> float:
    """``value`` as a float, or a ``ValueError`` naming ``key`` and the value.

    Args:
        key: the setting's name in messages (``system.u_max``).
        value: a number from a config or a caller (a string such as ``'.inf'`` is refused).
        positive: also require ``value > 0``.
    """
    wanted = "a finite number > 0" if positive else "a finite number"
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{key} must be {wanted}, got {value!r}") from None
    if not math.isfinite(number) or (positive and not number > 0):
        raise ValueError(f"{key} must be {wanted}, got {value!r}")
    return number


def finite_vector(key: str, values: Any) -> np.ndarray:
    """``values`` as a new float64 vector of finite numbers, or a ``ValueError`` naming
    ``key`` and the values."""
    try:
        vector = np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{key} must be a list of numbers, got {_shown(values)}") from None
    if vector.ndim != 1:
        raise ValueError(f"{key} must be a list of numbers, got {_shown(values)}")
    if not np.isfinite(vector).all():
        raise ValueError(f"{key} must hold finite numbers, got {vector.tolist()}")
    return vector


def positive_int(key: str, value: Any) -> int:
    """``value`` as an integer >= 1 (a count), or a ``ValueError`` naming ``key``."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if isinstance(value, bool) or not number.is_integer() or number < 1:
        raise ValueError(f"{key} must be an integer >= 1, got {value!r}")
    return int(number)


def _shown(values: Any) -> Any:
    """A config value as plain Python (an OmegaConf list prints as a list)."""
    if isinstance(values, str | bytes):
        return values
    try:
        return list(values)
    except TypeError:
        return values
