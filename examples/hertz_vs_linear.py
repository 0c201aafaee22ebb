"""Example: Hertz vs linear contacts on the global behaviour of a bonded sample (issue 20).

The seed asks to check what the linear simplification (eq. 3) of the Hertz contact (eq. 2)
changes on the scale of the material. The same packing (compacted once, with Hertz, to
200 kPa in a periodic cell: about 360 disks) is bonded with the same bonds, its non-bonded
contacts either Hertz (E, ν of the grains) or linear with k_n matched to Hertz (secant at
the packing's mean overlap: ``contact.match_hertz``, ``bondem.scenarios.contact_match``),
then loaded in the periodic biaxial test at four confining stresses σ3, bonded and
unbonded (every bond given thresholds of 1 µN: all break at the first steps and hand their
pairs over to the contact law, so the sample is the same packing without cohesion). The 16
runs are the cases of the campaign ``examples/campaigns/hertz_vs_linear.toml``, run by
``bondem sweep`` on a local Dask cluster (one numba thread per worker; the packing is one
Dask task that the 16 cases wait for), then read from their case folders; the cases of a
finished campaign in OUT_DIR are reused.

It writes one figure: (a) the two force–overlap laws with the packing's overlaps, (b) the
modulus E(σ3) with the exponent n of E ∝ σ3^n (effective-medium theory: 1/3 for an
unbonded Hertz packing, 0 for linear contacts), (c) the peak deviator, (d) the broken
bonds by mode at the peak, (e, f) the crack patterns at σ3 = 100 kPa, (g) the wall time of
each loading (its steps at the steady rate run.log reports: compilation left out), (h)
stress–strain curves at 100 kPa; and prints a markdown table.
E is the summary's ``young_modulus_Pa`` (the loading branch's slope between 10 % and
50 % of the peak σ1), the peak the largest deviator q = σ1 − σ3.

Run: python examples/hertz_vs_linear.py [OUT_DIR] [FIGURE] [--workers N]
(4 min 15 s on 2 cores other jobs were using; defaults results/hertz_vs_linear,
docs/img/hertz_vs_linear.png and one worker per available CPU)
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from matplotlib.ticker import NullFormatter, ScalarFormatter  # noqa: E402

from bondem.campaign import cluster, run, spec  # noqa: E402
from bondem.io import write_png  # noqa: E402
from bondem.scenarios import contact_match, preparation, schema  # noqa: E402

HERE = Path(__file__).resolve().parent
# the 16 cases: Hertz / matched linear x bonded / unbonded (bond thresholds of 1 µN, 1 nN m:
# every bond breaks at once) x the confining stresses σ3, one packing
CAMPAIGN = HERE / "campaigns" / "hertz_vs_linear.toml"
CRACKS_AT = 1e5  # σ3 [Pa] of the crack-pattern panels
MODES = ("tension", "compression", "shear", "moment", "mixed")
COLOURS = {"tension": "tab:red", "compression": "k", "shear": "tab:blue",
           "moment": "tab:green", "mixed": "tab:purple"}
STYLE = {("hertz", True): ("tab:orange", "-", "o"), ("linear", True): ("tab:blue", "-", "s"),
         ("hertz", False): ("tab:orange", "--", "^"), ("linear", False): ("tab:blue", "--", "v")}
ACCEPT = 0.05  # the linear law is "acceptable" where E and the peak are within 5 %


def run_all(out: Path, workers: int | None = None) -> tuple[dict, tuple, str]:
    """Every case of the campaign (both laws, bonded and not, each σ3), run by ``bondem
    sweep`` into ``out`` (finished cases reused) and read from its case folders: the
    results by (law, bonded, σ3), the confining stresses and the key of the one packing."""
    camp = spec.load(CAMPAIGN)
    keys = {preparation.packing_key(schema.validate(c.scenario, f"case {c.index}"))
            for c in camp.cases}
    if len(keys) != 1:
        raise SystemExit(f"{CAMPAIGN}: {len(keys)} packings; the study needs one for all")
    done = run.sweep(camp, out, cluster.Options(workers=workers, dashboard=None),
                     progress=False)
    if not done.complete:
        raise SystemExit(f"{out}: not every case finished ({done.counts}); see "
                         f"{out / 'results.csv'}")
    res = {}
    for c in camp.cases:
        law, p = c.value("contact.law"), float(c.value("loading.confining_stress"))
        bonded = c.value("bond.criterion") != "thresholds"
        folder = out / c.folder
        s = json.loads((folder / "summary.json").read_text())
        log = [json.loads(x) for x in (folder / "run.log").read_text().splitlines()]
        fin = next(e for e in log if e["event"] == "finished")
        rows = list(csv.DictReader((folder / "history.csv").open()))
        peak = max(rows, key=lambda r: float(r["deviator_Pa"]))
        res[(law, bonded, p)] = {
            "E": s["young_modulus_Pa"], "q": s["peak_deviator_Pa"],
            "broken_at_peak": {m: int(float(peak[f"broken_{m}"])) for m in MODES},
            # the loading's steps at its steady rate: without the first chunk, which
            # compiles the kernels or loads them from numba's cache
            "n_bonds": s["n_bonds"], "loading_s": s["n_particles"]
            * fin["loading_steps"] / fin["particle_steps_per_s"],
            "steps": fin["loading_steps"],
            "us_per_disk_step": 1e6 / fin["particle_steps_per_s"],
            "curve": ([float(r["axial_strain"]) for r in rows],
                      [float(r["deviator_Pa"]) for r in rows]),
            "match": s.get("contact_match"), "folder": folder}
        print(f"{law:6s} {'bonded' if bonded else 'unbonded':8s} σ3={p:8.0f} Pa: "
              f"E={s['young_modulus_Pa']:.4g} Pa, q_peak={s['peak_deviator_Pa']:.4g} "
              f"Pa, loading {res[(law, bonded, p)]['loading_s']:.1f} s ({c.folder})",
              flush=True)
    return res, tuple(sorted({p for _, _, p in res})), keys.pop()


def exponent(res, law, bonded, pressures) -> float:
    """n of E ∝ σ3^n, least squares in log–log over the confining stresses."""
    e = [res[(law, bonded, p)]["E"] for p in pressures]
    return float(np.polyfit(np.log(pressures), np.log(e), 1)[0])


def table(res, pressures) -> str:
    m = res[("linear", True, pressures[0])]["match"]
    lines = [f"Linear k_n = {m['kn_N_per_m']:.3g} N/m, k_t = {m['kt_N_per_m']:.3g} N/m: "
             f"Hertz (E = {m['young_Pa']:.3g} Pa, ν = {m['poisson']}) secant at the mean "
             f"overlap δ̄ = {m['mean_overlap_m']:.3g} m = {m['mean_overlap_ratio']:.2%} of "
             f"R̄* ({m['n_contacts']} contacts of the packing compacted to 200 kPa).", "",
             "| σ3 [kPa] | sample | E Hertz [MPa] | E linear [MPa] | ΔE | q_peak Hertz [kPa] "
             "| q_peak linear [kPa] | Δq | broken at peak H / L (shear %) "
             "| loading wall time H / L [s] | within 5 % |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for bonded in (True, False):
        for p in pressures:
            h, li = res[("hertz", bonded, p)], res[("linear", bonded, p)]
            de, dq = li["E"] / h["E"] - 1.0, li["q"] / h["q"] - 1.0
            if bonded:
                bh, bl = (sum(r["broken_at_peak"].values()) for r in (h, li))
                sh = [r["broken_at_peak"]["shear"] / max(n, 1) for r, n in ((h, bh), (li, bl))]
                broken = f"{bh} / {bl} ({sh[0]:.0%} / {sh[1]:.0%})"
            else:
                broken = "— (no bonds)"
            ok = "yes" if abs(de) <= ACCEPT and abs(dq) <= ACCEPT else "no"
            lines.append(f"| {p / 1e3:.0f} | {'bonded' if bonded else 'unbonded'} "
                         f"| {h['E'] / 1e6:.1f} | {li['E'] / 1e6:.1f} | {de:+.1%} "
                         f"| {h['q'] / 1e3:.0f} | {li['q'] / 1e3:.0f} | {dq:+.1%} | {broken} "
                         f"| {h['loading_s']:.1f} / {li['loading_s']:.1f} | {ok} |")
    lines.append("")
    lines.append("Exponent n of E ∝ σ3^n: " + ", ".join(
        f"{law} {'bonded' if b else 'unbonded'} {exponent(res, law, b, pressures):.3f}"
        for b in (True, False) for law in ("hertz", "linear")) + ".")
    cost = {law: np.mean([res[(law, b, p)]["us_per_disk_step"] for b in (True, False)
                          for p in pressures]) for law in ("hertz", "linear")}
    steps = {law: np.mean([res[(law, b, p)]["steps"] / res[(law, b, p)]["curve"][0][-1]
                           for b in (True, False) for p in pressures if
                           res[(law, b, p)]["curve"][0][-1] > 0]) for law in ("hertz", "linear")}
    lines.append(f"Cost per disk-step: Hertz {cost['hertz']:.3f} µs, linear "
                 f"{cost['linear']:.3f} µs; steps per unit strain: Hertz "
                 f"{steps['hertz']:.3g}, linear {steps['linear']:.3g} (the Hertz time step "
                 "is set by its stiffness at 5 % overlap).")
    return "\n".join(lines)


def _cracks(ax, run, title):
    folder = run["folder"]
    a = np.loadtxt(folder / "packing.csv", delimiter=",", skiprows=1)
    ax.add_collection(PatchCollection([Circle((x, y), r) for x, y, r in a], fc="0.92",
                                      ec="0.7", lw=0.3))
    rows = list(csv.DictReader((folder / "breaks.csv").open()))
    for mode in MODES:
        pts = [(float(r["x_m"]), float(r["y_m"])) for r in rows if r["mode"] == mode]
        if pts:
            ax.plot(*np.array(pts).T, ".", ms=4, color=COLOURS[mode], label=mode)
    ax.set_aspect("equal")
    ax.set_xlim(a[:, 0].min() - 1e-3, a[:, 0].max() + 1e-3)
    ax.set_ylim(a[:, 1].min() - 1e-3, a[:, 1].max() + 1e-3)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)


def figure(res, pressures, path: Path, packing) -> None:
    fig, axs = plt.subplots(2, 4, figsize=(18, 8.5))
    (a, b, c, d), (e, f, g, h) = axs
    m = res[("linear", True, pressures[0])]["match"]
    # (a) the two laws, and the packing's overlaps
    ov, rs = contact_match.packing_contacts(packing)
    d_bar, r_bar = m["mean_overlap_m"], m["mean_r_eff_m"]
    dd = np.linspace(0.0, 3.0 * d_bar, 200)
    e_star = contact_match.effective_moduli(m["young_Pa"], m["poisson"])[0]
    a.plot(dd * 1e6, 4 / 3 * e_star * np.sqrt(r_bar) * dd**1.5, color="tab:orange",
           label="Hertz 4/3 E* √R̄* δ^3/2 (eq. 2)")
    a.plot(dd * 1e6, m["kn_N_per_m"] * dd, color="tab:blue", label="linear k_n δ (eq. 3)")
    a.axvline(d_bar * 1e6, color="0.5", ls=":", label=f"mean overlap δ̄ = {d_bar:.2e} m")
    a2 = a.twinx()
    a2.hist(ov * 1e6, bins=30, range=(0, 3 * d_bar * 1e6), color="0.8", alpha=0.6)
    a2.set_ylabel("contacts of the packing")
    a.set_zorder(a2.get_zorder() + 1)
    a.patch.set_visible(False)
    a.set_xlabel("overlap δ [µm]")
    a.set_ylabel("normal force [N]")
    a.set_title("(a) force–overlap: k_n matched (secant) at δ̄", fontsize=9)
    a.legend(fontsize=7, loc="upper left")
    # (b) modulus, (c) peak deviator
    for (law, bonded), (col, ls, mk) in STYLE.items():
        lab = f"{law} {'bonded' if bonded else 'unbonded'}"
        es = [res[(law, bonded, p)]["E"] / 1e6 for p in pressures]
        n = exponent(res, law, bonded, pressures)
        b.loglog(np.array(pressures) / 1e3, es, ls=ls, marker=mk, color=col,
                 label=f"{lab}: n = {n:.2f}")
        c.plot(np.array(pressures) / 1e3, [res[(law, bonded, p)]["q"] / 1e3 for p in pressures],
               ls=ls, marker=mk, color=col, label=lab)
    ref = res[("hertz", False, pressures[0])]["E"] / 1e6
    b.loglog(np.array(pressures) / 1e3, ref * (np.array(pressures) / pressures[0]) ** (1 / 3),
             color="0.6", lw=0.8, label="σ3^(1/3) (effective medium)")
    for axis in (b.xaxis, b.yaxis):
        axis.set_major_formatter(ScalarFormatter())
        axis.set_minor_formatter(NullFormatter())
    b.set_xticks(np.array(pressures) / 1e3)
    lo, hi = b.get_ylim()
    b.set_yticks([t for t in (50, 60, 70, 80, 90, 100, 120, 140, 160, 200) if lo <= t <= hi])
    b.set_xlabel("σ3 [kPa]")
    b.set_ylabel("E [MPa]")
    b.set_title("(b) modulus E ∝ σ3^n", fontsize=9)
    b.legend(fontsize=7)
    c.set_xlabel("σ3 [kPa]")
    c.set_ylabel("peak q = σ1 − σ3 [kPa]")
    c.set_title("(c) peak strength", fontsize=9)
    c.legend(fontsize=7)
    # (d) broken bonds at the peak, by mode (bonded runs): Hertz left, linear right
    width = 0.38
    for k, p in enumerate(pressures):
        for shift, law, hatch in ((-0.2, "hertz", ""), (0.2, "linear", "//")):
            bottom = 0
            for mode in MODES:
                v = res[(law, True, p)]["broken_at_peak"][mode]
                d.bar(k + shift, v, width, bottom=bottom, color=COLOURS[mode], hatch=hatch,
                      edgecolor="w", label=mode if (k, law) == (0, "hertz") else None)
                bottom += v
    d.set_xticks(range(len(pressures)), [f"{p / 1e3:.0f}\nH | L" for p in pressures])
    d.set_xlabel("σ3 [kPa]")
    d.set_ylabel(f"bonds broken at the peak (of {res[('hertz', True, pressures[0])]['n_bonds']})")
    d.set_title("(d) broken bonds by mode (bonded; hatched: linear)", fontsize=9)
    d.legend(fontsize=7)
    # (e, f) crack patterns
    at = CRACKS_AT if CRACKS_AT in pressures else pressures[0]
    for ax, law in ((e, "hertz"), (f, "linear")):
        _cracks(ax, res[(law, True, at)], f"({'e' if law == 'hertz' else 'f'}) {law}, bonded, "
                f"σ3 = {at / 1e3:.0f} kPa: bonds broken (by the end)")
    e.legend(fontsize=7, loc="lower left", markerscale=2)
    # (g) wall time of each loading
    labels, k = [], 0
    for bonded in (True, False):
        for p in pressures:
            for shift, law in ((-0.2, "hertz"), (0.2, "linear")):
                g.bar(k + shift, res[(law, bonded, p)]["loading_s"], 0.38,
                      color=STYLE[(law, bonded)][0], hatch="" if bonded else "..",
                      label=f"{law} {'bonded' if bonded else 'unbonded'}" if p == pressures[0]
                      else None)
            labels.append(f"{p / 1e3:.0f}")
            k += 1
    g.set_xticks(range(k), labels)
    g.set_xlabel("σ3 [kPa] (bonded, then unbonded)")
    g.set_ylabel("wall time of the loading [s]")
    g.set_title("(g) wall time (one thread)", fontsize=9)
    g.set_ylim(0.0, 1.3 * g.get_ylim()[1])
    g.legend(fontsize=7, ncol=2, loc="upper center")
    # (h) stress-strain at CRACKS_AT
    for (law, bonded), (col, ls, _) in STYLE.items():
        eps, q = res[(law, bonded, at)]["curve"]
        h.plot(np.array(eps) * 100, np.array(q) / 1e3, ls=ls, color=col,
               label=f"{law} {'bonded' if bonded else 'unbonded'}")
    h.set_xlabel("axial strain ε1 [%]")
    h.set_ylabel("q [kPa]")
    h.set_title(f"(h) deviator at σ3 = {at / 1e3:.0f} kPa", fontsize=9)
    h.legend(fontsize=7)
    fig.suptitle("Hertz vs linear contacts: the same bonded packing, periodic biaxial test",
                 fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    write_png(path, fig, dpi=200, vector=None)


def main(out: Path, fig_path: Path | None = None, workers: int | None = None) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res, pressures, key = run_all(out, workers)
    packing, _ = preparation.read(out / run.PACKINGS, key)
    figure(res, pressures, Path(fig_path or out / "hertz_vs_linear.png"), packing)
    text = table(res, pressures)
    wall = time.perf_counter() - t0
    text += f"\nWall time of the whole example: {wall:.0f} s."
    (out / "table.md").write_text(text + "\n")
    print(text)
    return {"results": res, "table": text, "wall_s": wall}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", type=Path, default=Path("results/hertz_vs_linear"))
    ap.add_argument("figure", nargs="?", type=Path,
                    default=HERE.parent / "docs/img/hertz_vs_linear.png")
    ap.add_argument("--workers", type=int, default=None,
                    help="Dask workers (default: one per available CPU)")
    a = ap.parse_args()
    main(a.out, a.figure, a.workers)
