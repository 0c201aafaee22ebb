"""settle2d: bondem beside serial LAMMPS on the peers' case (../shared/peers).

~10 000 / ~40 000 polydisperse disks settling under gravity in a box, linear spring-dashpot +
Coulomb friction, the peers' parameters (tools/params.py), dt and skin. Prints particle-steps
per second (p-s/s) for bondem on 1 thread and on all cores and, when ``lmp`` is on the PATH,
for LAMMPS (gran/hooke/history, serial), with the ratios. Timings are only ever compared
within this one run.

Conventions matched: the peers use sphere masses (4/3 π r³ ρ) and inertia 2/5 m r²; bondem's
disks get exactly those masses and inertias here (set directly in the state arrays).
Damping: LAMMPS gran/hooke/history uses c = m* γn (restitution varies with the pair masses);
bondem uses the damping ratio ζ of the peers' mean pair for every pair (c = 2ζ sqrt(m* kn)),
with the normal force clipped at zero. Contact counts are printed to show both codes do the
same work.

This machine's speed drifts by tens of percent over minutes (shared virtual cores), so the
codes are run in turn ``--repeats`` times (LAMMPS, then bondem's rows, then again) and each
row keeps its fastest run: a ratio then compares both codes at their best, not one code in a
quiet minute with the other in a busy one.

Usage: python benchmarks/settle2d.py [--n 10000 40000] [--threads 1 2] [--no-lammps]
       [--repeats 2]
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
CASES = {10000: dict(width=0.2, seed=10000, steps=10000),
         40000: dict(width=0.8, seed=40000, steps=3000)}
SKIN = 0.0004
NWARM = 1000


def peer_params() -> dict[str, float]:
    out = subprocess.run([sys.executable, str(PEERS / "tools" / "params.py"), "--shell"],
                         capture_output=True, text=True, check=True).stdout
    params = dict(line.split("=") for line in out.split())
    p = {k: float(v) for k, v in params.items()}
    full = subprocess.run([sys.executable, str(PEERS / "tools" / "params.py")],
                          capture_output=True, text=True, check=True).stdout
    p["ZETA"] = float(re.search(r"ZETA\s+(\S+)", full).group(1))
    return p


def packing(n: int) -> Path:
    DATA.mkdir(exist_ok=True)
    c = CASES[n]
    out = DATA / f"settle_{n}"
    if not (out.with_suffix(".txt").exists() and out.with_suffix(".lmp").exists()):
        subprocess.run([sys.executable, str(PEERS / "tools" / "gen_packing.py"), "--n", str(n),
                        "--width", str(c["width"]), "--seed", str(c["seed"]), "--order",
                        "deposition", "--out", str(out)], check=True, capture_output=True)
    return out


def count_contacts(sim) -> int:
    return len(sim.contacts()["i"])


def run_bondem(n: int, threads: int, P: dict, steps: int, skin: float | None) -> dict:
    import bondem

    xyr = np.loadtxt(packing(n).with_suffix(".txt"))
    width = CASES[n]["width"]
    model = bondem.contact.Linear(kn=P["KN"], kt=P["KT"], friction=P["MU"],
                                  damping_ratio=P["ZETA"])
    sim = bondem.Simulation(contact=model, gravity=(0.0, -9.81), dt=P["DT"], skin=skin,
                            threads=threads)
    sim.add_particles(x=xyr[:, :2], radius=xyr[:, 2], density=2500.0)
    r = sim.particles.radius
    sim.particles.mass = 2500.0 * 4.0 / 3.0 * np.pi * r**3  # the peers' sphere mass
    sim.particles.inertia = 0.4 * sim.particles.mass * r**2
    for point, normal in (((0, 0), (0, 1)), ((0, 0), (1, 0)), ((width, 0), (-1, 0))):
        sim.add_wall(bondem.walls.Line(point=point, normal=normal))
    sim.run(NWARM)
    b0 = sim.n_rebuilds
    t0 = time.perf_counter()
    sim.run(steps)
    wall = time.perf_counter() - t0
    return dict(code="bondem", n=n, threads=threads, skin=sim.skin, steps=steps, wall_s=wall,
                ps_per_s=n * steps / wall, contacts=count_contacts(sim),
                rebuilds=sim.n_rebuilds - b0, ke=sim.energy()["kinetic"])


def run_lammps(n: int, P: dict, steps: int) -> dict | None:
    lmp = shutil.which("lmp")
    if lmp is None:
        return None
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "log.lammps"
        cmd = [lmp, "-in", str(PEERS / "lammps" / "settle2d.in"), "-log", str(log), "-screen",
               "none", "-var", "data", str(packing(n).with_suffix(".lmp")), "-var", "width",
               str(CASES[n]["width"]), "-var", "kn", str(P["KN"]), "-var", "kt", str(P["KT"]),
               "-var", "gn", str(P["GN"]), "-var", "eta", str(P["ETA"]), "-var", "mu",
               str(P["MU"]), "-var", "dt", str(P["DT"]), "-var", "skin", str(SKIN), "-var",
               "nwarm", str(NWARM), "-var", "nsteps", str(steps), "-var", "nsample",
               str(steps), "-var", "pair", "hooke", "-var", "out", str(Path(d) / "o")]
        subprocess.run(cmd, check=True, env=os.environ | {"OMP_NUM_THREADS": "1"}, cwd=d)
        text = log.read_text()
    loops = re.findall(r"Loop time of (\S+) on", text)
    wall = float(loops[-1])
    thermo = re.findall(r"^\s*(\d+)\s+\d+\s+(\S+)\s+(\S+)\s+(\S+)\s*$", text, re.M)
    contacts = float(thermo[-1][2]) if thermo else float("nan")
    return dict(code="lammps", n=n, threads=1, skin=SKIN, steps=steps, wall_s=wall,
                ps_per_s=n * steps / wall, contacts=contacts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[10000, 40000], choices=sorted(CASES))
    ap.add_argument("--threads", type=int, nargs="+", default=None)
    ap.add_argument("--steps", type=int, default=None, help="override the timed step count")
    ap.add_argument("--no-lammps", action="store_true")
    ap.add_argument("--skins", type=float, nargs="+", default=[SKIN, 0.0],
                    help="bondem Verlet skins [m]; 0 = bondem's default (a quarter of the "
                         "smallest radius); LAMMPS always uses the peers' 0.4 mm")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    ap.add_argument("--repeats", type=int, default=2, help="runs of each row, in turn")
    a = ap.parse_args(argv)
    import numba

    threads = a.threads or sorted({1, numba.config.NUMBA_NUM_THREADS})
    P = peer_params()
    rows = []
    for n in a.n:
        steps = a.steps or CASES[n]["steps"]
        best: dict[tuple, dict] = {}

        def keep(key, row, best=best):
            print(json.dumps(row), flush=True)
            if row and (key not in best or row["ps_per_s"] > best[key]["ps_per_s"]):
                best[key] = row

        for _ in range(a.repeats):
            if not a.no_lammps:
                lam = run_lammps(n, P, steps)
                if lam:
                    keep(("lammps",), lam)
            for skin in a.skins:
                for t in threads:
                    keep(("bondem", skin, t), run_bondem(n, t, P, steps, skin or None))
        lam = best.get(("lammps",))
        for key, row in best.items():
            if lam and key[0] == "bondem":
                row["ratio_vs_lammps"] = row["ps_per_s"] / lam["ps_per_s"]
            rows.append(row)
    print("\n| n | code | threads | skin [mm] | p-s/s | ratio vs LAMMPS | contacts |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        ratio = f"{r['ratio_vs_lammps']:.2f}" if "ratio_vs_lammps" in r else "-"
        print(f"| {r['n']} | {r['code']} | {r['threads']} | {1e3 * r['skin']:.2f} | "
              f"{r['ps_per_s']:.3g} | {ratio} | {r['contacts']:.0f} |")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
