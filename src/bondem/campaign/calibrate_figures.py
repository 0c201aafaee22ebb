"""The figures of ``bondem calibrate``:

* ``calibration_sensitivity.png``: each target against each free parameter, every point run
  (coloured by iteration, bars: the scatter over seeds), the target's value ± spread, the
  best point, and the surrogate's slice through the best point (mean ± 2 sd);
* ``calibration_misfit.png``: the misfit of every point by evaluation, coloured by
  iteration, and the best so far;
* ``calibration_best_curves.png``: the best point's stress–strain curves (every seed, one
  panel per test) against the targets (a strength: its value ± spread; E: the line σ = E ε
  with its spread);
* ``calibration_best_envelope.png``, with a (c, φ) target: per confined test and state, the
  best point's (σ1, σ3) (compression-positive, every seed), its Mohr–Coulomb line, and the
  target envelope (the targets' c and φ, the fit's where one is not a target).
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FuncFormatter, MaxNLocator  # noqa: E402

from ..io import write_png  # noqa: E402
from ..scenarios.report import stress_unit  # noqa: E402
from . import case as C  # noqa: E402

STRENGTHS = ("peak_stress_Pa", "splitting_tensile_strength_Pa")


def _save(fig, path: Path) -> Path:
    fig.tight_layout()  # the suptitle included (its own row above the panels)
    write_png(path, fig, dpi=110)
    plt.close(fig)
    return path


def figures(cal, res, report: dict, out: Path) -> list[Path]:
    """Write the three figures of ``res`` (a ``calibrate.Result``) into ``out``."""
    paths = [sensitivity(res, out / "calibration_sensitivity.png"),
             misfit_by_iteration(res, out / "calibration_misfit.png"),
             best_curves(cal, res, out, out / "calibration_best_curves.png")]
    if any(t.fitted for t in res.targets):
        paths.append(best_envelope(res, out, out / "calibration_best_envelope.png"))
    return paths


def sensitivity(res, path: Path) -> Path:
    """Write ``sensitivity_figure(res)`` to ``path``."""
    return _save(sensitivity_figure(res), path)


def sensitivity_figure(res):
    """Each target against each free parameter (module docstring); the title wrapped to
    the figure's width, a log parameter's axis labelled by ``log_ticks``."""
    P, T = res.parameters, res.targets
    fig, axes = plt.subplots(len(T), len(P), figsize=(3.2 * len(P), 2.6 * len(T) + 0.4),
                             squeeze=False, sharex="col", sharey="row")
    vals = np.array([[v[p.key] for p in P] for v in res.values]).reshape(-1, len(P))
    cmap = plt.get_cmap("viridis", max(int(res.iteration.max()) + 1, 2))
    for j, t in enumerate(T):
        for k, p in enumerate(P):
            ax = axes[j, k]
            ax.axhspan(t.value - t.spread, t.value + t.spread, color="0.85", zorder=0)
            ax.axhline(t.value, color="0.4", lw=0.8)
            sd = np.where(np.isfinite(res.sd[:, j]), res.sd[:, j], 0.0)
            ax.errorbar(vals[:, k], res.mean[:, j], yerr=sd, fmt="none", ecolor="0.6",
                        lw=0.6)
            ax.scatter(vals[:, k], res.mean[:, j], c=res.iteration, cmap=cmap, s=14,
                       vmin=0, vmax=max(int(res.iteration.max()), 1))
            ax.plot(vals[res.best, k], res.mean[res.best, j], "r*", ms=10)
            if res.surrogate is not None:
                u = np.linspace(0.0, 1.0, 80)
                X = np.repeat(res.X[res.best][None, :], len(u), axis=0)
                X[:, k] = u
                mu, s = res.surrogate.predict(X)
                x = p.from_unit(u)
                ax.plot(x, mu[:, j], "C3-", lw=1)
                ax.fill_between(x, mu[:, j] - 2 * s[:, j], mu[:, j] + 2 * s[:, j],
                                color="C3", alpha=0.15, lw=0)
            if p.log:
                ax.set_xscale("log")
                log_ticks(ax.xaxis, *_span(p, vals[:, k]))
            if j == len(T) - 1:
                ax.set_xlabel(f"{p.key} [{key_unit(p.key)}]")
            if k == 0:
                unit = target_unit(t.key)
                if unit == "Pa":  # plotted in Pa, shown in kPa, MPa...
                    scale, unit = stress_unit(res.mean[:, j], np.array([t.value]))
                    ax.yaxis.set_major_formatter(FuncFormatter(
                        lambda v, _, s=scale: f"{v / s:g}"))
                ax.set_ylabel(f"{t.name} [{unit}]\n({t.key})", fontsize=8)
            ax.tick_params(labelsize=7)
    # wrapped to the figure's width: one parameter makes a figure 3.2 in wide
    fig.suptitle(textwrap.fill("targets vs parameters: points run (colour: iteration), target "
                               "± spread (grey), best (star), surrogate through the best "
                               "(red, ± 2 sd)", max(30, int(16 * 3.2 * len(P)))), fontsize=8)
    fig.tight_layout()
    return fig


def key_unit(key: str) -> str:
    """The unit of a scenario key, as its description in the schema gives it in brackets
    (``bondem keys``); "-" when it gives none."""
    import re

    from ..scenarios import keys

    try:
        desc = next((r["description"] for r in keys.rows() if r["key"] == key), "")
    except Exception:  # noqa: BLE001 - a label never stops a figure
        desc = ""
    found = re.findall(r"\[([^\]]+)\]", desc)
    return found[-1] if found else "-"


def target_unit(key: str) -> str:
    """The unit of a summary key from its suffix (``peak_stress_Pa``: Pa, ``phi_deg``: °)."""
    for suffix, unit in (("_Pa", "Pa"), ("_deg", "°"), ("_N", "N"), ("_m", "m"), ("_J", "J")):
        if key.endswith(suffix):
            return unit
    return "-"


def _span(p, values) -> tuple[float, float]:
    """The positive range of a log parameter: its bounds when it has them, else its values."""
    lo, hi = getattr(p, "low", None), getattr(p, "high", None)
    v = np.asarray(values, float)
    v = v[np.isfinite(v) & (v > 0)]
    if lo is None or hi is None or not (0 < lo < hi):
        lo, hi = (float(v.min()), float(v.max())) if v.size else (1.0, 10.0)
    return float(lo), float(hi)


# the tick sets of a log axis, sparsest first: decades, then 1-2-5, then every digit
_LOG_SUBS = ((1.0,), (1.0, 2.0, 5.0), (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0))


def log_ticks(axis, lo: float, hi: float, most: int = 4) -> list[float]:
    """Label a log ``axis`` spanning [lo, hi] with at most ``most`` ticks, the densest of
    decades, 1-2-5 and every digit that has two or more in the range (matplotlib labels the
    minor ticks of a short log axis, which then overlap), minor labels off; values printed
    with 3 significant digits (2e+05, 0.03). Returns the ticks."""
    from matplotlib.ticker import FixedLocator, NullFormatter

    if not (0 < lo < hi):
        return []
    chosen: list[float] = []
    for subs in _LOG_SUBS:
        ticks = [s * 10.0 ** e for e in range(math.floor(math.log10(lo)) - 1,
                                               math.ceil(math.log10(hi)) + 1) for s in subs]
        ticks = [t for t in ticks if lo * (1 - 1e-9) <= t <= hi * (1 + 1e-9)]
        if len(ticks) > most and subs == _LOG_SUBS[0]:  # many decades: every k-th
            ticks = ticks[::math.ceil(len(ticks) / most)]
        elif len(ticks) > most:  # this set is too dense: keep the sparser one
            break
        chosen = ticks
        if len(ticks) >= 2:
            break
    if len(chosen) < 2:  # less than a digit step: the ends
        chosen = [lo, hi]
    axis.set_major_locator(FixedLocator(chosen))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
    axis.set_minor_formatter(NullFormatter())
    return chosen


def misfit_by_iteration(res, path: Path) -> Path:
    """Write ``misfit_figure(res)`` to ``path``."""
    return _save(misfit_figure(res), path)


def misfit_figure(res):
    """The misfit of every point by evaluation (log scale), the best so far."""
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    n = np.arange(1, len(res.misfit) + 1)
    finite = np.isfinite(res.misfit)
    sc = ax.scatter(n[finite], res.misfit[finite], c=res.iteration[finite], cmap="viridis",
                    s=16)
    best = np.minimum.accumulate(np.where(finite, res.misfit, np.inf))
    ax.step(n, best, "k-", where="post", lw=1, label="best so far")
    ax.axhline(1.0, color="C3", lw=0.8, ls="--", label="RMS misfit 1 (targets met: every "
               "|z| ≤ 1)")
    ax.set_yscale("log")
    ax.set_xlabel("point [-] (evaluation order)")
    ax.set_ylabel("misfit sqrt(mean z²) [-]\nz = (y − v)/spread")
    fig.colorbar(sc, ax=ax, label="iteration [-]")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _history(path: Path) -> dict[str, np.ndarray] | None:
    """history.csv under the record names (None: not there, or empty)."""
    from ..scenarios.columns import read_csv

    try:
        h = read_csv(path)
    except OSError:
        return None
    return h or None


def _folders(out: Path, folders: list) -> list[Path]:
    """The case folders a calibration's results name, each inside ``out`` (a name that
    leads out of it, or through a link, is skipped: files read back are data)."""
    from ..validation import BondemInputError

    inside = []
    for f in folders:
        try:
            inside.append(C.case_folder(out, f))
        except (BondemInputError, TypeError):
            continue
    return inside


def best_curves(cal, res, out: Path, path: Path) -> Path:
    tests = cal.tests
    fig, axes = plt.subplots(1, len(tests), figsize=(5.0 * len(tests), 3.8), squeeze=False)
    folders = res.extras[res.best].get("folders") or []
    for ax, test in zip(axes[0], tests, strict=True):
        smax = 0.0
        emax = 0.0
        for d in _folders(out, folders):
            s = C.read_summary(d)
            h = _history(d / "history.csv")
            if not s or s.get("test") != test or h is None:
                continue
            if "axial_stress" not in h or "axial_strain" not in h:
                continue
            stress = h["axial_stress"]
            seed = (C.read_record(d) or {}).get("seed")
            ax.plot(h["axial_strain"], stress, lw=0.9, label=f"seed {seed}")
            smax = max(smax, float(np.nanmax(stress)))
            emax = max(emax, float(np.nanmax(h["axial_strain"])))
        for k, t in enumerate(cal.targets):
            if t.test != test:
                continue
            color = f"C{k + 3}"
            if t.key in STRENGTHS:
                ax.axhspan(t.value - t.spread, t.value + t.spread, color=color, alpha=0.2,
                           lw=0, label=f"{t.name} target ± spread")
            elif t.key == "young_modulus_Pa" and smax > 0:
                e = np.linspace(0.0, min(emax, 1.2 * smax / t.value), 20)
                ax.plot(e, t.value * e, color=color, lw=1, label=f"{t.name} target")
                ax.fill_between(e, (t.value - t.spread) * e, (t.value + t.spread) * e,
                                color=color, alpha=0.2, lw=0)
        scale, unit = stress_unit(np.array(ax.get_ylim()))  # plotted in Pa, shown in kPa...
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _, k=scale: f"{v / k:g}"))
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.set_xlabel("axial strain [-]")
        ax.set_ylabel(f"axial stress [{unit}] (compression +)" if test != "brazilian"
                      else f"splitting stress 2F/(πDt) [{unit}]")
        ax.set_title(f"best point: {test}", fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    return _save(fig, path)


def best_envelope(res, out: Path, path: Path) -> Path:
    from . import strength
    from .calibrate_targets import CONFINEMENT, STATES

    groups = list(dict.fromkeys((t.test, t.state) for t in res.targets if t.fitted))
    fig, axes = plt.subplots(1, len(groups), figsize=(5.0 * len(groups), 4.0), squeeze=False)
    folders = res.extras[res.best].get("folders") or []
    for ax, (test, state) in zip(axes[0], groups, strict=True):
        mine = [t for t in res.targets if t.fitted and (t.test, t.state) == (test, state)]
        conf = {p for t in mine for p in t.confining_stress}
        pts = []
        for d in _folders(out, folders):
            s = C.read_summary(d) or {}
            values = (C.read_record(d) or {}).get("values") or {}
            v = s.get(STATES[state])
            if s.get("test") == test and values.get(CONFINEMENT) in conf and v:
                pts.append(v)
        if len(pts) < 2:
            ax.set_title(f"best point: {test}, {state}: no fit", fontsize=9)
            continue
        s1, s3 = np.array(pts, float).T
        ax.plot(s3, s1, "ko", ms=4, label="best point's runs")
        fit = strength.fit(s1, s3)["s1s3"]
        x = np.linspace(min(0.0, s3.min()), 1.1 * s3.max(), 20)
        k, unit = stress_unit(s1)  # plotted in Pa, shown in kPa or MPa
        ax.plot(x, fit["slope"] * x + fit["intercept_Pa"], "k-", lw=1,
                label=f"fit: c = {fit['c_Pa'] / k:.3g} {unit}, φ = {fit['phi_deg']:.3g}°")
        c = next((t.value for t in mine if t.key == "c_Pa"), fit["c_Pa"])
        phi = next((t.value for t in mine if t.key == "phi_deg"), fit["phi_deg"])
        ax.plot(x, strength.envelope(c, phi, x), "C3--", lw=1,
                label=f"target: c = {c / k:.3g} {unit}, φ = {phi:.3g}°")
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(FuncFormatter(lambda v, _, k=k: f"{v / k:g}"))
        ax.set_xlabel(f"σ3 [{unit}] (compression +)")
        ax.set_ylabel(f"σ1 [{unit}] at the {state}")
        ax.set_title(f"best point: {test}, {state}", fontsize=9)
        ax.legend(fontsize=7)
    return _save(fig, path)
