#!/usr/bin/env python3
"""The code-neutral initial state of settle3d: a settled pile of polydisperse spheres in a box.

Radii U[0.8, 1.2] mm (seeded), density 2500 kg/m³, on jittered body-centred layers
(``lattice``: no overlaps), ``--nx`` × ``--nx`` × ``--nz`` sites in the box [0, W]² × [0, ∞)
(W = (nx + 1/2) × 2.45 mm, floor z = 0, four side walls). The lattice is
let fall and settle once under gravity with bondem (linear spring-dashpot, kn = 3000 N/m,
μ = 0.5, damping ratio 0.7, dt = 0.25 dt_crit, ``--steps`` steps: a deterministic run), then
the velocities are dropped: every code starts from these positions at rest, touching, as
the 2D peers' drop-and-roll packing does. ``--steps 0``: the lattice itself, unsettled (the
physics check of ``settle3d.py --check``: a pile falling and colliding).

Writes ``<out>.txt`` (header lines '#', then "x y z r" per sphere, SI) and ``<out>.lmp`` (a
LAMMPS data file, atom_style sphere: id type diameter density x y z).

``tile(xyzr, width, n)``: a larger or smaller pile from this one, for the scaling runs: the
settled pile repeated side by side (t × t copies) and cropped to the square of side
W sqrt(n / n0) (the copies touch across the old walls: overlaps of a wall contact's size).

Usage: gen_packing3d.py --nx 64 --nz 10 --seed 3 --out data/settle3d_40960
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

PITCH = 2.45e-3  # in-plane pitch [m]
LAYER = 1.75e-3  # layer spacing [m]: neighbours across layers 2.46 mm apart
RMIN, RMAX, RHO = 0.8e-3, 1.2e-3, 2500.0


def lattice(nx: int, nz: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Body-centred layers: layer k shifted by (k mod 2) pitch/2 in x and y, layers
    ``LAYER`` apart (every sphere above the pocket of four), jitter ±0.5 % of the pitch."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(nx), np.arange(nz), indexing="ij"),
                 -1).reshape(-1, 3).astype(float)
    shift = 0.5 * (g[:, 2] % 2)
    x = np.column_stack([(g[:, 0] + 0.5 + shift) * PITCH, (g[:, 1] + 0.5 + shift) * PITCH,
                         RMAX + 0.01 * PITCH + g[:, 2] * LAYER])
    x += rng.uniform(-0.005, 0.005, x.shape) * PITCH
    r = rng.uniform(RMIN, RMAX, len(x))
    return x, r


def box_width(nx: int) -> float:
    """The box side [m] of an nx-site lattice (the shifted layers reach half a pitch
    further)."""
    return (nx + 0.5) * PITCH


def settle(x: np.ndarray, r: np.ndarray, width: float, steps: int) -> np.ndarray:
    import bondem
    from bondem.spheres import PlaneWall, Simulation

    model = bondem.contact.Linear(kn=3000.0, kt=1500.0, friction=0.5, damping_ratio=0.7)
    sim = Simulation(model, gravity=(0.0, 0.0, -9.81))
    sim.add_particles(x, r, density=RHO)
    sim.dt = 0.25 * 2.0 * math.sqrt(0.5 * RHO * 4 / 3 * math.pi * RMIN**3 / 3000.0)
    for point, normal in (((0, 0, 0), (0, 0, 1)), ((0, 0, 0), (1, 0, 0)),
                          ((width, 0, 0), (-1, 0, 0)), ((0, 0, 0), (0, 1, 0)),
                          ((0, width, 0), (0, -1, 0))):
        sim.add_wall(PlaneWall(point, normal))
    sim.run(steps)
    return sim.particles.x.copy(), sim.energy()["kinetic"]


def tile(xyzr: np.ndarray, width: float, n: int) -> tuple[np.ndarray, float]:
    """(pile of about n spheres, its width [m]) from a settled pile of side ``width``."""
    side = width * math.sqrt(n / len(xyzr)) * 1.01  # the crop loses a few at the cut
    t = int(math.ceil(side / width))
    parts = [xyzr + np.array([a * width, b * width, 0.0, 0.0])
             for a in range(t) for b in range(t)]
    allp = np.concatenate(parts)
    keep = (allp[:, 0] + allp[:, 3] <= side) & (allp[:, 1] + allp[:, 3] <= side)
    return allp[keep], side


def write(out: str, xyzr: np.ndarray, width: float, meta: dict) -> None:
    with open(out + ".txt", "w") as f:
        f.write("# settle3d packing " + json.dumps(meta) + "\n# x y z r (SI)\n")
        np.savetxt(f, xyzr, fmt="%.12e")
    top = float((xyzr[:, 2] + xyzr[:, 3]).max())
    with open(out + ".lmp", "w") as f:
        f.write(f"LAMMPS data file: settle3d packing {json.dumps(meta)}\n\n")
        f.write(f"{len(xyzr)} atoms\n1 atom types\n\n")
        f.write(f"0.0 {width:.12e} xlo xhi\n0.0 {width:.12e} ylo yhi\n"
                f"0.0 {2.0 * top:.12e} zlo zhi\n\nAtoms # sphere\n\n")
        for i, (x, y, z, r) in enumerate(xyzr):
            f.write(f"{i + 1} 1 {2 * r:.12e} {RHO:.6f} {x:.12e} {y:.12e} {z:.12e}\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", type=int, default=64)
    ap.add_argument("--nz", type=int, default=10)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    x, r = lattice(a.nx, a.nz, a.seed)
    width = box_width(a.nx)
    xs, ke = settle(x, r, width, a.steps) if a.steps else (x, 0.0)
    meta = dict(n=len(r), width=width, seed=a.seed, nz=a.nz, settle_steps=a.steps,
                ke_end=ke)
    write(a.out, np.column_stack([xs, r]), width, meta)
    print(json.dumps(meta))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
