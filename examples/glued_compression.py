"""Example: a glued 2D sample in uniaxial compression until failure (paraboloid bonds).

A hexagonal arrangement of polydisperse disks glued across the gaps (interposed binder),
compressed between two frictionless platens. Writes `force_strain.png` (platen force per
width and broken bonds by mode against strain) and `cracks.png` (broken bonds coloured by
failure mode) into OUT_DIR.

Run: python examples/glued_compression.py [OUT_DIR]      (about 10 s on 2 cores)
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

import bondem  # noqa: E402

PITCH = 2e-3
MODE_COLOURS = {"tension": "tab:red", "shear": "tab:blue", "moment": "tab:green",
                "mixed": "tab:purple", "compression": "k"}


def build(nx=40, ny=60, seed=1):
    rng = np.random.default_rng(seed)
    x = np.array([((i + 0.5 * (j % 2)) * PITCH, j * np.sqrt(3) / 2 * PITCH)
                  for j in range(ny) for i in range(nx)])
    r = rng.uniform(0.45, 0.5, len(x)) * PITCH
    grain = bondem.Material(density=2500.0, friction=0.5)
    smooth = bondem.Material(density=2500.0, friction=0.0)
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6, damping_ratio=0.1),
                            local_damping=0.3)
    sim.add_particles(x=x, radius=r, material=grain)
    bottom, top = float((x[:, 1] - r).min()), float((x[:, 1] + r).max())
    sim.add_wall(bondem.walls.Line(point=(0, bottom), normal=(0, 1), material=smooth))
    sim.add_wall(bondem.walls.Line(point=(0, top), normal=(0, -1), velocity=(0.0, -0.004),
                                   material=smooth))
    model = bondem.bonds.BondModel(
        law=bondem.bonds.LinearElastic(kn=1e6, kt=4e5, kr=0.1, damping_ratio=0.1),
        criterion=bondem.bonds.Paraboloid(fn_c=1.0, ft_c=1.0, m_c=1e-3))
    sim.bond_touching(model, gap=0.12 * PITCH)
    # statistical scatter of strengths: each bond keeps its own thresholds (Weibull, m = 6)
    sim.bonds.strength[:] *= rng.weibull(6.0, (len(sim.bonds), 1)) / 0.93
    return sim, top - bottom, nx * PITCH


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    sim, height, width = build()
    rows = []

    def record(s):
        rows.append((0.004 * s.time / height, s.walls[1].force[1] / width,
                     *[s.bonds.counts_by_mode()[m] for m in MODE_COLOURS]))

    sim.run(12_000, callback=record, every=100)
    h = np.array(rows)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(h[:, 0], h[:, 1], "k-", label="platen force / width")
    ax.set_xlabel("axial strain")
    ax.set_ylabel("F / W [N/m]")
    ax2 = ax.twinx()
    for k, (mode, col) in enumerate(MODE_COLOURS.items()):
        if h[:, 2 + k].max() > 0:
            ax2.plot(h[:, 0], h[:, 2 + k], color=col, lw=1, label=f"broken: {mode}")
    ax2.set_ylabel("broken bonds")
    fig.legend(loc="center right", fontsize=8, bbox_to_anchor=(0.85, 0.55))
    fig.tight_layout()
    fig.savefig(out / "force_strain.png", dpi=110)
    plt.close(fig)

    p, b = sim.particles, sim.bonds
    fig, ax = plt.subplots(figsize=(5, 7))
    ax.add_collection(PatchCollection([Circle(c, r) for c, r in zip(p.x, p.radius, strict=True)],
                                      facecolor="0.9", edgecolor="0.7", linewidth=0.2))
    seg = np.stack([p.x[b.i], p.x[b.j]], axis=1)
    intact = b.intact
    ax.add_collection(LineCollection(seg[intact], colors="0.6", linewidths=0.3))
    for mode, col in MODE_COLOURS.items():
        sel = (~intact) & (b.mode == mode)
        if sel.any():
            ax.add_collection(LineCollection(seg[sel], colors=col, linewidths=1.5,
                                             label=f"{mode} ({sel.sum()})"))
    ax.set_xlim(p.x[:, 0].min() - PITCH, p.x[:, 0].max() + PITCH)
    ax.set_ylim(p.x[:, 1].min() - PITCH, p.x[:, 1].max() + PITCH)
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"{p.n} glued disks: broken bonds by mode")
    fig.savefig(out / "cracks.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    print(f"peak F/W {h[:, 1].max():.4g} N/m at strain {h[np.argmax(h[:, 1]), 0]:.3g}; "
          f"broken {b.counts_by_mode()}; figures in {out}/")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/glued_compression"))
