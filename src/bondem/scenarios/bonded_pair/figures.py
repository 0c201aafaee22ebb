"""The figures of the bonded-pair envelope (``bonded_pair``): the measured failure points over
the analytic surface κ = 0 (``plot_envelope``, its sections ``section``) and the
force-displacement curves of every path (``plot_curves``)."""

from __future__ import annotations

import math

import numpy as np

from ...bonds.criteria import Criterion
from ...io import write_png
from .geometry import normalised_load, ray_failure
from .results import EnvelopeResult

MODE_COLORS = {"tension": "tab:red", "compression": "tab:blue", "shear": "tab:green",
               "moment": "tab:purple", "mixed": "tab:orange", "none": "0.5"}


# ---------------------------------------------------------------------- figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path_png) -> None:
    write_png(path_png, fig, bbox_inches="tight")  # >= 200 dpi, and a PDF beside it


def _surface_points(criterion, scales, e0, e1, e2):
    """Points s (e0, e1, e2) of κ = 0 for unit vectors (e0, e1, e2) of the normalised force
    space, in physical units (f_n, f_t, M)."""
    Fn, Fc, Ft, Mr = scales
    fn = e0 * np.where(e0 >= 0, Fn, Fc)
    ft, m = e1 * Ft, e2 * Mr
    s = ray_failure(criterion, fn, ft, m)
    with np.errstate(invalid="ignore"):  # inf x 0 off the axes of an open surface
        return s, s * fn, s * ft, s * m


def section(criterion: Criterion, scales, plane: str, s_max: float, n: int = 721):
    """The section of κ = 0 in ``plane`` ("fn-ft" at M = 0, "fn-M" at f_t = 0, "ft-M" at
    f_n = 0) as two arrays of physical coordinates, NaN where the surface lies beyond the
    normalised load ``s_max`` (open surfaces)."""
    a = np.linspace(0.0, 2.0 * np.pi, n)
    c, s_ = np.cos(a), np.sin(a)
    z = np.zeros_like(a)
    e = {"fn-ft": (c, s_, z), "fn-M": (c, z, s_), "ft-M": (z, c, s_)}[plane]
    s, fn, ft, m = _surface_points(criterion, scales, *e)
    out = {"fn": fn, "ft": ft, "M": m}
    x, y = (out[k].copy() for k in plane.split("-"))
    far = ~(s <= s_max)
    x[far] = np.nan
    y[far] = np.nan
    return x, y


_PLANES = (("fn-ft", 2, "M = 0"), ("fn-M", 1, "f_t = 0"), ("ft-M", 0, "f_n = 0"))
_LABEL = {"fn": "f_n [N] (tension > 0)", "ft": "f_t [N]", "M": "M [N m]"}


