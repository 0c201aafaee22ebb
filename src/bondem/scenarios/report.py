"""Figures and tables of a laboratory test: stress–strain curve with breaks by mode and the
failure marked (biaxial: the deviator q = σ1 − σ3 and, below, the volumetric strain), broken
bonds against strain, and the sample with its bonds coloured by state (the crack pattern:
each broken bond drawn where it broke). Every file is written atomically. Lab stresses and
strains are compression-positive (tension test: tension-positive), as in ``lab``."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.colors import LinearSegmentedColormap  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Patch, Polygon  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

from ..io import write_png  # noqa: E402
from ..walls import Box  # noqa: E402
from ..walls import Circle as RigidCircle  # noqa: E402

# the figures of a run: each written as NAME.png (>= 200 dpi) and NAME.pdf beside it
FIGURES = ("stress_strain", "broken_bonds", "sample")
DPI = 200
MODE_COLOURS = {"tension": "tab:red", "compression": "k", "shear": "tab:blue",
                "moment": "tab:green", "mixed": "tab:purple"}
STRESS_LABEL = {"uniaxial": "axial stress σ1 (compression +)",
                "biaxial": "stress (compression +)",
                "brazilian": "splitting stress 2F/(πDt)",
                "tension": "tensile stress (tension +)",
                "periodic_biaxial": "stress (compression +)",
                "simple_shear": "shear stress τ"}
MODULUS = {"simple_shear": "G"}  # the symbol of the fitted modulus (default E)
# SI prefixes of a stress axis, largest first
_PREFIXES = ((1e9, "GPa"), (1e6, "MPa"), (1e3, "kPa"), (1.0, "Pa"))


def si_axis(axis, *arrays) -> str:
    """Tick labels of a stress ``axis`` (``ax.xaxis``, ``ax.yaxis``) plotted in Pa shown in
    the SI prefix of ``arrays`` [Pa] (``stress_unit``); returns the unit for the label."""
    scale, unit = stress_unit(*arrays)
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v / scale:.4g}"))
    return unit


def _save(fig, path: Path, **kw) -> None:
    write_png(path, fig, dpi=DPI, **kw)


def stress_unit(*arrays) -> tuple[float, str]:
    """The SI prefix of a stress axis holding ``arrays`` [Pa]: (scale [Pa], unit), the largest
    prefix with the largest finite |value| at least 1 of it (kPa for 2e5 Pa)."""
    top = max([float(np.nanmax(np.abs(a))) for a in arrays
               if np.size(a) and np.isfinite(a).any()] or [0.0])
    for scale, unit in _PREFIXES:
        if top >= scale:
            return scale, unit
    return 1.0, "Pa"


def stress_strain(path: Path, test: str, h: dict[str, np.ndarray],
                  failure: dict | None = None, fit: dict | None = None) -> None:
    """The load against the axial strain (stress axis in kPa, MPa... as the values ask), the
    broken bonds by mode on a second axis, the peak marked (with the failure, ``monitor``:
    strength and first drop, when there is one), the fitted modulus ``fit``
    (``results.modulus_fit``) drawn as a line over the loading branch; biaxial: σ1, σ3 and
    q, and the volumetric strain in a panel below. The legend lies below the axes (never
    over the data or the ticks). Written as PNG and PDF."""
    biaxial = test in ("biaxial", "periodic_biaxial") and "deviator" in h
    shear = test == "simple_shear" and "normal_stress" in h
    if biaxial or shear:
        fig, (ax, axv) = plt.subplots(2, 1, figsize=(6.4, 7.2), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 2]},
                                      layout="constrained")
    else:
        fig, ax = plt.subplots(figsize=(6.4, 5.0), layout="constrained")
    eps = h["axial_strain"]
    load = h["deviator"] if biaxial else h["axial_stress"]
    scale, unit = stress_unit(*(h[k] for k in ("axial_stress", "lateral_stress",
                                               "normal_stress", "deviator") if k in h))
    if biaxial:
        ax.plot(eps, h["deviator"] / scale, "k-", lw=1.5, label="q = σ1 − σ3")
        ax.plot(eps, h["axial_stress"] / scale, color="0.5", lw=1, label="σ1")
        ax.plot(eps, h["lateral_stress"] / scale, color="0.5", lw=1, ls=":", label="σ3")
    elif shear:
        ax.plot(eps, h["axial_stress"] / scale, "k-", lw=1.5, label="τ")
        ax.plot(eps, h["normal_stress"] / scale, color="0.5", lw=1, ls=":",
                label="σ_n (held)")
    else:
        ax.plot(eps, h["axial_stress"] / scale, "k-", lw=1.5, label="stress")
    if fit is not None:
        e = np.array(fit["strain_range"])
        sym = MODULUS.get(test, "E")
        ax.plot(e, (fit["modulus"] * e + fit["intercept"]) / scale, "-", color="tab:cyan",
                lw=2.5, alpha=0.8, zorder=1,
                label=f"{sym} = {si_text(fit['modulus'], 'Pa')} (fit, "
                      f"{100 * fit['window'][0]:.0f}–{100 * fit['window'][1]:.0f} % of peak)")
    if failure is not None:
        ax.plot([failure["strain_at_strength"]], [failure["strength"] / scale], "v",
                color="tab:orange", ms=8,
                label=f"peak (strength) {si_text(failure['strength'], 'Pa')}")
        ax.plot([failure["strain"]], [failure["load"] / scale], "x", color="tab:orange",
                ms=8, mew=2, label="failure (first drop)")
    elif len(load) and np.isfinite(load).any():
        k = int(np.nanargmax(load))
        ax.plot([eps[k]], [load[k] / scale], "v", color="tab:orange", ms=8,
                label=f"peak {si_text(float(load[k]), 'Pa')}")
    ax.set_ylabel(f"{STRESS_LABEL[test]} [{unit}]")
    ax2 = ax.twinx()
    for mode, col in MODE_COLOURS.items():
        key = f"broken_{mode}"
        if key in h and h[key].max() > 0:
            ax2.plot(eps, h[key], color=col, lw=1, ls="--", label=f"broken: {mode}")
    ax2.set_ylabel("broken bonds")
    ax2.set_ylim(bottom=0.0)
    handles = [x for a in (ax, ax2) for x in a.get_legend_handles_labels()[0]]
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=7,
               frameon=False)
    ax.set_title(f"{test} test")
    if biaxial or shear:
        axv.plot(eps, h["volumetric_strain"], "k-", lw=1.5)
        axv.axhline(0.0, color="0.7", lw=0.8)
        axv.set_ylabel("volumetric strain ε_v [-]\n(compression +, dilation −)")
        axv.set_xlabel("shear strain γ [-]" if shear else "axial strain ε1 [-] (compression +)")
    else:
        ax.set_xlabel("axial strain [-]")
    _save(fig, path)


def si_text(value: float, unit: str) -> str:
    """``value`` [unit] with its SI prefix, 3 significant digits: 1.23 GPa."""
    if not math.isfinite(value):
        return f"– {unit}"
    for scale, prefix in ((1e9, "G"), (1e6, "M"), (1e3, "k"), (1.0, "")):
        if abs(value) >= scale:
            return f"{value / scale:.3g} {prefix}{unit}"
    return f"{value:.3g} {unit}"


def broken_bonds(path: Path, h: dict[str, np.ndarray]) -> None:
    """Broken bonds (all, by mode) against the axial strain; legend outside the axes."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6), layout="constrained")
    ax.plot(h["axial_strain"], h["broken"], "k-", lw=1.5, label="all")
    for mode, col in MODE_COLOURS.items():
        key = f"broken_{mode}"
        if key in h and h[key].max() > 0:
            ax.plot(h["axial_strain"], h[key], color=col, lw=1, label=mode)
    ax.set_xlabel("axial strain [-]")
    ax.set_ylabel("broken bonds")
    ax.set_ylim(bottom=0.0)
    fig.legend(loc="outside right upper", fontsize=8, title="failure mode",
               title_fontsize=8, frameon=False)
    _save(fig, path)


