"""Argument checks shared by the analysis modules: each raises ValueError naming the argument and
the allowed range."""

from __future__ import annotations

import numpy as np


def finite(name: str, value) -> np.ndarray:
    """``value`` as a float array; ValueError if any entry is NaN or infinite."""
    a = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return a if a.ndim else a[()]


def positive(name: str, value, allow_zero: bool = False) -> np.ndarray:
    """``value`` as a float array; ValueError unless every entry is > 0 (>= 0 with allow_zero)."""
    a = finite(name, value)
    bad = a < 0 if allow_zero else a <= 0
    if np.any(bad):
        rng = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {rng}, got {value!r}")
    return a


def in_range(name: str, value, low: float, high: float, low_open=False, high_open=False) -> np.ndarray:
    """``value`` as a float array; ValueError unless low <= value <= high (open ends if asked)."""
    a = finite(name, value)
    below = a <= low if low_open else a < low
    above = a >= high if high_open else a > high
    if np.any(below | above):
        lo, hi = "(" if low_open else "[", ")" if high_open else "]"
        raise ValueError(f"{name} must lie in {lo}{low}, {high}{hi}, got {value!r}")
    return a


def curve(name: str, value, n: int | None = None, min_points: int = 2) -> np.ndarray:
    """A finite 1-D float array of at least ``min_points`` samples (and length ``n`` if given)."""
    a = finite(name, value)
    if a.ndim != 1 or a.shape[0] < min_points:
        raise ValueError(f"{name} must be a 1-D array of at least {min_points} samples, got shape {a.shape}")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name} must have {n} samples like the first curve, got {a.shape[0]}")
    return a


def odd_window(name: str, value: int) -> int:
    """A smoothing window: an odd integer >= 1."""
    if int(value) != value or value < 1 or value % 2 == 0:
        raise ValueError(f"{name} must be an odd integer >= 1, got {value!r}")
    return int(value)
