"""Figures and tables of a laboratory test: stress–strain curve with breaks by mode and the
failure marked (biaxial: the deviator q = σ1 − σ3 and, below, the volumetric strain), broken
bonds against strain, and the sample with its bonds coloured by state (the crack pattern:
each broken bond drawn where it broke). Every file is written atomically. Lab stresses and
strains are compression-positive (tension test: tension-positive), as in ``lab``."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from ..io import atomic_write, write_png  # noqa: E402

MODE_COLOURS = {"tension": "tab:red", "compression": "k", "shear": "tab:blue",
                "moment": "tab:green", "mixed": "tab:purple"}
STRESS_LABEL = {"uniaxial": "axial stress σ1 [Pa] (compression +)",
                "biaxial": "stress [Pa] (compression +)",
                "brazilian": "splitting stress 2F/(πDt) [Pa]",
                "tension": "tensile stress [Pa]",
                "periodic_biaxial": "stress [Pa] (compression +)",
                "simple_shear": "shear stress τ [Pa]"}


def _save(fig, path: Path, **kw) -> None:
    write_png(path, fig, **kw)


def write_csv(path: Path, columns: list[str], rows) -> None:
    """A CSV with a header; floats written with repr (round-trip exact)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([repr(float(v)) if isinstance(v, float | np.floating) else v for v in row])
    atomic_write(path, buf.getvalue().encode())


def stress_strain(path: Path, test: str, h: dict[str, np.ndarray],
                  failure: dict | None = None) -> None:
    """The load against the axial strain, the broken bonds by mode on a second axis, the
    failure (``monitor``: strength and the first drop) marked; biaxial: σ1, σ3 and q, and
    the volumetric strain in a panel below."""
    biaxial = test in ("biaxial", "periodic_biaxial") and "deviator" in h
    shear = test == "simple_shear" and "normal_stress" in h
    if biaxial or shear:
        fig, (ax, axv) = plt.subplots(2, 1, figsize=(6.4, 6.4), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 2]})
    else:
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
    eps = h["axial_strain"]
    if biaxial:
        ax.plot(eps, h["deviator"], "k-", lw=1.5, label="q = σ1 − σ3")
        ax.plot(eps, h["axial_stress"], color="0.5", lw=1, label="σ1")
        ax.plot(eps, h["lateral_stress"], color="0.5", lw=1, ls=":", label="σ3")
    elif shear:
        ax.plot(eps, h["axial_stress"], "k-", lw=1.5, label="τ")
        ax.plot(eps, h["normal_stress"], color="0.5", lw=1, ls=":", label="σ_n (held)")
    else:
        ax.plot(eps, h["axial_stress"], "k-", lw=1.5, label="stress")
    if failure is not None:
        ax.plot([failure["strain_at_strength"]], [failure["strength"]], "v", color="tab:orange",
                ms=8, label="strength (peak before failure)")
        ax.plot([failure["strain"]], [failure["load"]], "x", color="tab:orange", ms=8,
                mew=2, label="failure (first drop)")
    ax.set_ylabel(STRESS_LABEL[test])
    ax2 = ax.twinx()
    for mode, col in MODE_COLOURS.items():
        key = f"broken_{mode}"
        if key in h and h[key].max() > 0:
            ax2.plot(eps, h[key], color=col, lw=1, ls="--", label=f"broken: {mode}")
    ax2.set_ylabel("broken bonds")
    handles = [h for a in (ax, ax2) for h in a.get_legend_handles_labels()[0]]
    ax2.legend(handles=handles, loc="upper left", fontsize=7, framealpha=0.85)
    ax.set_title(f"{test} test")
    if biaxial or shear:
        axv.plot(eps, h["volumetric_strain"], "k-", lw=1.5)
        axv.axhline(0.0, color="0.7", lw=0.8)
        axv.set_ylabel("volumetric strain ε_v [-]\n(compression +, dilation −)")
        axv.set_xlabel("shear strain γ [-]" if shear else "axial strain ε1 [-] (compression +)")
    else:
        ax.set_xlabel("axial strain [-]")
    fig.tight_layout()
    _save(fig, path, dpi=110)


def broken_bonds(path: Path, h: dict[str, np.ndarray]) -> None:
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(h["axial_strain"], h["broken"], "k-", lw=1.5, label="all")
    for mode, col in MODE_COLOURS.items():
        key = f"broken_{mode}"
        if key in h and h[key].max() > 0:
            ax.plot(h["axial_strain"], h[key], color=col, lw=1, label=mode)
    ax.set_xlabel("axial strain [-]")
    ax.set_ylabel("broken bonds")
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path, dpi=110)


