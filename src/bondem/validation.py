"""Input checks with messages that name the parameter, its value and what is allowed."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


class BondemInputError(ValueError):
    """Raised for invalid user input (a parameter value, shape or combination)."""


def positive(name: str, value, allow_zero: bool = False) -> float:
    """Return ``value`` as float if finite and > 0 (>= 0 with ``allow_zero``)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise BondemInputError(f"{name}={value!r}: expected a number") from None
    ok = math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        need = ">= 0" if allow_zero else "> 0"
        raise BondemInputError(f"{name}={value!r}: must be finite and {need}")
    return v


def in_range(name: str, value, lo: float, hi: float) -> float:
    v = positive(name, value, allow_zero=True) if lo >= 0 else float(value)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise BondemInputError(f"{name}={value!r}: must be in [{lo}, {hi}]")
    return v


def finite_array(name: str, value, shape_tail: tuple[int, ...], n: int | None = None
                 ) -> np.ndarray:
    """Return a float64 C array of shape (n, *shape_tail), broadcasting a single row."""
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise BondemInputError(f"{name}: expected numbers, got {value!r:.80}") from None
    if a.ndim == len(shape_tail) and n is not None:
        a = np.broadcast_to(a, (n, *shape_tail)).copy()
    if a.ndim != len(shape_tail) + 1 or a.shape[1:] != shape_tail:
        want = "(n, " + ", ".join(map(str, shape_tail)) + ")" if shape_tail else "(n,)"
        raise BondemInputError(f"{name}: expected shape {want}, got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise BondemInputError(f"{name}: expected {n} rows, got {a.shape[0]}")
    bad = ~np.isfinite(a)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise BondemInputError(f"{name}[{', '.join(map(str, idx))}]={float(a[tuple(idx)])!r}: "
                               "must be finite (no NaN or Inf)")
    return np.ascontiguousarray(a)


def no_unknown(name: str, given: Iterable[str], allowed: Iterable[str]) -> None:
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise BondemInputError(f"{name}: unknown parameter(s) {unknown}; allowed: "
                               f"{sorted(allowed)}")
