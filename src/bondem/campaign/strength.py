"""Mohr–Coulomb strength from tests at several confining pressures: c and φ with bootstrap
intervals over the packing seeds (issue 18). The fit knows nothing of Dask: points in,
numbers out; the campaign runner knows nothing of Mohr–Coulomb.

Stresses are compression-positive (geomechanics), σ1 >= σ3 the principal stresses at the
strength (the peak, or the residual state) of each test. Two planes, the same envelope:

* σ1–σ3: σ1 = σ3 tan²(45° + φ/2) + 2 c tan(45° + φ/2), a line σ1 = a σ3 + b with
  a = (1 + sin φ)/(1 - sin φ), b = 2 c √a;
* s–t: s = (σ1 + σ3)/2, t = (σ1 - σ3)/2, t = s sin φ + c cos φ.

Each is an ordinary least-squares line (closed form); R² is that of the line. Intervals
come from a bootstrap over the seeds (the independent packings; a seed's points at the
several pressures are correlated through its packing): the seeds are drawn with
replacement, all the points of a drawn seed taken together, and the line refitted
(``resamples`` times, vectorised: each resample is a weighted fit, the weights the seeds'
multiplicities). The interval is the estimate ± t_{k-1} × the bootstrap standard error ×
√(k/(k-1)) (k seeds; the bootstrap variance over k clusters is (k-1)/k of the unbiased
one): the percentile interval of the same resamples covers only about 85 % at a nominal
95 % with 5 seeds, this one 96 % (measured in ``tests/test_strength.py``).

For a simple-shear test the horizontal plane is not the failure plane: its principal
stresses come from the cell's stress (``principal``), and τ/σ_n on the horizontal plane is
reported apart. P* = d t σ / f (``reduced_pressure``) says where a test sits relative to the
bond strength f: a constant c is only expected above some P*.
"""

from __future__ import annotations

import math

import numpy as np

from ..validation import BondemInputError


def principal(sxx, syy, sxy) -> tuple[np.ndarray, np.ndarray]:
    """Principal stresses (σ1, σ3), σ1 >= σ3, of the 2D stress (σ_xx, σ_yy, σ_xy) (any sign
    convention: the result has the inputs' one)."""
    sxx, syy, sxy = (np.asarray(v, float) for v in (sxx, syy, sxy))
    centre = 0.5 * (sxx + syy)
    radius = np.hypot(0.5 * (sxx - syy), sxy)
    return centre + radius, centre - radius


def _line(x, y, w):
    """Weighted least-squares line y = m x + q for each row of the weights ``w`` (k, n):
    (m, q, R²), each (k,)."""
    sw = w.sum(axis=1)
    mx = (w * x).sum(axis=1) / sw
    my = (w * y).sum(axis=1) / sw
    dx = x[None, :] - mx[:, None]
    dy = y[None, :] - my[:, None]
    sxx = (w * dx * dx).sum(axis=1)
    sxy = (w * dx * dy).sum(axis=1)
    syy = (w * dy * dy).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        m = sxy / sxx
        r2 = np.where(syy > 0, sxy * sxy / (sxx * syy), 1.0)
    return m, my - m * mx, r2


def _from_s1s3(a, b):
    """(c, φ [deg]) of the σ1–σ3 line σ1 = a σ3 + b (NaN where a <= 0)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.degrees(np.arcsin((a - 1.0) / (a + 1.0)))
        c = b / (2.0 * np.sqrt(a))
    return c, phi


def _from_st(m, q):
    """(c, φ [deg]) of the s–t line t = m s + q, m = sin φ (NaN where |m| > 1)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.arcsin(m)
        c = q / np.cos(phi)
    return c, np.degrees(phi)


def fit(sigma1, sigma3, seeds=None, resamples: int = 2000, level: float = 0.95,
        rng: np.random.Generator | None = None) -> dict:
    """Mohr–Coulomb c [Pa] and φ [deg] of the points (σ1, σ3) [Pa] (compression-positive),
    in both planes, with R² and, given each point's packing ``seeds``, bootstrap intervals
    at ``level`` over the seeds (module doc). Returns {"s1s3": {...}, "st": {...}, "n"}."""
    s1 = np.asarray(sigma1, float).ravel()
    s3 = np.asarray(sigma3, float).ravel()
    if s1.shape != s3.shape or s1.size < 2:
        raise BondemInputError(f"fit: need at least 2 points (σ1, σ3) of equal count, got "
                               f"{s1.size} and {s3.size}")
    if not (np.isfinite(s1).all() and np.isfinite(s3).all()):
        raise BondemInputError("fit: σ1 and σ3 must be finite")
    if np.ptp(s3) == 0.0:
        raise BondemInputError("fit: every point has the same σ3: a line through them is "
                               "not defined (test at several confining pressures)")
    if not 0.0 < level < 1.0:
        raise BondemInputError(f"level={level!r}: must be in (0, 1)")
    s, t = 0.5 * (s1 + s3), 0.5 * (s1 - s3)
    one = np.ones((1, s1.size))
    a, b, r2a = _line(s3, s1, one)
    m, q, r2b = _line(s, t, one)
    ca, pa = _from_s1s3(a, b)
    cb, pb = _from_st(m, q)
    out = {"n": int(s1.size),
           "s1s3": {"c_Pa": float(ca[0]), "phi_deg": float(pa[0]), "slope": float(a[0]),
                    "intercept_Pa": float(b[0]), "r2": float(r2a[0])},
           "st": {"c_Pa": float(cb[0]), "phi_deg": float(pb[0]), "slope": float(m[0]),
                  "intercept_Pa": float(q[0]), "r2": float(r2b[0])}}
    if seeds is None:
        return out
    seeds = np.asarray(seeds).ravel()
    if seeds.shape != s1.shape:
        raise BondemInputError(f"seeds: {seeds.size} values for {s1.size} points")
    names, which = np.unique(seeds, return_inverse=True)
    k = names.size
    out["seeds"] = int(k)
    if k < 2:
        return out
    rng = np.random.default_rng(0) if rng is None else rng
    draws = rng.integers(0, k, size=(resamples, k))
    counts = np.zeros((resamples, k))
    np.add.at(counts, (np.repeat(np.arange(resamples), k), draws.ravel()), 1.0)
    w = counts[:, which]  # each point weighted by its seed's multiplicity
    from scipy import stats

    half = stats.t.ppf(0.5 * (1.0 + level), k - 1) * math.sqrt(k / (k - 1))
    for plane, (fa, fb, conv) in {"s1s3": (s3, s1, _from_s1s3), "st": (s, t, _from_st)}.items():
        slope, icpt, _ = _line(fa, fb, w)
        c, phi = conv(slope, icpt)
        ok = np.isfinite(c) & np.isfinite(phi)  # a resample with one σ3 has no line
        res = out[plane]
        res["interval_level"] = level
        res["interval_method"] = "bootstrap over seeds, t(k-1) x standard error"
        for name, v, est in (("c", c, res["c_Pa"]), ("phi", phi, res["phi_deg"])):
            se = float(np.std(v[ok], ddof=1)) if ok.sum() > 1 else math.nan
            unit = "Pa" if name == "c" else "deg"
            res[f"{name}_se_{unit}"] = se
            res[f"{name}_interval_{unit}"] = [est - half * se, est + half * se]
        res["resamples_used"] = int(ok.sum())
    return out


