"""The figures of ``bondem strength``: Mohr circles with the envelope, q–p with the fit, and
every stress–strain curve overlaid, coloured by confinement (one set per confined test)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..io import write_png  # noqa: E402
from ..scenarios import columns  # noqa: E402
from ..scenarios.report import si_axis, si_text  # noqa: E402
from . import strength  # noqa: E402


def _save(fig, path: Path) -> None:
    """PNG (>= 200 dpi) and PDF beside it; legends are placed outside the axes."""
    write_png(path, fig, bbox_inches="tight")


def _legend(ax, **kw) -> None:
    """The legend to the right of the axes, never over the data or the ticks."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7,
              frameon=False, **kw)


def _history(path: Path) -> dict[str, np.ndarray] | None:
    """A case's history.csv under the record names (headers carry units: ``columns``)."""
    try:
        h = columns.read_csv(path)
    except OSError:
        return None
    return h if h and len(next(iter(h.values()))) else None


def figures(rows: list[dict], result: dict, out: Path) -> list[Path]:
    """Write the figures of ``bondem strength`` into ``out``; returns their paths. Each
    drawing function returns its figure (closed once saved: for inspection)."""
    made = []
    for test, block in result["tests"].items():
        if "peak" in block:
            for name, draw in (("mohr", _mohr), ("qp", _qp)):
                draw(test, block, out / f"strength_{test}_{name}.png")
                made.append(out / f"strength_{test}_{name}.png")
        _curves(test, rows, out, out / f"strength_{test}_curves.png")
        made.append(out / f"strength_{test}_curves.png")
    return made


