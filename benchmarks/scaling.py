"""Cost per particle-step and peak memory per particle from 10^4 to 10^6 disks.

Each size runs in its own subprocess so its peak resident memory (ru_maxrss) is its own; the
baseline is the same process after imports and compilation on a 100-disk problem, so the
difference is what the simulation of n disks costs. The case: a jittered square lattice of
polydisperse, nearly touching disks in a walled box with small random velocities (a dense
granular gas: ~Z 4 neighbours, collisions everywhere, the same rebuild rate at every size),
linear spring-dashpot + Coulomb friction, 1 thread. Cost is relative to the first size.

``--bonded``: a bonded triangular lattice instead (touching disks, every touching pair
bonded: 3 bonds a disk, LinearElastic bonds that do not break, small random velocities, no
walls), the bonds' share of the step; ``--threads`` runs each size on that many threads
(trajectories do not depend on it). Memory: "bytes per bond" is the process's peak minus the
baseline over the bonds (particles and contact list included; the JSON rows also give the
peak once the sample is built, before the first run, ``built_bytes_per_particle``), "bond
arrays per bond" the bonds' own arrays (their record and the pass's per-run tables),
counted exactly.

This machine's speed drifts by tens of percent over minutes (shared virtual cores), so one
timing per size measures the neighbours as much as the code: each process times ``--chunks``
runs of ``--steps`` and keeps its fastest, and the sizes are run ``--rounds`` times in turn
(small to large, then again), keeping each size's fastest round.

Usage: python benchmarks/scaling.py [--sizes 10000 100000 1000000] [--steps 300]
       [--chunks 3] [--rounds 2] [--bonded] [--threads 1] [--bond-order cell|random]
       [--locality]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np

# the run's per-bond tables (``bonds.table``, ``bonds.events``; ``_bhot`` before issue 28's
# lean record)
BOND_RUN_ARRAYS = ("_bhot", "_bij", "_bslot", "_boff", "_bacc", "_bev", "_bperm")


def build(n: int, seed: int = 0):
    import bondem

    rng = np.random.default_rng(seed)
    ncol = int(np.sqrt(n))
    pitch = 2.0e-3
    k = np.arange(n)
    x = np.column_stack([(k % ncol + 0.5) * pitch, (k // ncol + 0.5) * pitch])
    x += rng.uniform(-2e-5, 2e-5, x.shape)
    r = rng.uniform(0.96e-3, 1.0e-3, n)  # touching neighbours: dense from the start
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=3000.0, friction=0.5,
                                                          damping_ratio=0.2),
                            threads=1)
    sim.add_particles(x=x, radius=r, density=2500.0, v=rng.normal(0.0, 3e-4, (n, 2)))
    top = (n // ncol + 1) * pitch
    for point, normal in (((0, 0), (0, 1)), ((0, 0), (1, 0)), ((ncol * pitch, 0), (-1, 0)),
                          ((0, top), (0, -1))):
        sim.add_wall(bondem.walls.Line(point=point, normal=normal))
    return sim


def build_bonded(n: int, seed: int = 0, bond_order: str = "cell"):
    """A triangular lattice of ~n touching disks, every touching pair bonded: the bonds made
    in the cell order of ``bond_touching`` (``bond_order="cell"``) or in a random order
    (``"random"``: bond b's particles are anywhere in memory)."""
    import bondem

    rng = np.random.default_rng(seed)
    ncol = max(2, int(round(np.sqrt(n))))
    nrow = max(2, n // ncol)
    r = 1.0e-3
    i, j = np.meshgrid(np.arange(ncol), np.arange(nrow))
    x = np.column_stack([((i + 0.5 * (j % 2)) * 2 * r).ravel(),
                         (j * np.sqrt(3) * r).ravel()])
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e5, friction=0.5), threads=1)
    sim.add_particles(x=x, radius=r, density=2500.0,
                      v=rng.normal(0.0, 1e-4, (len(x), 2)))
    law = bondem.bonds.LinearElastic(kn=1e5, kt=5e4, kr=0.05, damping_ratio=0.05)
    model = bondem.bonds.BondModel(law=law, criterion=bondem.bonds.Unbreakable())
    if bond_order == "cell":
        sim.bond_touching(model, gap=1e-6 * r)
    else:  # the same pairs as bond_touching finds, shuffled
        from bondem.neighbors import pairs_within

        pairs = pairs_within(sim.particles.x, sim.particles.radius, 1e-6 * r + 1e-9 * r)
        sim.bond(pairs[rng.permutation(len(pairs))], model)
    return sim


