"""The figures, written outputs and command line of the 3D bonded-pair envelope
(``driver3d``; in 2D ``figures``, ``outputs`` and ``cli``): the failure points over sections
of the analytic surface κ(N, |T|, |M_b|, M_t) = 0 (``plot_envelope3``, ``section3``), the
load-measure curves (``plot_curves3``), ``write_envelope3`` (CSV with units, columns.json,
figures, envelope.json; every file atomic, through the 2D helpers) and ``run_envelope3``,
``cli_envelope3`` (``bondem envelope --dimension 3``, routed there by ``cli``)."""

from __future__ import annotations

import json
import math
from pathlib import Path as _FsPath

import numpy as np

from ...io import atomic_write, json_safe, write_json
from ...validation import BondemInputError
from .. import columns
from .driver3d import CURVE_FIELDS3, EnvelopeResult3, envelope3
from .figures import _plt, _save
from .geometry3d import ALL_STRENGTHS3, CRITERIA3, STRENGTHS3, Pair3, make_model3
from .outputs import curve_rows

MODE_COLORS3 = {"tension": "tab:red", "compression": "tab:blue", "shear": "tab:green",
                "bending": "tab:purple", "twist": "tab:brown", "mixed": "tab:orange",
                "none": "0.5"}
# the sections: (x, y) among N, |T|, |M_b|, M_t (index of the load in (N, T1, T2, Mb1, Mb2,
# Mt)); the other loads are 0 on the section
PLANES3 = (("fn", "ft"), ("fn", "mb"), ("fn", "mt"), ("ft", "mb"), ("ft", "mt"), ("mb", "mt"))
_AXIS = {"fn": 0, "ft": 1, "mb": 3, "mt": 5}
_LABEL3 = {"fn": "N [N] (tension > 0)", "ft": "|T| [N]", "mb": "|M_b| [N m]",
           "mt": "M_t [N m]"}


def section3(pair: Pair3, plane: tuple[str, str], s_max: float, n: int = 721):
    """The section of κ = 0 in ``plane`` (two of "fn", "ft", "mb", "mt"; the other loads 0)
    as two arrays of physical coordinates [N, N m]; NaN beyond the normalised load ``s_max``
    (open surfaces) and where a magnitude |T|, |M_b| would be negative."""
    Fn, Fc, Ft, Mb, Mt = pair.scales
    scale = {"fn": (Fn, Fc), "ft": (Ft, Ft), "mb": (Mb, Mb), "mt": (Mt, Mt)}
    xs, ys = np.full(n, np.nan), np.full(n, np.nan)
    for k, a in enumerate(np.linspace(0.0, 2.0 * np.pi, n)):
        f = np.zeros(6)
        for key, c in zip(plane, (math.cos(a), math.sin(a)), strict=True):
            f[_AXIS[key]] = c * scale[key][0 if c >= 0 else 1]
        if any(f[_AXIS[key]] < 0 for key in plane if key in ("ft", "mb")):
            continue
        s = pair.lam_star(f)
        if s <= s_max:
            xs[k], ys[k] = s * f[_AXIS[plane[0]]], s * f[_AXIS[plane[1]]]
    return xs, ys


def _in_plane(p, plane) -> bool:
    f = np.abs(p.force_direction)
    mags = {"fn": f[0], "ft": math.hypot(f[1], f[2]), "mb": math.hypot(f[3], f[4]),
            "mt": f[5]}
    return all(v == 0.0 for k, v in mags.items() if k not in plane)