def _mohr(test: str, block: dict, path: Path):
    """The Mohr circles at the peak (upper halves, τ >= 0: the convention) framed on the
    circles, with equal scales on both axes, and the envelopes over that frame."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    pts = block["peak"]["points"]
    conf = sorted({p["confining_stress_Pa"] for p in pts})
    cmap = plt.get_cmap("viridis", max(len(conf), 2))
    th = np.linspace(0.0, math.pi, 90)
    for p in pts:
        c, r = 0.5 * (p["sigma1_Pa"] + p["sigma3_Pa"]), 0.5 * (p["sigma1_Pa"] - p["sigma3_Pa"])
        ax.plot(c + r * np.cos(th), r * np.sin(th), lw=0.8,
                color=cmap(conf.index(p["confining_stress_Pa"])))
    f = block["peak"]["fit"]["s1s3"]
    x0, x1, top = mohr_frame(pts)
    sn = np.linspace(x0, x1, 50)
    tan = math.tan(math.radians(f["phi_deg"]))
    ci = f.get("c_interval_Pa")
    label = (f"peak: c = {si_text(f['c_Pa'], 'Pa')}, φ = {f['phi_deg']:.1f}°"
             + (f"\n(c 95 %: {si_text(ci[0], 'Pa')} to {si_text(ci[1], 'Pa')})"
                if ci else ""))
    ax.plot(sn, f["c_Pa"] + sn * tan, "k-", lw=1.5, label=label)
    if "residual" in block:
        g = block["residual"]["fit"]["s1s3"]
        ax.plot(sn, g["c_Pa"] + sn * math.tan(math.radians(g["phi_deg"])), "k--", lw=1,
                label=f"residual: c = {si_text(g['c_Pa'], 'Pa')}, φ = {g['phi_deg']:.1f}°")
    smax = max(abs(x0), abs(x1))
    unit = si_axis(ax.xaxis, [smax])
    si_axis(ax.yaxis, [smax])
    ax.set_xlabel(f"normal stress σ [{unit}] (compression +)")
    ax.set_ylabel(f"shear stress τ [{unit}]")
    ax.set_xlim(x0, x1)
    ax.set_ylim(0.0, top)
    ax.set_aspect("equal", adjustable="box")  # the frame fits the circles, not the reverse
    _legend(ax)
    ax.set_title(f"{test}: Mohr circles at the peak,\nMohr–Coulomb envelope", fontsize=9)
    fig.tight_layout()
    _save(fig, path)
    return fig


# the margin around the Mohr circles (a fraction of the largest diameter)
MOHR_MARGIN = 0.05


def mohr_frame(points: list[dict]) -> tuple[float, float, float]:
    """(σ_min, σ_max, τ_max) [Pa] framing the Mohr circles of ``points`` (σ1, σ3): from the
    smallest σ3 (or 0, the origin, when every σ3 is above 0 by less than the largest
    diameter: the envelope's intercept c is then in view) to the largest σ1, up to the
    largest radius, with a margin of MOHR_MARGIN × the largest diameter."""
    s1 = np.array([p["sigma1_Pa"] for p in points], float)
    s3 = np.array([p["sigma3_Pa"] for p in points], float)
    d = float(np.max(s1 - s3)) if s1.size else 1.0
    d = d if d > 0 else max(float(np.max(np.abs(s1))), 1.0)
    lo = float(np.min(s3))
    lo = min(lo, 0.0) if lo < d else lo
    pad = MOHR_MARGIN * d
    return lo - pad, float(np.max(s1)) + pad, 0.5 * d * (1.0 + 2.0 * MOHR_MARGIN)


def _qp(test: str, block: dict, path: Path):
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for state, mark in (("peak", "o"), ("residual", "s")):
        if state not in block:
            continue
        pts = block[state]["points"]
        p = np.array([0.5 * (x["sigma1_Pa"] + x["sigma3_Pa"]) for x in pts])
        q = np.array([x["sigma1_Pa"] - x["sigma3_Pa"] for x in pts])
        f = block[state]["fit"]["st"]
        line = np.linspace(0.0, p.max() * 1.05, 20)
        ax.plot(p, q, mark, ms=4, mfc="none", label=f"{state}")
        ax.plot(line, 2.0 * (f["slope"] * line + f["intercept_Pa"]), "-", lw=1,
                label=f"{state} fit: R² = {f['r2']:.3f}")
    top = [x["sigma1_Pa"] for state in ("peak", "residual") if state in block
           for x in block[state]["points"]]
    unit = si_axis(ax.xaxis, top)
    si_axis(ax.yaxis, top)
    ax.set_xlabel(f"p = (σ1 + σ3)/2 [{unit}]")
    ax.set_ylabel(f"q = σ1 − σ3 [{unit}]")
    _legend(ax)
    ax.set_title(f"{test}: q–p", fontsize=9)
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    fig.tight_layout()
    _save(fig, path)
    return fig


def _curves(test: str, rows: list[dict], out: Path, path: Path):
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    mine = [r for r in rows if r["test"] == test]
    conf = sorted({r["confining_stress_Pa"] for r in mine})
    cmap = plt.get_cmap("viridis", max(len(conf), 2))
    key = "axial_stress" if test == "simple_shear" else "deviator"
    for r in mine:
        h = _history(out / "cases" / r["case"] / "history.csv")
        if h is None or key not in h:
            continue
        k = conf.index(r["confining_stress_Pa"])
        ax.plot(h["axial_strain"], h[key], lw=0.8, color=cmap(k),
                label=si_text(conf[k], "Pa") if r is next(x for x in mine
                                                       if x["confining_stress_Pa"] == conf[k])
                else None)
    ax.set_xlabel("shear strain γ [-]" if test == "simple_shear" else "axial strain ε1 [-]")
    unit = si_axis(ax.yaxis, *(np.asarray(line.get_ydata()) for line in ax.get_lines()))
    ax.set_ylabel(f"τ [{unit}]" if test == "simple_shear" else f"q = σ1 − σ3 [{unit}]")
    _legend(ax, title="confinement", title_fontsize=7)
    ax.set_title(f"{test}: every curve, coloured by confinement", fontsize=9)
    ax.set_xlim(left=0.0)
    fig.tight_layout()
    _save(fig, path)
    return fig


__all__ = ["figures", "strength"]
