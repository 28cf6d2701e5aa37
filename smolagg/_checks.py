"""Input validation shared by the public API: every failure is a ``ValueError`` naming the
parameter and its valid range."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


def _as_float(name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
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