def child(n: int, steps: int, chunks: int, bonded: bool, threads: int,
          bond_order: str = "cell", locality: bool = False) -> None:
    from bondem.run_context import RunContext

    if hasattr(RunContext, "_BOND_LOCALITY"):  # (issue 28 point 2: off by default)
        RunContext._BOND_LOCALITY = locality
    make = (lambda n_: build_bonded(n_, bond_order=bond_order)) if bonded else build
    small = make(100)
    small.run(10)  # compile (or load the cache) before the baseline
    base_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    sim = make(n)
    built_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    sim.threads = threads
    sim.run(20)
    wall = float("inf")
    for _ in range(chunks):
        t0 = time.perf_counter()
        sim.run(steps)
        wall = min(wall, time.perf_counter() - t0)
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    n = sim.particles.n
    # the bonds' own arrays (the record and the pass's per-run tables), exactly
    arrays = [a for a in vars(sim.bonds).values() if isinstance(a, np.ndarray)]
    arrays += [getattr(sim, k) for k in BOND_RUN_ARRAYS if hasattr(sim, k)]
    bond_bytes = sum(a.nbytes for a in arrays)
    print(json.dumps(dict(n=n, steps=steps, threads=threads, bonds=len(sim.bonds),
                          ns_per_particle_step=wall / (n * steps) * 1e9,
                          bytes_per_particle=(peak_kb - base_kb) * 1024 / n,
                          built_bytes_per_particle=(built_kb - base_kb) * 1024 / n,
                          bytes_per_bond=((peak_kb - base_kb) * 1024 / len(sim.bonds)
                                          if len(sim.bonds) else None),
                          bond_arrays_bytes_per_bond=(bond_bytes / len(sim.bonds)
                                                      if len(sim.bonds) else None),
                          pairs_per_particle=sim.n_pairs_listed / n,
                          rebuilds=sim.n_rebuilds)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--steps", type=int, default=300, help="steps per timed chunk")
    ap.add_argument("--chunks", type=int, default=3, help="timed chunks per process")
    ap.add_argument("--rounds", type=int, default=2, help="passes over the sizes")
    ap.add_argument("--bonded", action="store_true", help="a bonded lattice (module doc)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--bond-order", choices=("cell", "random"), default="cell",
                    help="--bonded: the bonds made in cell order or shuffled (locality)")
    ap.add_argument("--locality", action="store_true",
                    help="the bond pass visits the bonds in cell order (bonds.table)")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        child(a.child, a.steps, a.chunks, a.bonded, a.threads, a.bond_order, a.locality)
        return 0
    best: dict[int, dict] = {}
    for _ in range(a.rounds):
        for n in a.sizes:
            out = subprocess.run([sys.executable, __file__, "--child", str(n), "--steps",
                                  str(a.steps), "--chunks", str(a.chunks), "--threads",
                                  str(a.threads), "--bond-order", a.bond_order,
                                  *(["--bonded"] if a.bonded else []),
                                  *(["--locality"] if a.locality else [])],
                                 capture_output=True, text=True, check=True)
            row = json.loads(out.stdout.strip().splitlines()[-1])
            print(json.dumps(row), flush=True)
            if n not in best or row["ns_per_particle_step"] < best[n]["ns_per_particle_step"]:
                best[n] = row
    rows = [best[n] for n in a.sizes]
    ref = rows[0]["ns_per_particle_step"]
    print(f"\n{'bonded lattice' if a.bonded else 'granular gas'}, {a.threads} thread(s)")
    print("\n| n | ns per particle-step | relative to first | bytes per particle | "
          "listed pairs per particle | bonds per particle | bytes per bond | "
          "bond arrays per bond |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        per_bond = f"{r['bytes_per_bond']:.0f}" if r["bytes_per_bond"] else "-"
        arrays = (f"{r['bond_arrays_bytes_per_bond']:.0f}"
                  if r.get("bond_arrays_bytes_per_bond") else "-")
        print(f"| {r['n']} | {r['ns_per_particle_step']:.1f} | "
              f"{r['ns_per_particle_step'] / ref:.2f} | {r['bytes_per_particle']:.0f} | "
              f"{r['pairs_per_particle']:.2f} | {r['bonds'] / r['n']:.2f} | {per_bond} | "
              f"{arrays} |")
    costs = [r["ns_per_particle_step"] for r in rows]
    print(f"\nspread of the cost (slowest / fastest - 1): {max(costs) / min(costs) - 1:.0%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
