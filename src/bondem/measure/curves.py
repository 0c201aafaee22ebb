"""The measures of a stress–strain curve: its ``peak`` and the ``elastic_constants`` of its
initial slope (re-exported by ``bondem.measure``)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..validation import BondemInputError


def _curve(name: str, values: ArrayLike, n: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise BondemInputError(f"{name}: expected numbers") from None
    if n is not None and a.shape[0] != n:
        raise BondemInputError(f"{name}: expected {n} values, got {a.shape[0]}")
    if not np.isfinite(a).all():
        raise BondemInputError(f"{name}: must be finite (no NaN or Inf)")
    return a


def peak(strain: ArrayLike, stress: ArrayLike) -> dict:
    """Peak of a stress–strain curve: the point of largest |stress| (so that compression in
    the tension-positive convention, negative stresses, works as well as positive ones).

    Parameters
    ----------
    strain : array_like
        Strain of each point [-], as many values as ``stress``, finite.
    stress : array_like
        Stress of each point [Pa], finite, not empty.

    Returns
    -------
    dict
        ``stress`` [Pa] (with its sign), ``strain`` [-] at it and its ``index`` (the first
        one on a tie).
    """
    s = _curve("stress", stress)
    e = _curve("strain", strain, s.shape[0])
    if s.shape[0] == 0:
        raise BondemInputError("stress: empty curve")
    k = int(np.argmax(np.abs(s)))
    return {"stress": float(s[k]), "strain": float(e[k]), "index": k}


def _slope(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares line y = a x + b: a = Σ(x - x̄)(y - ȳ) / Σ(x - x̄)², b = ȳ - a x̄."""
    xm, ym = x.mean(), y.mean()
    dx = x - xm
    den = float(np.dot(dx, dx))
    if den == 0.0:
        raise BondemInputError("elastic_constants: the strain does not vary in the window")
    a = float(np.dot(dx, y - ym)) / den
    return a, float(ym - a * xm)


def elastic_constants(axial_strain: ArrayLike, axial_stress: ArrayLike,
                      lateral_strain: ArrayLike | None = None,
                      window: tuple[float, float] = (0.1, 0.5)) -> dict:
    """Young's modulus and Poisson's ratio from the loading branch of a test.

    The loading branch is the curve up to its peak (largest |stress|, see ``peak``); of it,
    the points whose stress lies between ``window[0]`` and ``window[1]`` times the peak
    stress are kept (the toe and the pre-peak curvature are left out). On those points:

    * E [Pa] = least-squares slope dσ_ax/dε_ax (with an intercept);
    * ν [-] = -dε_lat/dε_ax, least-squares slope, when ``lateral_strain`` is given (NaN
      otherwise).

    Signs: stresses and strains with any consistent sign convention (compression negative or
    positive) give E > 0; ν > 0 when the lateral strain has the opposite sign to the axial.

    Parameters
    ----------
    axial_strain : array_like
        Axial strain of each point [-], as many values as ``axial_stress``, finite.
    axial_stress : array_like
        Axial stress of each point [Pa], finite, with a non-zero value.
    lateral_strain : array_like, optional
        Lateral strain of each point [-]; default None (ν is NaN).
    window : tuple of float, optional
        Fractions of the peak stress [-], 0 <= window[0] < window[1] <= 1, between which
        the points are fitted (at least 2 of them); default (0.1, 0.5).

    Returns
    -------
    dict
        ``young`` [Pa], ``poisson`` [-], ``intercept`` [Pa] of the stress line,
        ``n_points`` used, ``peak_stress`` [Pa], ``peak_strain`` [-].
    """
    s = _curve("axial_stress", axial_stress)
    e = _curve("axial_strain", axial_strain, s.shape[0])
    lo, hi = (float(w) for w in window)
    if not 0.0 <= lo < hi <= 1.0:
        raise BondemInputError(f"window={window!r}: expected 0 <= window[0] < window[1] <= 1")
    pk = peak(e, s)
    if pk["stress"] == 0.0:
        raise BondemInputError("axial_stress: the curve has no non-zero stress")
    k = pk["index"]
    ratio = s[: k + 1] / pk["stress"]
    sel = np.flatnonzero((ratio >= lo) & (ratio <= hi))
    if sel.shape[0] < 2:
        raise BondemInputError(f"elastic_constants: {sel.shape[0]} point(s) of the loading "
                               f"branch between {lo} and {hi} of the peak; need at least 2 "
                               "(record the curve more densely or widen the window)")
    young, b = _slope(e[sel], s[sel])
    nu = math.nan
    if lateral_strain is not None:
        lat = _curve("lateral_strain", lateral_strain, s.shape[0])
        nu = -_slope(e[sel], lat[sel])[0]
    return {"young": young, "poisson": nu, "intercept": b, "n_points": int(sel.shape[0]),
            "peak_stress": pk["stress"], "peak_strain": pk["strain"]}


# ---------------------------------------------------------------------------- quasi-statics


__all__ = ["elastic_constants", "peak"]
