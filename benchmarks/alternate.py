"""alternate: the speed-up of k threads over one, in one process on one sample, the thread
counts alternating chunk by chunk.

On a shared VM whose speed drifts by tens of percent within minutes, two runs made one after
the other (``bonded2d.py --threads 1 2``) compare two machines as much as two thread counts.
Here one ``Simulation`` runs ``--steps`` steps on each thread count in turn, ``--rounds``
times, and each count keeps its fastest chunk: the counts see the same drift, the same
sample (the chunks follow each other along one trajectory, which does not depend on the
thread count) and the same compiled kernels.

Cases: ``bonded2d`` (``bonded2d.py``'s fully bonded 10 000-disk compression, from its start)
and ``lattice`` (``scaling.py --bonded``'s lattice, ``--n`` disks).

Usage: python benchmarks/alternate.py [bonded2d|lattice] [--threads 1 2] [--steps 500]
       [--rounds 4] [--n 100000]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bonded2d  # noqa: E402 - the benchmarks' own builders
import scaling  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", choices=("bonded2d", "lattice"))
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--steps", type=int, default=None,
                    help="steps per chunk (default 500 for bonded2d, 100 for the lattice)")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--n", type=int, default=100_000, help="disks of the lattice")
    a = ap.parse_args(argv)
    if a.case == "bonded2d":
        sim = bonded2d.build(a.threads[0])[0]
        steps = a.steps or 500
    else:
        sim = scaling.build_bonded(a.n)
        steps = a.steps or 100
    for t in a.threads:  # compile / load every count's kernels outside the timer
        sim.threads = t
        sim.run(10)
    best = {t: float("inf") for t in a.threads}
    for _ in range(a.rounds):
        for t in a.threads:
            sim.threads = t
            t0 = time.perf_counter()
            sim.run(steps)
            best[t] = min(best[t], time.perf_counter() - t0)
    n = sim.particles.n
    one = best[a.threads[0]]
    rows = [dict(case=a.case, n=n, bonds=len(sim.bonds), threads=t, steps=steps,
                 rounds=a.rounds, us_per_step=1e6 * w / steps,
                 ns_per_particle_step=1e9 * w / (steps * n), speedup=one / w)
            for t, w in best.items()]
    for row in rows:
        print(json.dumps(row))
    for row in rows:
        print(f"{a.case}, {row['threads']} thread(s): {row['us_per_step']:.0f} µs/step, "
              f"{row['ns_per_particle_step']:.1f} ns per particle-step, "
              f"{row['speedup']:.2f}× {a.threads[0]} thread(s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