def sample_picture(path: Path, sim, title: str = "") -> None:
    """Disks (those moved by the boundary darker: grips, loading arcs), intact bonds (grey)
    and broken bonds coloured by failure mode. A broken bond
    is drawn where it broke (its last break in ``sim.breaks``), along its pair's present
    direction with the length of the touching pair: a disk that flew away after the break
    does not draw a long line across the sample."""
    p, b = sim.particles, sim.bonds
    cell = sim.cell
    fig, ax = plt.subplots(figsize=(5, 7) if cell is None else (6, 6))
    held = p.dof != 0  # grips, loading arcs: darker
    x, radius = p.x, p.radius
    shifts = np.zeros((1, 2))
    if cell is not None:  # the disks wrapped, with the images of those crossing a side
        xw, rows, pos = cell.images()
        x, radius = np.concatenate([xw, pos]), np.concatenate([p.radius, p.radius[rows]])
        held = np.concatenate([held, held[rows]])
        shifts = np.array([cell.h @ np.array([sx, sy], float) for sx in (-1, 0, 1)
                           for sy in (-1, 0, 1)])
    clip = None if cell is None else Polygon(cell.outline(), closed=True,
                                             transform=ax.transData)
    disks = PatchCollection([Circle(c, r) for c, r in zip(x, radius, strict=True)],
                            facecolor=np.where(held, "0.7", "0.92"), edgecolor="0.75",
                            linewidth=0.2)
    ax.add_collection(disks)
    if len(b):
        if cell is None:
            seg = np.stack([p.x[b.i], p.x[b.j]], axis=1)
        else:  # from i to the nearest image of j, and that segment's images (clipped)
            xi = xw[b.i]
            seg = np.stack([xi, xi - cell.minimum_image(xi - xw[b.j])], axis=1)
        intact = b.intact
        log = sim.breaks
        if len(log["bond"]):
            where = np.full((len(b), 2), np.nan)
            _, first = np.unique(log["bond"][::-1], return_index=True)
            last = len(log["bond"]) - 1 - first  # each bond's last break (re-bonding)
            where[log["bond"][last]] = np.column_stack([log["x"][last], log["y"][last]])
            if cell is not None:
                where = np.where(np.isfinite(where), cell.wrap(np.nan_to_num(where)), np.nan)
            d = seg[:, 1] - seg[:, 0]
            n = np.hypot(d[:, 0], d[:, 1])
            half = 0.5 * (p.radius[b.i] + p.radius[b.j])
            u = d / np.where(n > 0, n, 1.0)[:, None]
            at = ~intact & np.isfinite(where[:, 0])
            seg[at, 0] = where[at] - half[at, None] * u[at]
            seg[at, 1] = where[at] + half[at, None] * u[at]
        lines = [LineCollection(np.concatenate([seg[intact] + s for s in shifts]),
                                colors="0.55", linewidths=0.3)]
        modes = b.mode
        for mode, col in MODE_COLOURS.items():
            sel = (~intact) & (modes == mode)
            if sel.any():
                lines.append(LineCollection(np.concatenate([seg[sel] + s for s in shifts]),
                                            colors=col, linewidths=1.4,
                                            label=f"{mode} ({int(sel.sum())})"))
        for lc in lines:
            ax.add_collection(lc)
            if clip is not None:
                lc.set_clip_path(clip)
    if clip is not None:
        disks.set_clip_path(clip)
        ax.add_patch(Polygon(cell.outline(), closed=True, fill=False, edgecolor="k",
                             linewidth=0.8))
    pad = 2.0 * float(p.radius.max())
    frame = x if cell is None else cell.outline()
    pad = pad if cell is None else 0.02 * float(np.ptp(frame[:, 0]))
    ax.set_xlim(float(frame[:, 0].min()) - pad, float(frame[:, 0].max()) + pad)
    ax.set_ylim(float(frame[:, 1].min()) - pad, float(frame[:, 1].max()) + pad)
    ax.set_aspect("equal")
    if len(b) and (~b.intact).any():
        ax.legend(loc="upper right", fontsize=7, title="broken bonds", title_fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    _save(fig, path, dpi=120, bbox_inches="tight")
