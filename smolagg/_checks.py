"""Input validation shared by the public API: every failure is a ``ValueError`` naming the
parameter and its valid range."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def _as_float(name: str, value: object) -> float:
    if isinstance(value, (bool, np.bool_)):  # True is 1.0 to float(): never a physical value
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    return x  # NaN fails every range check below, whose message names the range


def positive(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as float, requiring 0 < value < inf."""
    x = _as_float(name, value)
    if not (0.0 < x < math.inf):
        raise ValueError(f"{name} must be in (0, inf){_u(unit)}, got {x!r}")
    return x


def non_negative(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as float, requiring 0 <= value < inf."""
    x = _as_float(name, value)
    if not (0.0 <= x < math.inf):
        raise ValueError(f"{name} must be in [0, inf){_u(unit)}, got {x!r}")
    return x


def in_open_interval(name: str, value: object, lo: float, hi: float, unit: str = "") -> float:
    """Return ``value`` as float, requiring lo < value < hi."""
    x = _as_float(name, value)
    if not (lo < x < hi):
        raise ValueError(f"{name} must be in ({lo}, {hi}){_u(unit)}, got {x!r}")
    return x


def in_closed_interval(name: str, value: object, lo: float, hi: float, unit: str = "") -> float:
    """Return ``value`` as float, requiring lo <= value <= hi."""
    x = _as_float(name, value)
    if not (lo <= x <= hi):
        raise ValueError(f"{name} must be in [{lo}, {hi}]{_u(unit)}, got {x!r}")
    return x


def integer(name: str, value: object, lo: int, hi: int | None = None) -> int:
    """Return ``value`` as int, requiring a whole number (no bool, no 2.5) in [lo, hi]."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be an integer, got {value!r}") from None
    top = "inf" if hi is None else str(hi)
    if not math.isfinite(x) or x != round(x) or x < lo or (hi is not None and x > hi):
        raise ValueError(f"{name} must be an integer in [{lo}, {top}], got {value!r}")
    return int(x)


def boolean(name: str, value: object) -> bool:
    """Return ``value`` if it is a bool (``"no"`` or 1 are not silently taken as True)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be true or false, got {value!r}")
    return bool(value)


def finite(name: str, value: object, unit: str = "") -> float:
    """Return ``value`` as a finite float."""
    x = _as_float(name, value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite{_u(unit)}, got {x!r}")
    return x


def choice(name: str, value: object, options: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``options``."""
    opts = tuple(options)
    if value not in opts:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, opts))}; got {value!r}")
    return str(value)


def positive_array(name: str, values: object) -> np.ndarray:
    """Return ``values`` as a float array whose entries are all finite and > 0."""
    a = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise ValueError(f"{name} must contain finite values in (0, inf)")
    return a


def sizes_array(name: str, values: object) -> np.ndarray:
    """Agglomerate sizes: integers >= 1 (floats that are whole numbers are accepted)."""
    a = np.asarray(values)
    af = a.astype(float)
    if af.size and (not np.all(np.isfinite(af)) or np.any(af < 1) or np.any(af != np.round(af))):
        raise ValueError(f"{name} must contain integer agglomerate sizes >= 1")
    return af.astype(np.int64)


def _u(unit: str) -> str:
    return f" [{unit}]" if unit else ""