def reduced_pressure(diameter: float, thickness: float, sigma, strength: float):
    """P* = d t σ / f [-]: the confining stress σ [Pa] over the stress a bond of strength f
    [N] holds on a grain of diameter d [m] and thickness t [m]."""
    if not (diameter > 0 and thickness > 0 and strength > 0):
        raise BondemInputError("reduced_pressure: diameter, thickness and strength must be > 0")
    return diameter * thickness * np.asarray(sigma, float) / strength


def envelope(c: float, phi_deg: float, sigma3) -> np.ndarray:
    """σ1 [Pa] on the Mohr–Coulomb envelope (c [Pa], φ [deg]) at σ3 [Pa]."""
    k = math.tan(math.radians(45.0 + 0.5 * phi_deg))
    return np.asarray(sigma3, float) * k * k + 2.0 * c * k


# fewer seeds than this: the bootstrap intervals over seeds mean little (t with k-1 = 1
# degree of freedom is 12.7; two packings give one difference)
MIN_SEEDS = 3


def _stress_text(value: float, scale: float, unit: str, digits: int) -> str:
    """``value`` [Pa] in ``unit`` (``scale`` Pa) with ``digits`` decimals."""
    return f"{value / scale:.{digits}f}"


def format_fit(test: str, state: str, fit: dict) -> str:
    """One line (two with a warning) of the Mohr–Coulomb fit ``fit`` (``fit``'s result) of
    ``test`` at ``state``: c in the SI prefix of its value (kPa, MPa) to 3 or 4 significant
    digits (4 unless the interval's half-width, to 2 significant digits, needs fewer), φ to
    0.1°, each interval rounded to the same decimals as its estimate, R² to 3 decimals,
    the seeds; a warning line when fewer than MIN_SEEDS seeds make the intervals
    meaningless."""
    f = fit["s1s3"]
    c, phi = float(f["c_Pa"]), float(f["phi_deg"])
    ci, pi = f.get("c_interval_Pa"), f.get("phi_interval_deg")
    scale, unit = 1.0, "Pa"
    top = max([abs(c)] + [abs(v) for v in (ci or []) if math.isfinite(v)])
    for s, u in ((1e9, "GPa"), (1e6, "MPa"), (1e3, "kPa")):
        if top >= s:
            scale, unit = s, u
            break
    # 3 to 4 significant digits of c: 4 unless its interval's half-width, to 2
    # significant digits, asks fewer decimals
    mag = math.floor(math.log10(abs(c) / scale)) if c != 0 and math.isfinite(c) else 0
    digits = min(max(3 - mag, 0), 3)
    if ci and all(math.isfinite(v) for v in ci) and ci[1] > ci[0]:
        half = 0.5 * (ci[1] - ci[0]) / scale
        digits = min(digits, max(max(2 - mag, 0), 1 - math.floor(math.log10(half)), 0))
    level = f.get("interval_level", 0.95)
    text = f"{test} {state}: c = {_stress_text(c, scale, unit, digits)} {unit}"
    if ci and all(math.isfinite(v) for v in ci):
        text += (f" ({100 * level:.0f} %: {_stress_text(ci[0], scale, unit, digits)} to "
                 f"{_stress_text(ci[1], scale, unit, digits)} {unit})")
    text += f", φ = {phi:.1f}°"
    if pi and all(math.isfinite(v) for v in pi):
        text += f" ({100 * level:.0f} %: {pi[0]:.1f}° to {pi[1]:.1f}°)"
    seeds = fit.get("seeds")
    text += f", R² = {f['r2']:.3f}" + (f", {seeds} seeds" if seeds is not None else "")
    if seeds is not None and seeds < MIN_SEEDS:
        text += (f"\nwarning: {test} {state}: only {seeds} seed(s): the intervals over seeds "
                 f"are not meaningful below {MIN_SEEDS} seeds (5 or more recommended; "
                 "set seeds in the campaign)")
    elif seeds is None:
        text += f"\nwarning: {test} {state}: no seeds given: no interval"
    return text