def plot_envelope3(result: EnvelopeResult3, path_png="envelope.png") -> None:
    """The measured failure points over the six sections of κ = 0 (pairs of N, |T|, |M_b|,
    M_t, the other loads 0; a path is drawn on the sections that hold it, open triangles at
    the largest load of a path that did not fail), and λ_failure/λ* - 1 of every path
    against the bound of one increment."""
    plt = _plt()
    g, pts = result.pair, result.paths
    loads = [p.reached for p in pts] + [p.failure["lam"] for p in pts if p.failed]
    s_max = 1.15 * max([1.5, *[float(v) for v in loads if math.isfinite(v)]])
    fig, axs = plt.subplots(2, 4, figsize=(18, 8.5), layout="constrained")
    for ax, plane in zip(axs.flat, PLANES3, strict=False):
        x, y = section3(g, plane, s_max)
        if np.isfinite(x).any():
            ax.plot(x, y, "k-", lw=1.2, label="κ = 0")
        else:
            ax.text(0.5, 0.5, "no failure in this plane", transform=ax.transAxes,
                    ha="center", color="0.4")
        for p in pts:
            if not _in_plane(p, plane):
                continue
            if p.failed:
                ax.plot(p.failure[plane[0]], p.failure[plane[1]], "o",
                        color=MODE_COLORS3.get(p.mode, "k"), ms=6)
            else:
                ax.plot(p.largest[plane[0]], p.largest[plane[1]], "^", mfc="none",
                        color="0.4", ms=7)
        ax.axhline(0, color="0.8", lw=0.5, zorder=0)
        ax.axvline(0, color="0.8", lw=0.5, zorder=0)
        ax.set_xlabel(_LABEL3[plane[0]])
        ax.set_ylabel(_LABEL3[plane[1]])
        others = [k for k in ("fn", "ft", "mb", "mt") if k not in plane]
        ax.set_title(f"section {', '.join(_LABEL3[k].split(' ')[0] for k in others)} = 0",
                     fontsize=9)
    ax = axs.flat[6]
    fl = [p for p in pts if p.failed]
    ax.bar(range(len(fl)), [p.rel_error for p in fl],
           color=[MODE_COLORS3.get(p.mode, "k") for p in fl])
    ax.axhline(1.0 / result.steps, color="k", ls="--", lw=0.8, label="one increment")
    ax.set_xticks(range(len(fl)), [p.name for p in fl], rotation=90, fontsize=7)
    ax.set_ylabel("λ_failure / λ* - 1")
    ax.set_title("measured failure against the analytic λ*", fontsize=9)
    ax.legend(fontsize=7, frameon=False)
    ax = axs.flat[7]
    ax.axis("off")
    for k, (mode, color) in enumerate(MODE_COLORS3.items()):
        ax.plot([0.1], [0.9 - 0.1 * k], "o", color=color)
        ax.text(0.18, 0.9 - 0.1 * k, mode, va="center", fontsize=9)
    ax.plot([0.1], [0.2], "^", mfc="none", color="0.4")
    ax.text(0.18, 0.2, "no failure up to the load shown", va="center", fontsize=9)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    fig.suptitle(f"bonded spheres: {result.criterion!r}, {len(fl)}/{len(pts)} paths failed",
                 fontsize=10)
    _save(fig, path_png)


