"""Input checks with messages that name the parameter, its value and what is allowed."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable

import numpy as np


class BondemInputError(ValueError):
    """Raised for invalid user input (a parameter value, shape or combination)."""


# |x| / smallest radius above which float64 positions no longer resolve overlaps (the
# spacing of doubles near |x| is |x| 2.2e-16: 2.2e-7 of the radius at the limit) and the cell
# grid of the neighbour search would overflow
MAX_COORDINATE_RADII = 1e9
# centre distance / smaller radius below which two disks count as coincident (no contact
# normal: refused)
COINCIDENT_TOLERANCE = 1e-9


def _short(value, limit: int = 80) -> str:
    r = repr(value)
    return r if len(r) <= limit else r[: limit - 3] + "..."


def real(name: str, value) -> float:
    """``value`` as a float: a real number (Python or NumPy, or a 0-d array). Strings, bools,
    None, complex numbers and sequences are refused (NaN and Inf pass: see ``finite``)."""
    if (isinstance(value, bool | np.bool_ | str | bytes)
            or (isinstance(value, np.ndarray) and value.ndim != 0)
            or not isinstance(value, numbers.Real | np.ndarray)):
        raise BondemInputError(f"{name}={_short(value)}: expected a number, got "
                               f"{type(value).__name__}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise BondemInputError(f"{name}={_short(value)}: expected a number") from None


def finite(name: str, value) -> float:
    """``value`` as a float; any sign allowed, NaN and Inf refused."""
    v = real(name, value)
    if not math.isfinite(v):
        raise BondemInputError(f"{name}={_short(value)}: must be finite (no NaN or Inf)")
    return v


def positive(name: str, value, allow_zero: bool = False) -> float:
    """Return ``value`` as float if finite and > 0 (>= 0 with ``allow_zero``)."""
    v = real(name, value)
    ok = math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        need = ">= 0" if allow_zero else "> 0"
        raise BondemInputError(f"{name}={_short(value)}: must be finite and {need}")
    return v


def in_range(name: str, value, lo: float, hi: float) -> float:
    """Return ``value`` as float if finite and in [lo, hi]."""
    v = real(name, value)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise BondemInputError(f"{name}={_short(value)}: must be in [{lo}, {hi}]")
    return v


def integer(name: str, value, lo: int | None = None, hi: int | None = None) -> int:
    """Return ``value`` as a Python int (Python or NumPy integer, not a bool or a float) in
    [lo, hi] (either bound may be None)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise BondemInputError(f"{name}={_short(value)}: expected an integer, got "
                               f"{type(value).__name__}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        allowed = (f"in [{lo}, {hi}]" if lo is not None and hi is not None
                   else f">= {lo}" if lo is not None else f"<= {hi}")
        raise BondemInputError(f"{name}={v}: must be an integer {allowed}")
    return v


def has_bool(value) -> bool:
    """Whether a (nested) sequence holds a bool (numpy converts them to numbers silently)."""
    if isinstance(value, bool | np.bool_):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype.kind == "b"
    if isinstance(value, list | tuple):
        return any(has_bool(v) for v in value)
    return False


