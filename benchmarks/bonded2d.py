"""bonded2d: every touching pair of the peers' 10 000-disk packing bonded, compressed by a
platen until bonds break; bond-steps per second beside YADE's reference figure.

The peers' case (../shared/peers/yade/bonded2d.py, RESULTS.md): drop-and-roll packing of
10 300 disks keeping the 10 000 lowest, sphere masses (4/3 π r³ ρ, I = 2/5 m r²), every
touching pair bonded (19 741 bonds), bottom platen fixed at y = 0, top platen moving down at
0.01 m/s, frictionless platens, free sides, no gravity, Cundall local damping 0.2, dt 2e-6 s.
bondem runs the same geometry, loading and time step with the YADE live-bond values as
constants (k_n = 1.15e5 N/m, k_t = 0.5 k_n, k_r = 0.15 N m/rad; YADE's vary by ±20 % with the
radii) and YADE's per-bond strengths a_n = a_s = 1e5 Pa · min(R1, R2)², with bondem's
"Thresholds" criterion (YADE's adds f_n tan φ to the shear strength and never breaks in
bending). Broken bonds become Coulomb contacts (μ = 0.5).

YADE's reference (RESULTS.md, same machine type, 1 core): 28 000 steps in 165-170 s, i.e.
1.65e6-1.70e6 particle-steps/s, ~300 ns per interaction-step. Ratios are only meaningful
against a YADE run on the same machine; the figure is printed for orientation.

Usage: python benchmarks/bonded2d.py [--steps 28000] [--threads 1 2]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PEERS = (HERE.parent.parent / "shared" / "peers").resolve()
DATA = HERE / ".data"
YADE_PS = 1.65e6  # particle-steps/s of YADE 2023.02a on this case (RESULTS.md, rep1)
YADE_NS_PER_INTERACTION = 300.0


def packing() -> np.ndarray:
    DATA.mkdir(exist_ok=True)
    out = DATA / "bonded_10000"
    if not out.with_suffix(".txt").exists():
        subprocess.run([sys.executable, str(PEERS / "tools" / "gen_packing.py"), "--n", "10300",
                        "--width", "0.14", "--seed", "777", "--keep", "10000", "--order",
                        "deposition", "--out", str(out)], check=True, capture_output=True)
    return np.loadtxt(out.with_suffix(".txt"))


def build(threads: int):
    import bondem
    from bondem.bonds import layout as BL

    xyr = packing()
    grain = bondem.Material(density=2500.0, friction=0.5)
    smooth = bondem.Material(density=2500.0, friction=0.0)
    kn = 1.15e5
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=kn, kt=0.5 * kn), dt=2e-6,
                            local_damping=0.2, threads=threads)
    sim.add_particles(x=xyr[:, :2], radius=xyr[:, 2], material=grain)
    r = sim.particles.radius
    sim.particles.mass = 2500.0 * 4.0 / 3.0 * np.pi * r**3
    sim.particles.inertia = 0.4 * sim.particles.mass * r**2
    top = float((xyr[:, 1] + xyr[:, 2]).max())
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1), material=smooth))
    sim.add_wall(bondem.walls.Line(point=(0, top), normal=(0, -1), velocity=(0.0, -0.01),
                                   material=smooth))
    model = bondem.bonds.BondModel(
        law=bondem.bonds.LinearElastic(kn=kn, kt=0.5 * kn, kr=0.15),
        criterion=bondem.bonds.Thresholds(fn_c=1.0, ft_c=1.0))
    bonds = sim.bond_touching(model, gap=2e-9)
    b = sim.bonds
    rmin = np.minimum(r[b.i], r[b.j])
    b.par[:, BL.P_FN] = 1e5 * rmin**2  # YADE's a_n = a_s = cohesion × min(R)²
    b.par[:, BL.P_FT] = 1e5 * rmin**2
    width = float((xyr[:, 0] + xyr[:, 2]).max() - (xyr[:, 0] - xyr[:, 2]).min())
    return sim, len(bonds), top, width


def run(threads: int, steps: int, every: int) -> dict:
    sim, nb, top, width = build(threads)
    hist = []

    def record(s):
        hist.append((s.step, 0.01 * s.time / top, s.walls[1].force[1] / width,
                     int(np.sum(~s.bonds.intact)), time.perf_counter()))

    sim.run(10)  # compile / load the cache outside the timer
    t0 = time.perf_counter()
    sim.run(steps - 10, callback=record, every=every)
    wall = time.perf_counter() - t0
    h = np.array(hist)
    k = int(np.argmax(h[:, 2]))
    n = sim.particles.n
    # throughput of each chunk between callbacks, before the peak and after it (when many
    # bonds have broken: the broken ones are skipped by the bond pass, their pairs become
    # contacts): the post-peak figure should stay >= 90 % of the pre-peak one
    chunk = n * np.diff(h[:, 0]) / np.diff(h[:, 4])
    before = float(np.median(chunk[: max(k - 1, 1)]))
    after = float(np.median(chunk[k + 1:])) if k + 1 < len(chunk) else float("nan")
    return dict(code="bondem", threads=threads, n=n, bonds0=nb, steps=steps - 10,
                wall_s=wall, ps_per_s=n * (steps - 10) / wall,
                ns_per_bond_step=wall / ((steps - 10) * nb) * 1e9,
                ratio_vs_yade_reference=n * (steps - 10) / wall / YADE_PS,
                peak_force_per_width_N_per_m=float(h[k, 2]), peak_strain=float(h[k, 1]),
                broken_at_peak=int(h[k, 3]), broken_end=int(h[-1, 3]),
                ps_per_s_before_peak=before, ps_per_s_after_peak=after,
                after_over_before=after / before,
                modes=sim.bonds.counts_by_mode())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=28000)
    ap.add_argument("--every", type=int, default=500)
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    a = ap.parse_args(argv)
    for t in a.threads:
        print(json.dumps(run(t, a.steps, a.every)), flush=True)
    print(f"YADE reference: {YADE_PS:.3g} particle-steps/s, ~{YADE_NS_PER_INTERACTION:.0f} ns "
          "per interaction-step (RESULTS.md); peak F/W 39.8 N/m at strain 1.48e-3")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
