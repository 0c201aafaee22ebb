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
    fig.tight_layout()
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
    P, T = res.parameters, res.targets
    fig, axes = plt.subplots(len(T), len(P), figsize=(3.2 * len(P), 2.6 * len(T)),
                             squeeze=False)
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
            if j == len(T) - 1:
                ax.set_xlabel(p.key)
            if k == 0:
                ax.set_ylabel(f"{t.name} ({t.key})", fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle("targets vs parameters: points run (colour: iteration), target ± spread "
                 "(grey), best (star), surrogate through the best (red, ± 2 sd)", fontsize=8)
    return _save(fig, path)


def misfit_by_iteration(res, path: Path) -> Path:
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
    ax.set_xlabel("point (evaluation order)")
    ax.set_ylabel("misfit sqrt(mean z²), z = (y − v)/spread")
    fig.colorbar(sc, ax=ax, label="iteration")
    ax.legend(fontsize=7)
    return _save(fig, path)


def _history(path: Path) -> dict[str, np.ndarray] | None:
    """history.csv under the record names (None: not there, or empty)."""
    from ..scenarios.columns import read_csv

    try:
        h = read_csv(path)
    except OSError:
        return None
    return h or None


def best_curves(cal, res, out: Path, path: Path) -> Path:
    tests = cal.tests
    fig, axes = plt.subplots(1, len(tests), figsize=(5.0 * len(tests), 3.8), squeeze=False)
    folders = res.extras[res.best].get("folders") or []
    for ax, test in zip(axes[0], tests, strict=True):
        smax = 0.0
        emax = 0.0
        for f in folders:
            s = C.read_summary(out / f)
            h = _history(out / f / "history.csv")
            if not s or s.get("test") != test or h is None:
                continue
            if "axial_stress" not in h or "axial_strain" not in h:
                continue
            stress = h["axial_stress"]
            seed = (C.read_record(out / f) or {}).get("seed")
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
        for f in folders:
            s = C.read_summary(out / f) or {}
            values = (C.read_record(out / f) or {}).get("values") or {}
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
