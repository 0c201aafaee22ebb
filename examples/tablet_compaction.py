"""Example: Luding's elasto-plastic adhesive contact — a cohesive powder compacted into a
tablet in a die, then unloaded.

500 disks (radius 0.4-0.6 mm) settle in a die under gravity; a punch compacts them and is
then withdrawn. Plastic compaction memory (δmax) keeps the tablet dense after unloading and
adhesion (k_c) holds contacts in tension. Writes `tablet.png` (200 dpi) and `tablet.pdf`:
(a) the punch force against its travel, (b) the force-overlap loop of the most compacted
contact (eq. 10), and (c) the tablet after unloading with its contacts in compression (blue)
and in tension (red).

Run: python examples/tablet_compaction.py [OUT_DIR]        (about 20 s on 2 cores)
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

import bondem  # noqa: E402
from bondem.contact.normal import luding_force  # noqa: E402
from bondem.io import write_png  # noqa: E402

K1, K2, KC = 2e4, 2e5, 2e4
WIDTH = 0.02


def build(n=500, seed=3):
    rng = np.random.default_rng(seed)
    pitch = 1.3e-3
    ncol = int(WIDTH / pitch)
    k = np.arange(n)
    x = np.column_stack([(k % ncol + 0.5) * pitch + rng.uniform(-1e-4, 1e-4, n),
                         (k // ncol + 0.5) * pitch])
    model = bondem.contact.Luding(k1=K1, k2=K2, kc=KC, friction=0.4, damping_ratio=0.3)
    sim = bondem.Simulation(contact=model, gravity=(0.0, -9.81), local_damping=0.2)
    sim.add_particles(x=x, radius=rng.uniform(0.4e-3, 0.6e-3, n), density=1500.0)
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(1, 0)))
    sim.add_wall(bondem.walls.Line(point=(ncol * pitch, 0), normal=(-1, 0)))
    return sim, ncol * pitch


def contact_force(sim, c):
    f = np.array([luding_force(K1, K2, KC, 0.0, 0.0, ov, dm, 0.0)[0]
                  for ov, dm in zip(c["overlap"], c["dmax"], strict=True)])
    return f


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    sim, width = build()
    sim.run(40_000)  # pour and settle
    top = float((sim.particles.x[:, 1] + sim.particles.radius).max())
    speed = 0.05
    punch = bondem.walls.Line(point=(0, top), normal=(0, -1), velocity=(0.0, -speed))
    sim.add_wall(punch)
    rows, tracked = [], {}

    def record(s):
        c = s.contacts()
        travel = top - s.walls[3].point[1]
        rows.append((travel, s.walls[3].force[1] / width))
        if not tracked:
            return
        sel = (c["i"] == tracked["i"]) & (c["j"] == tracked["j"])
        if sel.any():
            tracked["loop"].append((c["overlap"][sel][0], contact_force(s, c)[sel][0]))

    steps_in = int(0.12 * top / speed / sim.dt)
    sim.run(steps_in // 2, callback=record, every=200)
    c = sim.contacts()  # follow the contact that is most compacted half-way
    k = int(np.argmax(c["overlap"]))
    tracked.update(i=c["i"][k], j=c["j"][k], loop=[])
    sim.run(steps_in - steps_in // 2, callback=record, every=50)
    punch.set_velocity((0.0, speed))  # withdraw
    sim.run(steps_in // 2, callback=record, every=50)
    punch.set_velocity((0.0, 0.0))
    sim.run(20_000, callback=record, every=200)

    c = sim.contacts()
    f = contact_force(sim, c)
    h, loop = np.array(rows), np.array(tracked["loop"])
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.8), layout="constrained")
    axes[0].plot(1e3 * h[:, 0], h[:, 1], "k-", label="punch force")
    k = int(np.argmax(h[:, 1]))
    axes[0].plot(1e3 * h[k, 0], h[k, 1], "v", color="tab:orange", ms=8,
                 label=f"peak {h[k, 1]:.3g} N/m")
    axes[0].set_xlabel("punch travel [mm]")
    axes[0].set_ylabel("punch force / width [N/m]")
    axes[0].set_title("compaction and unloading")
    axes[1].plot(1e6 * loop[:, 0], loop[:, 1], "b.-", ms=2, label="measured")
    dmax = loop[:, 0].max()
    d = np.linspace(0, dmax, 50)
    axes[1].plot(1e6 * d, K1 * d, "k--", lw=0.8, label="k1 (plastic loading)")
    axes[1].plot(1e6 * d, -KC * d, "r--", lw=0.8, label="-kc (adhesive limit)")
    axes[1].axhline(0, color="0.5", lw=0.5)
    axes[1].set_xlabel("overlap [µm]")
    axes[1].set_ylabel("normal force [N] (repulsion +)")
    axes[1].set_title(f"one contact (ids {tracked['i']}, {tracked['j']}): eq. 10 loop")
    p = sim.particles
    ax = axes[2]
    ax.add_collection(PatchCollection([Circle(a, r) for a, r in zip(p.x, p.radius,
                                                                    strict=True)],
                                      facecolor="0.9", edgecolor="0.6", linewidth=0.2))
    seg = np.stack([p.x[c["i"]], p.x[c["j"]]], axis=1)
    ax.add_collection(LineCollection(seg[f >= 0], colors="tab:blue", linewidths=0.6,
                                     label=f"compression ({np.sum(f >= 0)})"))
    ax.add_collection(LineCollection(seg[f < 0], colors="tab:red", linewidths=0.9,
                                     label=f"tension ({np.sum(f < 0)})"))
    ax.set_xlim(0, width)
    ax.set_ylim(0, float((p.x[:, 1] + p.radius).max()) * 1.05)
    ax.set_aspect("equal")
    mm = FuncFormatter(lambda v, _: f"{1e3 * v:.3g}")
    ax.xaxis.set_major_formatter(mm)
    ax.yaxis.set_major_formatter(mm)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title("the tablet after unloading")
    for a, letter in zip(axes, "abc", strict=True):  # panel labels, legends below the data
        a.set_title(f"({letter}) {a.get_title()}", fontsize=10)
        a.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=8,
                 frameon=False, title="contacts" if a is ax else None, title_fontsize=8)
    write_png(out / "tablet.png", fig)  # PNG at 200 dpi and tablet.pdf beside it
    print(f"peak punch force {h[:, 1].max():.4g} N/m; contacts in tension after unloading: "
          f"{np.sum(f < 0)} of {len(f)}; figure in {out}/tablet.png (.pdf)")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/tablet_compaction"))