def sample_picture(path: Path, sim, title: str = "", damage: bool = False,
                   frame: tuple[float, float, float, float] | None = None) -> None:
    """Disks (those moved by the boundary darker: grips, loading arcs), intact bonds (grey;
    with ``damage``, coloured by their damage η from 0 to 1: the damage map) and broken
    bonds coloured by failure mode; ``frame`` = (x0, x1, y0, y1) [m]: the region drawn
    (default: every disk's, or the cell's). A broken bond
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
        if damage:  # grey (undamaged) to dark red (about to break)
            lines = [LineCollection(np.concatenate([seg[intact] + s for s in shifts]),
                                    array=np.tile(b.damage[intact], len(shifts)),
                                    cmap=DAMAGE_COLOURS, linewidths=0.8)]
            lines[0].set_clim(0.0, 1.0)
        else:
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
    rmax = float(p.radius.max())
    region = frame
    frame = x if cell is None else cell.outline()
    pad = 3.0 * rmax if cell is None else 0.02 * float(np.ptp(frame[:, 0]))
    xlim = (float(frame[:, 0].min()) - pad, float(frame[:, 0].max()) + pad)
    ylim = (float(frame[:, 1].min()) - pad, float(frame[:, 1].max()) + pad)
    if region is not None:
        xlim, ylim = (region[0] - pad, region[1] + pad), (region[2] - pad, region[3] + pad)
    walls = _draw_walls(ax, sim.walls, 2.0 * rmax, max(np.ptp(xlim), np.ptp(ylim)))
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    handles = [Line2D([], [], color="0.55", lw=0.8, label="intact bond")] if len(b) else []
    if len(b) and (~b.intact).any():
        handles += [Line2D([], [], color=lc.get_color()[0], lw=1.4,
                           label=f"broken: {lc.get_label()}") for lc in lines[1:]]
    if held.any():
        handles.append(Patch(facecolor="0.7", edgecolor="0.75",
                             label="disks moved with the grips / loading arcs"))
    if walls:
        rigid = any(isinstance(w, Box | RigidCircle) for w in sim.walls)
        handles.append(Patch(facecolor=WALL_COLOUR, label="base and indenter (rigid)"
                             if rigid else "platens (walls)"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0),
              borderaxespad=0.0, fontsize=7, frameon=False)
    if damage and len(b):
        bar = fig.colorbar(lines[0], ax=ax, orientation="horizontal", fraction=0.05,
                           pad=0.12)
        bar.set_label("damage η of the intact bonds [-]", fontsize=7)
        bar.ax.tick_params(labelsize=7)
    ax.set_title(title, fontsize=9)
    mm = FuncFormatter(lambda v, _: f"{1e3 * v:.4g}")
    ax.xaxis.set_major_formatter(mm)
    ax.yaxis.set_major_formatter(mm)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.tick_params(labelsize=7)
    _save(fig, path, bbox_inches="tight")


WALL_COLOUR = "0.3"
DAMAGE_COLOURS = LinearSegmentedColormap.from_list("damage", ["0.65", "tab:orange", "darkred"])


def _draw_walls(ax, walls, thickness: float, span: float) -> int:
    """Each wall (``walls.Line``: a platen) as a dark band of ``thickness`` [m] behind its
    line (on the side away from its normal), ``span`` [m] long each way (the axes clip it);
    a rigid body (``Box``, ``Circle``) as its outline, filled; returns how many were
    drawn."""
    for w in walls:
        if isinstance(w, Box | RigidCircle):
            ax.add_patch(Polygon(w.outline(), closed=True, facecolor=WALL_COLOUR,
                                 edgecolor="none", alpha=0.8, zorder=3))
            continue
        n = np.asarray(w.normal, float)
        t = np.array([-n[1], n[0]])
        a, c = w.point - span * t, w.point + span * t
        ax.add_patch(Polygon([a, c, c - thickness * n, a - thickness * n], closed=True,
                             facecolor=WALL_COLOUR, edgecolor="none", zorder=3))
    return len(walls)
