"""Example: the hardness test on four materials — hard and soft bonds, each brittle and
damaging — as a campaign (``examples/campaigns/indentation.toml``, ``bondem sweep``), then
one figure and a table from its case folders.

Run: python examples/indentation_study.py [OUT_DIR]
(runs the campaign into OUT_DIR, default results/indentation; a finished campaign is
reused; writes OUT_DIR/indentation_study.png and prints a markdown table)
"""

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

from bondem.campaign import cluster, run, spec  # noqa: E402
from bondem.scenarios import columns  # noqa: E402

CAMPAIGN = Path(__file__).resolve().parent / "campaigns" / "indentation.toml"


def label(values: dict) -> str:
    hard = "hard" if values["bond.fn_c"] >= 100.0 else "soft"
    kind = "brittle" if values["bond.damage.softening_ratio"] <= 1.0 else "damaging"
    return f"{hard}, {kind} (f_c = {values['bond.fn_c']:g} N)"


def main(out: Path, overrides: list[str] | None = None, workers: int | None = None) -> list:
    camp = spec.load(CAMPAIGN, overrides)
    run.sweep(camp, out, cluster.Options(workers=workers, dashboard=None), progress=False)
    cases = []
    for c in camp.cases:
        folder = out / c.folder
        s = json.loads((folder / "summary.json").read_text())
        cases.append((label(c.values), folder, s, columns.read_csv(folder / "history.csv")))
    fig = plt.figure(figsize=(11, 7.5), layout="constrained")
    grid = fig.add_gridspec(2, 3)
    ax, bx = fig.add_subplot(grid[0, :2]), fig.add_subplot(grid[0, 2])
    for name, _, s, h in cases:
        line, = ax.plot(1e3 * h["penetration"], 1e-3 * h["indenter_force"], lw=1.2,
                        label=f"{name}: H = {s['hardness_Pa'] / 1e6:.2f} MPa")
        bx.plot(1e3 * h["penetration"], h["broken"], lw=1.2, color=line.get_color())
    ax.set_xlabel("penetration h [mm]")
    ax.set_ylabel("indenter force F [kN] (per m of thickness)")
    ax.set_title("(a) force–penetration, loading and unloading", fontsize=9)
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize=8, frameon=False)
    bx.set_xlabel("penetration h [mm]")
    bx.set_ylabel("broken bonds")
    bx.set_title("(b) broken bonds", fontsize=9)
    shown = [c for c in cases if c[0].startswith("soft")] + [
        c for c in cases if c[0].startswith("hard, damaging")]
    for k, (name, folder, _, _) in enumerate(shown):
        px = fig.add_subplot(grid[1, k])
        px.imshow(mpimg.imread(folder / "sample.png"))
        px.set_axis_off()
        px.set_title(f"({'cde'[k]}) {name}: cracks and damage", fontsize=9)
    fig.savefig(out / "indentation_study.png", dpi=150)
    plt.close(fig)
    print("| material | H [MPa] | F_max [kN] | h_r / h_max | W [J] | W_e / W | fracture [J] "
          "| friction [J] | broken |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, _, s, _ in cases:
        d = s["dissipation_J"]
        rec = s["residual_penetration_m"]
        print(f"| {name} | {s['hardness_Pa'] / 1e6:.2f} | {s['max_force_N'] / 1e3:.2f} | "
              f"{(rec or float('nan')) / s['max_penetration_m']:.2f} | "
              f"{s['indenter_work_J']:.3g} | "
              f"{s['recovered_work_J'] / s['indenter_work_J']:.2f} | {d['fracture']:.3g} | "
              f"{d['friction']:.3g} | {sum(s['broken_bonds_by_mode'].values())} |")
    return cases


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/indentation"))
