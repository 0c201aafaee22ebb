"""Example: a polydisperse pile of disks settling under gravity in a box (the engine alone).

Writes ``summary.json`` (settings, final energies, wall forces vs weight), ``history.csv``
(time series) and ``pile.png`` (the pile coloured by contact-force magnitude) into ``out``.
Files are written atomically (temporary file, then rename).

``energy_balance_error_rel`` (|balance| / work of gravity) is about 0.2 % here, as for the
demo, although the pile dissipates its whole potential energy in damped, frictional
collisions: the contact dashpot, the Coulomb slip and the walls' work are booked with the
trapezoid of the step's old and new forces, as velocity Verlet books the kinetic energy.
(With the end-of-step dashpot force alone, a first-order error in dt, it was 3.8 %.)

Run: python examples/settle_pile.py [OUT_DIR]
"""

from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

import numpy as np

from bondem import Simulation, contact, walls
from bondem.io import atomic_write


def build_pile(n: int = 2000, seed: int = 1, width: float = 0.06) -> Simulation:
    """Disks of radius U[0.8, 1.2] mm on a loose grid in a box of ``width`` [m]."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.8e-3, 1.2e-3, n)
    pitch = 2.6e-3
    ncol = int(width / pitch)
    k = np.arange(n)
    x = np.column_stack([(k % ncol + 0.5) * pitch + rng.uniform(-2e-4, 2e-4, n),
                         (k // ncol + 0.5) * pitch])
    sim = Simulation(contact=contact.Linear(kn=2e5, kt=1e5, friction=0.5, restitution=0.3),
                     gravity=(0.0, -9.81))
    sim.add_particles(x=x, radius=r, density=2500.0)
    sim.add_wall(walls.Line(point=(0.0, 0.0), normal=(0.0, 1.0)))
    sim.add_wall(walls.Line(point=(0.0, 0.0), normal=(1.0, 0.0)))
    sim.add_wall(walls.Line(point=(ncol * pitch, 0.0), normal=(-1.0, 0.0)))
    return sim


def run_demo(out: Path, n: int = 2000, steps: int = 60_000, every: int = 2_000) -> dict:
    """Run the settling pile and write its results into ``out``; returns the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sim = build_pile(n)
    weight = float(sim.particles.mass.sum() * 9.81)
    rows = []

    def record(s: Simulation) -> None:
        e = s.energy()
        rows.append(dict(step=s.step, time=s.time, kinetic=e["kinetic"], elastic=e["elastic"],
                         dissipated=e["dissipated"], work_gravity=e["work_gravity"],
                         balance=e["balance"], floor_force=s.walls[0].force[1],
                         contacts=len(s.contacts()["i"])))

    record(sim)
    sim.run(steps, callback=record, every=every)
    e = sim.energy()
    summary = dict(
        n_particles=n, steps=sim.step, dt=sim.dt, time=sim.time,
        weight_N=weight, floor_force_N=float(sim.walls[0].force[1]),
        side_wall_vertical_N=float(sim.walls[1].force[1] + sim.walls[2].force[1]),
        energy=e, rebuilds=sim.n_rebuilds,
        energy_balance_error_rel=abs(e["balance"]) / max(e["work_gravity"], 1e-300))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    atomic_write(out / "history.csv", buf.getvalue().encode())
    atomic_write(out / "summary.json", json.dumps(summary, indent=2).encode())
    _plot(sim, out / "pile.png")
    return summary


def _plot(sim: Simulation, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    p = sim.particles
    c = sim.contacts()
    fn = sim.contact.kn * c["overlap"]  # elastic normal force of each contact (linear law)
    fig, ax = plt.subplots(figsize=(6, 6))
    disks = PatchCollection([Circle(xy, r) for xy, r in zip(p.x, p.radius, strict=True)],
                            facecolor="0.85", edgecolor="0.6", linewidth=0.2)
    ax.add_collection(disks)
    seg = np.stack([p.x[c["i"]], p.x[c["j"]]], axis=1)
    chains = LineCollection(seg, linewidths=3.0 * fn / fn.max(), cmap="inferno_r")
    chains.set_array(fn)
    ax.add_collection(chains)
    ax.set_xlim(p.x[:, 0].min() - 2e-3, p.x[:, 0].max() + 2e-3)
    ax.set_ylim(0, p.x[:, 1].max() + 2e-3)
    ax.set_aspect("equal")
    ax.set_title(f"{p.n} disks settled under gravity: force chains, t = {sim.time:.2f} s")
    fig.colorbar(chains, ax=ax, label="normal contact force [N]")
    buf = io.BytesIO()
    fig.savefig(buf, dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write(path, buf.getvalue())


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/settle_pile")
    summary = run_demo(out)
    print(f"floor force {summary['floor_force_N']:.4g} N for a weight of "
          f"{summary['weight_N']:.4g} N; results in {out}/")
