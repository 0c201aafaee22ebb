"""Figures and tables of a laboratory test: stress–strain curve with breaks by mode and the
failure marked (biaxial: the deviator q = σ1 − σ3 and, below, the volumetric strain; simple
shear: τ, its pre-peak branch in a panel of its own and the volumetric strain; Brazilian:
the platen force against the platen displacement), broken bonds against strain, and the
sample with its bonds coloured by state (the crack pattern: each broken bond drawn where it
broke). Every file is written atomically; the drawing functions return their figure (closed
once saved) so that tests can check it. Print rules (``tests/test_figures.py``): a strain
axis starts at the data's first strain, the modulus line lies within the data, every axis
label carries its unit in brackets, nothing lies outside the figure. Lab stresses and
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
                  failure: dict | None = None, fit: dict | None = None,
                  lab: dict | None = None, thickness: float = 1.0):
    """The load against the strain (stress axis in kPa, MPa... as the values ask), the
    broken bonds by mode on a second axis, the peak marked (with the failure, ``monitor``:
    strength and first drop, when there is one), the fitted modulus ``fit``
    (``results.modulus_fit``) drawn as a line over the loading branch, clipped to the data
    (never before the first strain nor beyond the curves' stresses); biaxial: σ1, σ3 and q,
    and the volumetric strain in a panel below; simple shear: τ over the whole run, the
    pre-peak branch (γ up to ``ZOOM`` × the strain at the peak) in a panel of its own and
    the volumetric strain; Brazilian: the platen force F [N, kN] against the platen
    displacement δ [mm] when ``lab`` (``lab.prepare``'s state: ``diameter``, ``width0``)
    and the sample's ``thickness`` [m] are given (F = σ_t π D t / 2, δ = ε D; without
    them: the splitting stress against δ/D). The strain axis starts at the data's first
    strain. The legend lies below the axes (never over the data or the ticks). Written as
    PNG and PDF; returns the figure (closed: for inspection)."""
    biaxial = test in ("biaxial", "periodic_biaxial") and "deviator" in h
    shear = test == "simple_shear" and "normal_stress" in h
    if biaxial:
        fig, (ax, axv) = plt.subplots(2, 1, figsize=(6.4, 7.2), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 2]},
                                      layout="constrained")
    elif shear:
        fig, axs = plt.subplot_mosaic([["main", "main"], ["zoom", "vol"]], figsize=(6.4, 7.6),
                                      height_ratios=[3, 2], layout="constrained")
        ax, axz, axv = axs["main"], axs["zoom"], axs["vol"]
    else:
        fig, ax = plt.subplots(figsize=(6.4, 5.0), layout="constrained")
    x, xlabel, load_scale, x_per_strain = _strain_axis(test, h, lab, thickness)
    load = (h["deviator"] if biaxial else h["axial_stress"]) * load_scale
    curves = _curves(test, h, biaxial, shear, load_scale)
    if load_scale != 1.0:  # Brazilian: forces
        scale, unit = force_unit(load)
    else:
        scale, unit = stress_unit(*(y for y, _ in curves))
    for y, style in curves:
        ax.plot(x, y / scale, **style)
    _fit_line(ax, test, fit, x, curves, scale)
    _peak_marks(ax, x, load, failure, scale, load_scale, x_per_strain)
    ax.set_ylabel(f"{STRESS_LABEL[test] if load_scale == 1.0 else 'platen force F'} [{unit}]")
    ax2 = ax.twinx()
    for mode, col in MODE_COLOURS.items():
        key = f"broken_{mode}"
        if key in h and h[key].max() > 0:
            ax2.plot(x, h[key], color=col, lw=1, ls="--", label=f"broken: {mode}")
    ax2.set_ylabel("broken bonds [-]")
    ax2.set_ylim(bottom=0.0)
    handles = [a for b in (ax, ax2) for a in b.get_legend_handles_labels()[0]]
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=7,
               frameon=False)
    ax.set_title(f"{test} test")
    _from_start(ax, x)
    if biaxial or shear:
        axv.plot(x, h["volumetric_strain"], "k-", lw=1.5)
        axv.axhline(0.0, color="0.7", lw=0.8)
        axv.set_ylabel("volumetric strain ε_v [-]\n(compression +, dilation −)")
        axv.set_xlabel(xlabel)
        _from_start(axv, x)
    else:
        ax.set_xlabel(xlabel)
    if shear:
        ax.set_xlabel(xlabel)
        _pre_peak(axz, ax, x, curves[0][0], failure, fit, scale, unit)
    _save(fig, path)
    return fig


# simple shear: the pre-peak panel spans the strains up to ZOOM × the strain at the peak
ZOOM = 3.0


def force_unit(*arrays) -> tuple[float, str]:
    """The prefix of a force axis holding ``arrays`` [N]: (scale [N], "N" or "kN"...)."""
    scale, unit = stress_unit(*arrays)
    return scale, unit[:-2] + "N"


def _strain_axis(test: str, h: dict, lab: dict | None, thickness: float):
    """(x values, x label, factor from the load column to the plotted load, x per unit
    strain)."""
    eps = h["axial_strain"]
    if test == "brazilian":
        if lab is not None and "diameter" in lab:  # F = σ_t π D t / 2, δ = ε D
            d = float(lab["diameter"])
            width = float(lab.get("width0", d))
            return (1e3 * d * eps, "platen displacement δ [mm] (shortening +)",
                    0.5 * math.pi * width * thickness, 1e3 * d)
        label = "platen displacement / diameter δ/D [-] (shortening +)"
    elif test == "simple_shear":
        label = "shear strain γ [-]"
    elif test == "tension":
        label = "axial strain ε [-] (tension +)"
    elif not test:
        label = "axial strain [-]"
    else:
        label = "axial strain ε1 [-] (compression +)"
    return eps, label, 1.0, 1.0


def _curves(test: str, h: dict, biaxial: bool, shear: bool, factor: float) -> list:
    """The load curves as (values [Pa or N], plot style); simple shear: τ first."""
    if biaxial:
        return [(h["deviator"], {"color": "k", "lw": 1.5, "label": "q = σ1 − σ3"}),
                (h["axial_stress"], {"color": "0.5", "lw": 1, "label": "σ1"}),
                (h["lateral_stress"], {"color": "0.5", "lw": 1, "ls": ":", "label": "σ3"})]
    if shear:
        return [(h["axial_stress"], {"color": "k", "lw": 1.5, "label": "τ"}),
                (h["normal_stress"], {"color": "0.5", "lw": 1, "ls": ":",
                                      "label": "σ_n (held)"})]
    label = "platen force F" if factor != 1.0 else "stress"
    return [(factor * h["axial_stress"], {"color": "k", "lw": 1.5, "label": label})]


def fit_segment(fit: dict, x_lo: float, x_hi: float, y_lo: float, y_hi: float):
    """The strains (e0, e1) over which the fitted line σ = modulus ε + intercept is drawn:
    its ``strain_range`` clipped to the data's strains [x_lo, x_hi] and to the strains where
    the line stays within the curves' stresses [y_lo, y_hi]; None when nothing is left."""
    e, b = float(fit["modulus"]), float(fit["intercept"])
    lo, hi = (float(v) for v in fit["strain_range"])
    lo, hi = max(lo, x_lo), min(hi, x_hi)
    if e != 0.0 and math.isfinite(e):
        ya, yb = sorted(((y_lo - b) / e, (y_hi - b) / e))
        lo, hi = max(lo, ya), min(hi, yb)
    return (lo, hi) if hi > lo else None


def _fit_line(ax, test: str, fit: dict | None, x, curves, scale: float) -> None:
    if fit is None or not len(x):
        return
    ys = [y for y, _ in curves]
    seg = fit_segment(fit, float(np.nanmin(x)), float(np.nanmax(x)),
                      min(float(np.nanmin(y)) for y in ys), max(float(np.nanmax(y))
                                                               for y in ys))
    if seg is None:
        return
    e = np.array(seg)
    sym = MODULUS.get(test, "E")
    ax.plot(e, (fit["modulus"] * e + fit["intercept"]) / scale, "-", color="tab:cyan",
            lw=2.5, alpha=0.8, zorder=1,
            label=f"{sym} = {si_text(fit['modulus'], 'Pa')} (fit, "
                  f"{100 * fit['window'][0]:.0f}–{100 * fit['window'][1]:.0f} % of peak)")


def _peak_marks(ax, x, load, failure, scale: float, factor: float, per: float) -> None:
    """The peak (and the failure) on the load curve; ``factor``: Pa to the plotted load,
    ``per``: the plotted x per unit strain."""
    unit = "N" if factor != 1.0 else "Pa"

    def at(strain):
        return per * strain

    if failure is not None:
        ax.plot([at(failure["strain_at_strength"])], [factor * failure["strength"] / scale],
                "v", color="tab:orange", ms=8,
                label=f"peak (strength) {si_text(factor * failure['strength'], unit)}"
                      + (f", σ_t = 2F/(πDt) = {si_text(failure['strength'], 'Pa')}"
                         if factor != 1.0 else ""))
        ax.plot([at(failure["strain"])], [factor * failure["load"] / scale], "x",
                color="tab:orange", ms=8, mew=2, label="failure (first drop)")
    elif len(load) and np.isfinite(load).any():
        k = int(np.nanargmax(load))
        ax.plot([x[k]], [load[k] / scale], "v", color="tab:orange", ms=8,
                label=f"peak {si_text(float(load[k]), unit)}")


def _from_start(ax, x) -> None:
    """The strain axis from the data's first strain to its last (no blank margin before the
    start: a test starts at zero strain, and so does its axis)."""
    finite = np.asarray(x)[np.isfinite(x)]
    if finite.size and np.ptp(finite) > 0:
        ax.set_xlim(float(finite.min()), float(finite.max()))


def _pre_peak(axz, ax, x, tau, failure, fit, scale: float, unit: str) -> None:
    """Simple shear: τ over the strains up to ZOOM × the strain at the peak (the pre-peak
    branch, a vertical line on the whole run's scale), with the modulus fit; the span is
    shaded on the main panel."""
    if failure is not None:
        gp = float(failure["strain_at_strength"])
    elif len(tau) and np.isfinite(tau).any():
        gp = float(x[int(np.nanargmax(tau))])
    else:
        gp = 0.0
    x0, x1 = float(np.nanmin(x)), float(np.nanmax(x))
    top = min(x1, x0 + ZOOM * (gp - x0)) if gp > x0 else x0 + 0.1 * (x1 - x0)
    if not top > x0:
        top = x1 if x1 > x0 else x0 + 1.0
    sel = (x >= x0) & (x <= top)
    axz.plot(x[sel], tau[sel] / scale, "k-", lw=1.5)
    if fit is not None:
        seg = fit_segment(fit, x0, top, float(np.nanmin(tau[sel])), float(np.nanmax(tau[sel])))
        if seg is not None:
            e = np.array(seg)
            axz.plot(e, (fit["modulus"] * e + fit["intercept"]) / scale, "-",
                     color="tab:cyan", lw=2.5, alpha=0.8, zorder=1)
    if failure is not None or gp > x0:
        k = int(np.nanargmax(np.where(sel, tau, -np.inf)))
        axz.plot([x[k]], [tau[k] / scale], "v", color="tab:orange", ms=8)
    axz.set_xlim(x0, top)
    axz.set_xlabel("shear strain γ [-]")
    axz.set_ylabel(f"shear stress τ [{unit}]")
    axz.set_title(f"pre-peak: γ ≤ {ZOOM:g} γ_peak", fontsize=8)
    ax.axvspan(x0, top, color="0.9", zorder=0, lw=0)


def si_text(value: float, unit: str) -> str:
    """``value`` [unit] with its SI prefix, 3 significant digits: 1.23 GPa."""
    if not math.isfinite(value):
        return f"– {unit}"
    for scale, prefix in ((1e9, "G"), (1e6, "M"), (1e3, "k"), (1.0, "")):
        if abs(value) >= scale:
            return f"{value / scale:.3g} {prefix}{unit}"
    return f"{value:.3g} {unit}"


def broken_bonds(path: Path, h: dict[str, np.ndarray], test: str = "",
                 lab: dict | None = None, thickness: float = 1.0):
    """Broken bonds (all, by mode) against the strain of ``stress_strain`` (Brazilian, with
    ``lab``: the platen displacement [mm]); legend outside the axes. Returns the figure."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6), layout="constrained")
    x, xlabel, _, _ = _strain_axis(test, h, lab, thickness)
    ax.plot(x, h["broken"], "k-", lw=1.5, label="all")
    for mode, col in MODE_COLOURS.items():
        key = f"broken_{mode}"
        if key in h and h[key].max() > 0:
            ax.plot(x, h[key], color=col, lw=1, label=mode)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("broken bonds [-]")
    ax.set_ylim(bottom=0.0)
    _from_start(ax, x)
    fig.legend(loc="outside right upper", fontsize=8, title="failure mode",
               title_fontsize=8, frameon=False)
    _save(fig, path)
    return fig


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