def plot_curves3(result: EnvelopeResult3, path_png="curves.png") -> None:
    """Load-measure curves of every path: N(δn), |T|(|δt|), |M_b|(|φ_b|), M_t(φ_t) and κ
    against λ/λ* (failure points marked x)."""
    plt = _plt()
    fig, axs = plt.subplots(2, 3, figsize=(15, 8.5), layout="constrained")
    cmap = plt.get_cmap("tab20")

    def norm(c, a, b):
        return np.hypot(c[a], c[b])

    panels = ((lambda c: c["dn"], lambda c: c["fn"], "δn [m]", "N [N]", (0,)),
              (lambda c: norm(c, "dt1", "dt2"), lambda c: norm(c, "ft1", "ft2"), "|δt| [m]",
               "|T| [N]", (1, 2)),
              (lambda c: norm(c, "phib1", "phib2"), lambda c: norm(c, "mb1", "mb2"),
               "|φ_b| [rad]", "|M_b| [N m]", (3, 4)),
              (lambda c: c["phit"], lambda c: c["mt"], "φ_t [rad]", "M_t [N m]", (5,)))
    for ax, (fx, fy, lx, ly, dofs) in zip(axs.flat, panels, strict=False):
        for n, p in enumerate(result.paths):
            if not any(p.direction[k] != 0.0 for k in dofs):
                continue
            c = p.curves
            ax.plot(fx(c), fy(c), "-", color=cmap(n % 20), lw=1.0, label=p.name)
            if p.failed:
                ax.plot(fx(c)[-1], fy(c)[-1], "x", color=cmap(n % 20), ms=7)
        ax.set_xlabel(lx)
        ax.set_ylabel(ly)
        ax.axhline(0, color="0.8", lw=0.5, zorder=0)
    ax = axs.flat[4]
    for n, p in enumerate(result.paths):
        scale = p.lam_star if math.isfinite(p.lam_star) else 1.0
        ax.plot(p.curves["lam"] / scale, p.curves["kappa"], "-", color=cmap(n % 20), lw=1.0,
                label=p.name)
    ax.axhline(0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("λ / λ* (λ where the path does not fail)")
    ax.set_ylabel("κ")
    ax.set_xlim(0.0, 1.1)
    ax.set_ylim(-1.1, 0.3)
    axs.flat[5].axis("off")
    handles, labels = ax.get_legend_handles_labels()
    axs.flat[5].legend(handles, labels, loc="center", ncol=2, fontsize=7, title="path",
                       title_fontsize=7, frameon=False)
    fig.suptitle(f"bonded spheres: load-measure curves, {result.criterion!r}", fontsize=10)
    _save(fig, path_png)


# ---------------------------------------------------------------------- outputs
def _col(name, unit, type_, description, sign=None, file=None) -> columns.Column:
    return columns.Column(name, unit, type_, description, sign, file)


_MEAS = {"dn": ("m", "normal displacement dn = d - d0"),
         "dt1": ("m", "shear displacement along e1"), "dt2": ("m", "... along e2"),
         "phib1": ("rad", "bending rotation about e1"), "phib2": ("rad", "... about e2"),
         "phit": ("rad", "twist phi.u")}
_LOADS = {"fn": ("N", "normal load N (tension > 0)"), "ft1": ("N", "shear load along e1"),
          "ft2": ("N", "shear load along e2"), "mb1": ("N m", "bending moment about e1"),
          "mb2": ("N m", "bending moment about e2"), "mt": ("N m", "twisting moment")}
ENVELOPE3 = {c.name: c for c in [
    _col("path", "1", "string", "path name"),
    *[_col(f"dir_{k}", "1", "number", f"{k} component of the path's unit-load direction")
      for k in (*_MEAS, *_LOADS)],
    _col("failed", "1", "integer", "1 if the bond failed on this path, else 0"),
    _col("intact", "1", "integer", "1 while the bond is intact, else 0"),
    _col("mode", "1", "string", "failure mode (none: intact)"),
    _col("step", "1", "integer", "step (of the failure in envelope.csv)"),
    _col("lam", "1", "number", "load factor lambda (load / reference strengths)"),
    *[_col(k, u, "number", d) for k, (u, d) in (_MEAS | _LOADS).items()],
    _col("ft", "N", "number", "|T| at failure (break log)"),
    _col("mb", "N m", "number", "|M_b| at failure (break log)"),
    _col("kappa", "1", "number", "criterion value kappa (>= 0: failure)"),
    *[_col(f"kappa_{k}", "1", "number", f"{w} term of kappa", file=f"kappa_{w}")
      for k, w in (("n", "normal"), ("t", "shear"), ("b", "bending"), ("tw", "twist"))],
    *[_col(f"pred_{k}", u, "number", f"analytic failure {k} along the measured loads")
      for k, u in (("fn", "N"), ("ft", "N"), ("mb", "N m"), ("mt", "N m"))],
    _col("rel_error", "1", "number", "measured / analytic load factor - 1"),
    _col("path_lam", "1", "number", "analytic failure lambda* of the path"),
    _col("path_rel_error", "1", "number", "lambda at failure / lambda* - 1"),
    _col("path_deviation", "1", "number", "largest normalised deviation of the measures "
         "from the path, over lambda"),
    _col("reached_load", "1", "number", "normalised load reached"),
    _col("stop", "1", "string", "why the drive stopped"),
    _col("status", "1", "string", "what happened on the path")]}


def _csv(rows: list[dict]) -> tuple[list[columns.Column], bytes]:
    cols = [ENVELOPE3[k] for k in rows[0]]
    return cols, columns.csv_bytes(cols, ([r[k] for k in rows[0]] for r in rows))


def write_envelope3(out_dir, model, *, meta: dict | None = None, **kwargs) -> dict:
    """Run ``envelope3(model, **kwargs)`` and write into ``out_dir``: envelope.csv (one row per
    path), curves.csv (every record), both with units in their headers and described in
    columns.json, envelope.png, curves.png (PDF beside each) and envelope.json (the returned
    summary, plus ``meta``). All files are written atomically."""
    out = _FsPath(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = envelope3(model, **kwargs)
    table = res.table()
    tcols, data = _csv(table)
    atomic_write(out / "envelope.csv", data)
    rows = curve_rows(res.paths, CURVE_FIELDS3)
    ccols, data = _csv(rows)
    atomic_write(out / "curves.csv", data)
    write_json(out / "columns.json", columns.package(
        [columns.resource("envelope", tcols), columns.resource("curves", ccols)],
        conventions="3D bonded pair: bond-local frame (n = -u, e1, e2), loads of sim.bonds"))
    plot_envelope3(res, out / "envelope.png")
    plot_curves3(res, out / "curves.png")
    summary = res.summary()
    summary["files"] = ["envelope.csv", "curves.csv", "columns.json", "envelope.png",
                        "envelope.pdf", "curves.png", "curves.pdf", "envelope.json"]
    summary["out_dir"] = str(out)
    summary.update(json_safe(meta or {}))
    atomic_write(out / "envelope.json", json.dumps(summary, indent=2, allow_nan=False).encode())
    return summary


# ---------------------------------------------------------------------- command line
RUN_KEYS3 = ("criterion", "fn_c", "fc_c", "ft_c", "m_c", "mt_c", "sigma_c", "cohesion",
             "friction_angle", "moment_factor", "radius_ratio", "kn", "kt", "kr", "ktw",
             "damping_ratio", "radius", "radius2", "density", "steps", "max_load", "out")


def run_envelope3(criterion: str = "paraboloid", kn: float | None = None,
                  kt: float | None = None, kr: float | None = None, ktw: float | None = None,
                  radius: float = 1e-3, radius2: float | None = None, density: float = 2500.0,
                  steps: int = 1000, max_load: float = 10.0, out="results/envelope3",
                  meta: dict | None = None, **strengths) -> dict:
    """``bondem envelope --dimension 3`` with plain arguments: the model
    (``geometry3d.make_model3``, strict about strengths), the default paths on radii
    (radius, radius2 or radius) [m], the outputs into ``out``; returns the summary."""
    model = make_model3(criterion, kn, kt, kr, ktw, radius, **strengths)
    r2 = radius if radius2 is None else radius2
    return write_envelope3(out, model, radius=(radius, r2), density=density, steps=steps,
                           max_load=max_load, meta=meta)


def cli_envelope3(args=None, /, verbose: bool = True, **options) -> dict:
    """``bondem envelope --dimension 3``: ``args`` from the parser of ``cli.add_arguments``
    and/or keyword ``options`` of ``run_envelope3`` (keywords win). Strengths the criterion
    lacks are ignored (listed under "ignored_options"), as is ``damping_ratio`` (no particle
    moves: the dashpots carry nothing). Prints one line per path unless ``verbose`` is
    False; returns the summary (as envelope.json)."""
    opts = {k: v for k, v in vars(args).items() if k in RUN_KEYS3} if args is not None else {}
    unknown = sorted(set(options) - set(RUN_KEYS3) - {"dimension"})
    if unknown:
        raise TypeError(f"cli_envelope3: unknown option(s) {unknown}; allowed: {RUN_KEYS3}")
    opts.update({k: v for k, v in options.items() if k != "dimension"})
    crit = opts.get("criterion", "paraboloid")
    if crit not in CRITERIA3:
        raise BondemInputError(f"criterion={crit!r}: allowed {sorted(CRITERIA3)}")
    ignored = sorted(k for k in ALL_STRENGTHS3
                     if opts.get(k) is not None and k not in STRENGTHS3[crit])
    if opts.pop("damping_ratio", 0.0):
        ignored.append("damping_ratio")
    for k in ignored:
        opts.pop(k, None)
    strengths = {k: opts.pop(k) for k in ALL_STRENGTHS3 if opts.get(k) is not None}
    for k in ALL_STRENGTHS3:
        opts.pop(k, None)
    s = run_envelope3(**opts, **strengths, meta={"ignored_options": ignored})
    if verbose:
        for p in s["paths"]:
            err = p["path_rel_error"]
            tail = f"  (rel. error {err:.2e})" if err is not None else ""
            print(f"{p['name']:>14}: {p['status']}{tail}")
        if ignored:
            print(f"ignored (not read by the 3D {crit} envelope): {', '.join(ignored)}")
        print(f"results written to {s['out_dir']}/ ({', '.join(s['files'])})")
    return s

