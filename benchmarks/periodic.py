"""Cost of periodicity: the dense granular gas of ``scaling.py`` (40 000 disks by default)
between four walls, and the same disks in a periodic cell of the same size (at rest, and
sheared), side by side in one process, 1 thread.

The periodic kernels add per pair an image shift (one byte of the list and a 9-entry table)
and the affine relative velocity L d, per strip the virial, per particle the SLLOD factor
and the affine drift; the walled run has instead the wall contacts. The machine's speed
drifts (shared cores): the cases are timed in turn, ``--rounds`` times, keeping each one's
fastest chunk of ``--steps``.

Usage: python benchmarks/periodic.py [--n 40000] [--steps 300] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from scaling import build  # noqa: E402


def periodic(n: int, shear: float):
    """The gas of ``scaling.build`` without its walls, in a cell of the walls' box."""
    walled = build(n)
    import bondem

    p = walled.particles
    sim = bondem.Simulation(contact=walled.contact, threads=1)
    sim.add_particles(x=p.x, radius=p.radius, density=2500.0, v=p.v)
    w = walled.walls
    width, height = float(w[2].point[0]), float(w[3].point[1])
    sim.set_cell([[width, 0.0], [0.0, height]], velocity_gradient=[[0.0, shear], [0.0, 0.0]])
    return sim


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40_000)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args(argv)
    cases = {"walls": build(a.n), "periodic": periodic(a.n, 0.0),
             "periodic_sheared": periodic(a.n, 1.0)}
    for sim in cases.values():
        sim.run(20)  # compile / load the cache, first rebuild
    best = {k: float("inf") for k in cases}
    for _ in range(a.rounds):
        for name, sim in cases.items():
            t0 = time.perf_counter()
            sim.run(a.steps)
            best[name] = min(best[name], time.perf_counter() - t0)
    ns = {k: v / (a.n * a.steps) * 1e9 for k, v in best.items()}
    out = {"n": a.n, "steps": a.steps, "rounds": a.rounds,
           "ns_per_particle_step": ns,
           "ratio_to_walls": {k: ns[k] / ns["walls"] for k in ns},
           "rebuilds": {k: s.n_rebuilds for k, s in cases.items()},
           "pairs_per_particle": {k: s.n_pairs_listed / a.n for k, s in cases.items()}}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