def finite_array(name: str, value, shape_tail: tuple[int, ...], n: int | None = None
                 ) -> np.ndarray:
    """Return a float64 C array of shape (n, *shape_tail), broadcasting a single row.

    Numbers only: strings, bools, None and complex values are refused, as are NaN and Inf.
    """
    want = "(n, " + ", ".join(map(str, shape_tail)) + ")" if shape_tail else "(n,)"
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        a = value  # the common case (state arrays): no per-element checks
    else:
        try:
            raw = np.asarray(value)
        except (TypeError, ValueError):  # ragged nesting
            raise BondemInputError(f"{name}: expected numbers of shape {want}, got "
                                   f"{_short(value)}") from None
        if raw.dtype.kind in "iuf":  # a (nested) list: numpy silently turns bools into 0/1
            numeric = isinstance(value, np.ndarray) or not has_bool(value)
        else:
            numeric = raw.dtype.kind == "O" and all(
                isinstance(e, numbers.Real) and not isinstance(e, bool | np.bool_)
                for e in raw.ravel())
        if not numeric:
            raise BondemInputError(f"{name}: expected numbers, got {_short(value)}")
        try:
            a = np.array(raw, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise BondemInputError(f"{name}: expected numbers, got {_short(value)}") from None
    if a.ndim == len(shape_tail) and n is not None:
        if a.shape != shape_tail:
            raise BondemInputError(f"{name}: expected shape {want} or {shape_tail}, got "
                                   f"{a.shape}")
        a = np.broadcast_to(a, (n, *shape_tail)).copy()
    if a.ndim != len(shape_tail) + 1 or a.shape[1:] != shape_tail:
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


def positive_per_particle(name: str, value, n: int) -> np.ndarray:
    """(n,) floats, each finite and > 0, from a scalar or an (n,) sequence."""
    if np.isscalar(value) or (isinstance(value, np.ndarray) and value.ndim == 0):
        return np.full(n, positive(name, value))
    a = finite_array(name, value, (), n)
    if (a <= 0).any():
        k = int(np.argmax(a <= 0))
        raise BondemInputError(f"{name}[{k}]={float(a[k])!r}: must be > 0")
    return a


def check_coordinates(name: str, x: np.ndarray, rmin: float) -> None:
    """Refuse centres beyond ±``MAX_COORDINATE_RADII`` smallest radii of the origin.

    Shared by the 2D and 3D simulations (float64 positions that far out cannot resolve the
    overlaps).

    Parameters
    ----------
    name : str
        The array's name in the message (``x``, ``particles.x``).
    x : (n, d) ndarray of float
        Centres [m].
    rmin : float
        The smallest radius [m].

    Raises
    ------
    BondemInputError
        Naming the first coordinate too far out.
    """
    lim = MAX_COORDINATE_RADII * rmin
    big = np.abs(x) > lim
    if big.any():
        k, c = (int(v) for v in np.argwhere(big)[0])
        raise BondemInputError(
            f"{name}[{k}, {c}]={float(x[k, c])!r}: coordinates must be within "
            f"±{MAX_COORDINATE_RADII:.0e} × the smallest radius ({lim:.6g} m), or float64 "
            "positions cannot resolve the overlaps; move the origin near the particles")


def engine_parameters(safety, dt, skin, local_damping, threads, max_threads: int
                      ) -> tuple[float, float | None, float | None, float, int | None]:
    """The checked time-stepping arguments of a simulation (2D and 3D alike).

    Parameters
    ----------
    safety : float
        Fraction of the critical time step taken by default [-], in (0, 1].
    dt : float or None
        Time step [s], > 0, or None (automatic).
    skin : float or None
        Verlet skin [m], > 0, or None (automatic).
    local_damping : float
        Cundall's local damping α [-], in [0, 1).
    threads : int or None
        Numba threads, 1 to ``max_threads``, or None (chosen at each run).
    max_threads : int
        The most threads allowed [-] (``numba.config.NUMBA_NUM_THREADS``).

    Returns
    -------
    tuple
        (safety [-], dt [s] or None, skin [m] or None, local_damping [-], threads or None).

    Raises
    ------
    BondemInputError
        A value out of its range, naming it.
    """
    safety_ = positive("safety", safety)
    if safety_ > 1.0:
        raise BondemInputError(f"safety={safety!r}: must be in (0, 1]")
    dt_ = None if dt is None else positive("dt", dt)
    skin_ = None if skin is None else positive("skin", skin)
    damping = positive("local_damping", local_damping, allow_zero=True)
    if damping >= 1.0:
        raise BondemInputError(f"local_damping={local_damping!r}: must be in [0, 1)")
    if threads is not None:
        threads = integer("threads", threads, 1, max_threads)
    return safety_, dt_, skin_, damping, threads


def _count(name: str, value, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < least:
        raise BondemInputError(f"{name}={value!r}: must be an integer >= {least}")
    return int(value)


def run_arguments(steps, callback, every, n_particles: int) -> tuple[int, int | None]:
    """The checked arguments of ``Simulation.run`` (2D and 3D alike).

    Parameters
    ----------
    steps : int
        Time steps to advance [-], >= 0.
    callback : callable or None
        ``callback(sim)``, or None.
    every : int or None
        Steps between callbacks [-], >= 1; None: ``steps`` (once, at the end) when there is
        a callback.
    n_particles : int
        The simulation's particle count [-] (a run needs some).

    Returns
    -------
    steps : int
        [-]
    every : int or None
        [-]

    Raises
    ------
    BondemInputError
        A bad argument, or no particles.
    """
    steps = _count("steps", steps, 0)
    if every is not None:
        every = _count("every", every, 1)
    if callback is not None and not callable(callback):
        raise BondemInputError(f"callback={callback!r:.80}: expected a function f(sim) "
                               "or None")
    if callback is not None and every is None:
        every = steps or 1
    if n_particles == 0:
        raise BondemInputError("run: the simulation has no particles")
    return steps, every


def check_finite_dt(dt: float, critical_dt: Callable[[], float]) -> None:
    """Refuse a time step that is not finite and > 0 (2D and 3D alike).

    Parameters
    ----------
    dt : float
        The run's time step [s].
    critical_dt : callable
        Returns the critical time step [s] (called for the message only).

    Raises
    ------
    BondemInputError
        ``dt`` not finite or not > 0.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise BondemInputError(
            f"dt={dt!r} s: the time step must be finite and > 0; the stable step "
            f"{critical_dt()!r} s of these stiffnesses and masses is not (stiffness "
            "too large or masses too small for float64: check the units)")