def plot_envelope(result: EnvelopeResult, criterion: Criterion | None = None,
                  path_png="envelope.png") -> None:
    """Measured failure points over the analytic surface κ = 0 (the picture of Fig. 5): the
    sections (f_n, f_t) at M = 0, (f_n, M) at f_t = 0, (f_t, M) at f_n = 0, and a 3D panel
    (wireframe of the surface, all points). Paths that did not fail are drawn as open
    triangles at the largest load they carried."""
    plt = _plt()
    crit = criterion or result.criterion
    sc = result.scales
    pts = [p for p in result.paths]
    loads = [p.reached for p in pts] + [normalised_load(sc, p.failure["fn"], p.failure["ft"],
                                                        p.failure["M"]) for p in pts if p.failed]
    s_max = 1.15 * max([1.5, *[float(v) for v in loads if math.isfinite(v)]])
    fig = plt.figure(figsize=(12, 10))
    for k, (plane, zero, title) in enumerate(_PLANES):
        ax = fig.add_subplot(2, 2, k + 1)
        x, y = section(crit, sc, plane, s_max)
        if np.isfinite(x).any():
            ax.plot(x, y, "k-", lw=1.2, label="κ = 0")
        else:
            ax.text(0.5, 0.5, "no failure in this plane", transform=ax.transAxes,
                    ha="center", color="0.4")
        kx, ky = plane.split("-")
        for p in pts:
            if p.force_direction[zero] != 0.0:
                continue
            if p.failed:
                ax.plot(p.failure[kx], p.failure[ky], "o", color=MODE_COLORS.get(p.mode, "k"),
                        ms=6)
            else:
                ax.plot(p.largest[kx], p.largest[ky], "^", mfc="none", color="0.4", ms=7)
        ax.axhline(0, color="0.8", lw=0.5, zorder=0)
        ax.axvline(0, color="0.8", lw=0.5, zorder=0)
        ax.set_xlabel(_LABEL[kx])
        ax.set_ylabel(_LABEL[ky])
        ax.set_title(f"section {title}")
    ax = fig.add_subplot(2, 2, 4, projection="3d")
    # the surface up to the failure points only (an open surface would dwarf them)
    s_max = 1.15 * max([1.5, *[float(v) for v in loads[len(pts):] if math.isfinite(v)]])
    el = np.linspace(0.0, np.pi, 181)
    for az in np.radians(np.arange(0, 360, 20)):
        s, fn, ft, m = _surface_points(crit, sc, np.cos(el), np.sin(el) * np.cos(az),
                                       np.sin(el) * np.sin(az))
        far = ~(s <= s_max)
        ax.plot(np.where(far, np.nan, fn), np.where(far, np.nan, ft), np.where(far, np.nan, m),
                color="0.6", lw=0.5)
    az = np.linspace(0.0, 2 * np.pi, 181)
    for e in np.radians(np.arange(15, 180, 15)):
        s, fn, ft, m = _surface_points(crit, sc, np.full_like(az, np.cos(e)),
                                       np.sin(e) * np.cos(az), np.sin(e) * np.sin(az))
        far = ~(s <= s_max)
        ax.plot(np.where(far, np.nan, fn), np.where(far, np.nan, ft), np.where(far, np.nan, m),
                color="0.6", lw=0.5)
    for mode in MODE_COLORS:
        sel = [p for p in pts if p.failed and p.mode == mode]
        if sel:
            ax.scatter([p.failure["fn"] for p in sel], [p.failure["ft"] for p in sel],
                       [p.failure["M"] for p in sel], color=MODE_COLORS[mode], s=25,
                       depthshade=False, label=mode)
    ax.scatter([0.0], [0.0], [0.0], marker="+", color="k", s=40)  # the unloaded bond
    ax.set_xlabel("f_n [N]")
    ax.set_ylabel("f_t [N]")
    ax.set_zlabel("M [N m]")
    ax.set_title("κ = 0 and the measured failure points")
    if any(p.failed for p in pts):
        ax.legend(loc="upper left", bbox_to_anchor=(1.05, 1.0), fontsize=8,
                  title="failure mode", title_fontsize=8, frameon=False)
    fig.suptitle(f"bonded pair: {crit!r}, {sum(p.failed for p in pts)}/{len(pts)} paths "
                 f"failed (open triangles: no failure up to the load shown)", fontsize=10)
    _save(fig, path_png)


def plot_curves(result: EnvelopeResult, path_png="curves.png") -> None:
    """Force-displacement curves of every path: f_n(δn), f_t(δt), M(θ), and κ against the
    normalised load λ (failure points marked x)."""
    plt = _plt()
    fig, axs = plt.subplots(2, 2, figsize=(12, 9))
    panels = (("dn", "fn", "δn [m]", "f_n [N] (tension > 0)"), ("dt", "ft", "δt [m]", "f_t [N]"),
              ("theta", "M", "θ [rad]", "M [N m]"), ("lam", "kappa", "λ (load / strengths)",
                                                     "κ"))
    cmap = plt.get_cmap("tab20")
    for k, (ax, (kx, ky, lx, ly)) in enumerate(zip(axs.flat, panels, strict=True)):
        for n, p in enumerate(result.paths):
            if k < 3 and p.direction[k] == 0.0:
                continue  # the path does not load this DOF
            c = p.curves
            ax.plot(c[kx], c[ky], "-", color=cmap(n % 20), lw=1.0, label=p.name)
            if p.failed:
                ax.plot(c[kx][-1], c[ky][-1], "x", color=cmap(n % 20), ms=7)
        ax.set_xlabel(lx)
        ax.set_ylabel(ly)
        ax.axhline(0, color="0.8", lw=0.5, zorder=0)
    axs[1, 1].axhline(0, color="k", lw=0.8, ls="--")
    kmin = min(float(np.min(p.curves["kappa"])) for p in result.paths)
    axs[1, 1].set_ylim(max(kmin, -3.0) - 0.1, 0.3)
    # the legend of the paths beside the panels, never over a curve
    handles, labels = axs[0, 0].get_legend_handles_labels()
    seen = dict(zip(labels, handles, strict=True))
    for a in axs.flat[1:]:
        for hd, lb in zip(*a.get_legend_handles_labels(), strict=True):
            seen.setdefault(lb, hd)
    fig.legend(list(seen.values()), list(seen), loc="center left", bbox_to_anchor=(1.0, 0.5),
               fontsize=7, title="path", title_fontsize=7, frameon=False)
    fig.suptitle(f"bonded pair: force-displacement curves, {result.criterion!r}", fontsize=10)
    _save(fig, path_png)

