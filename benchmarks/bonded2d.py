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
against a YADE run on the same machine: when ``yade`` is on the PATH (``apt-get install
yade``) it runs the peers' script (``../shared/peers/yade/bonded2d.py``, the arguments of
``run_peers.sh``) for the same number of steps, in turn with bondem's rows (``--repeats``
times: each row keeps its fastest run, so that a ratio compares both codes at their best on
this machine, whose speed drifts by tens of percent over minutes), and the ratios are
against that run; ``--no-yade`` skips it.

Usage: python benchmarks/bonded2d.py [--steps 28000] [--threads 1 2] [--repeats 1]
       [--no-yade]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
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


def run_yade(steps: int, every: int) -> dict | None:
    """The peers' YADE script on the same packing for ``steps`` steps (one core), or None
    without ``yade`` on the PATH."""
    yade = shutil.which("yade")
    if yade is None:
        return None
    packing()
    env = dict(os.environ, OMP_NUM_THREADS="1")
    with tempfile.TemporaryDirectory() as d:
        # run_peers.sh's arguments, the step count aside
        cmd = [yade, "-x", "-n", "-j1", str(PEERS / "yade" / "bonded2d.py"),
               f"data={DATA / 'bonded_10000.txt'}", "young=1e8", "kskn=0.5", "coh=1e5",
               "mu=0.5", "vel=0.01", "dtfac=0.5", "damping=0.2", f"maxsteps={steps}",
               f"nsample={every}", "stopfrac=0.5", "maxwall=1e9", f"out={Path(d) / 'o'}"]
        text = subprocess.run(cmd, check=True, env=env, cwd=d, capture_output=True,
                              text=True).stdout
    res = dict(kv.split("=") for kv in re.search(r"^RESULT (.*)$", text, re.M).group(1).split())
    n, done, wall = int(res["n"]), int(res["steps"]), float(res["wall_s"])
    return dict(code="yade-cohfrict", threads=1, n=n, bonds0=int(res["bonds0"]), steps=done,
                wall_s=wall, ps_per_s=n * done / wall, ms_per_step=float(res["ms_per_step"]),
                ns_per_bond_step=wall / (done * int(res["bonds0"])) * 1e9,
                broken_end=int(res["broken"]), peak_strain=float(res["peak_strain"]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=28000)
    ap.add_argument("--every", type=int, default=500)
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--repeats", type=int, default=1, help="runs of each row, in turn")
    ap.add_argument("--no-yade", action="store_true")
    a = ap.parse_args(argv)
    best: dict = {}
    for _ in range(a.repeats):  # the rows in turn, each keeping its fastest run
        rows = [] if a.no_yade else [("yade", lambda: run_yade(a.steps, a.every))]
        rows += [(t, lambda t=t: run(t, a.steps, a.every)) for t in a.threads]
        for key, job in rows:
            row = job()
            if row is None:
                continue
            print(json.dumps(row), flush=True)
            if key not in best or row["ps_per_s"] > best[key]["ps_per_s"]:
                best[key] = row
    yade = best.pop("yade", None)
    if yade is None:
        print(f"YADE reference: {YADE_PS:.3g} particle-steps/s, ~{YADE_NS_PER_INTERACTION:.0f} "
              "ns per interaction-step (RESULTS.md); peak F/W 39.8 N/m at strain 1.48e-3")
    else:
        print(f"YADE CohFrict, this run: {yade['ms_per_step']:.2f} ms/step, "
              f"{yade['ps_per_s']:.3g} particle-steps/s ({yade['steps']} steps)")
    one = best.get(1)
    for t, row in sorted(best.items()):
        vs = f", {row['ps_per_s'] / yade['ps_per_s']:.1f}× YADE" if yade else ""
        own = (f", {row['ps_per_s'] / one['ps_per_s']:.2f}× its 1 thread"
               if one is not None and t != 1 else "")
        print(f"bondem {t} thread(s): {1e3 * row['wall_s'] / row['steps']:.3f} ms/step, "
              f"{row['ns_per_bond_step']:.1f} ns per bond-step{vs}{own}; after the peak "
              f"{row['after_over_before']:.2f}× the throughput before it")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
