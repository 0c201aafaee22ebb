"""settle3d: bondem's spheres beside serial LAMMPS and YADE, one run, the same case.

40 960 polydisperse spheres (radii U[0.8, 1.2] mm, 2500 kg/m³) settling under gravity in a
box of five plane walls (``peers3d/gen_packing3d.py``: body-centred layers let fall and
settle once, then at rest: every code starts from the same file), linear spring-dashpot +
Coulomb friction with a tangential spring, no rolling resistance, the 2D peers' parameters
(``../shared/peers/tools/params.py``, the same formulas here): kn = 3000 N/m, kt = kn/2,
μ = 0.5, normal restitution 0.5 for a mean pair, dt = 0.1 dt_crit = 5.98 µs, skin 0.4 mm,
g = 9.81 m/s² along -z.

The damping of each code, as near as each allows: bondem ``Linear(damping_coefficient=η)``,
YADE ``ViscElMat`` (cn = η: the same constant dashpot, clipped at f_n >= 0 as bondem) and
LAMMPS ``pair gran/hooke/history`` (the issue's style: F = m* γn v_n, γn = η / m*_mean: the
same dashpot for a mean pair, mass-proportional otherwise; its walls use m* = m_i).
``--check`` runs the unsettled lattice of 2 560 spheres falling into the box for 8 000 steps
in the three codes (and in LAMMPS ``pair granular`` with the constant η, bondem's very law)
and compares the kinetic energy and the contact count every 1 000 steps: the physics check.

Prints particle-steps per second (p-s/s) of each code, bondem on 1 and 2 threads, the
ratios, and with ``--scaling`` bondem's cost per particle-step and memory per sphere (peak
RSS minus a baseline taken after the compilation and the input, each size in its own
process, as ``benchmarks/scaling.py``; the peak is reset at the baseline, ``rss_reset``)
on piles of 10⁴, 10⁵ and 10⁶ spheres (the settled pile tiled).
The machine's speed drifts (shared virtual cores): the codes run in turn ``--repeats``
times and each row keeps its fastest run; the load average is printed with every run.

Usage: python benchmarks/settle3d.py [--steps 2000] [--yade-steps 300] [--repeats 2]
       [--threads 1 2] [--check] [--scaling [--sizes 10000 100000 1000000]
       [--scaling-rounds 1]]
       [--no-lammps] [--no-yade] [--json rows.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PEERS3D = HERE / "peers3d"
DATA = HERE / ".data"
NX, NZ, SEED, SETTLE_STEPS = 64, 10, 3, 5000  # the 40 960-sphere pile
CHECK_NX, CHECK_STEPS = 16, 8000  # the physics check: 2 560 spheres falling
SKIN = 0.0004
NWARM = 200
SAMPLE = 1000
ENV1 = os.environ | {"OMP_NUM_THREADS": "1"}
sys.path.insert(0, str(PEERS3D))
import gen_packing3d as gen  # noqa: E402


def params() -> dict[str, float]:
    """The peers' settle parameters (``shared/peers/tools/params.py``'s formulas)."""
    kn, rho, e = 3000.0, gen.RHO, 0.5
    sphere = lambda r: rho * 4.0 / 3.0 * math.pi * r**3  # noqa: E731
    r3_mean = (gen.RMAX**4 - gen.RMIN**4) / (4.0 * (gen.RMAX - gen.RMIN))
    meff_mean = 0.5 * rho * 4.0 / 3.0 * math.pi * r3_mean
    zeta = -math.log(e) / math.sqrt(math.pi**2 + math.log(e) ** 2)
    eta = 2.0 * zeta * math.sqrt(meff_mean * kn)
    dt = 0.1 * 2.0 * math.sqrt(0.5 * sphere(gen.RMIN) / kn)
    return dict(KN=kn, KT=0.5 * kn, MU=0.5, ETA=eta, GN=eta / meff_mean, DT=dt, ZETA=zeta)


def packing(kind: str = "settled") -> tuple[Path, float]:
    """(path stem, box side [m]) of the settled pile or of the check's unsettled lattice."""
    DATA.mkdir(exist_ok=True)
    nx, steps = (NX, SETTLE_STEPS) if kind == "settled" else (CHECK_NX, 0)
    out = DATA / f"settle3d_{kind}_{nx}x{nx}x{NZ}"
    if not (out.with_suffix(".txt").exists() and out.with_suffix(".lmp").exists()):
        subprocess.run([sys.executable, str(PEERS3D / "gen_packing3d.py"), "--nx", str(nx),
                        "--nz", str(NZ), "--seed", str(SEED), "--steps", str(steps),
                        "--out", str(out)], check=True)
    return out, gen.box_width(nx)


def load1() -> float:
    return float(Path("/proc/loadavg").read_text().split()[0])


# ---------------------------------------------------------------------------- bondem
def build_bondem(xyzr: np.ndarray, width: float, P: dict, threads: int, skin: float | None):
    import bondem
    from bondem.spheres import PlaneWall, Simulation

    model = bondem.contact.Linear(kn=P["KN"], kt=P["KT"], friction=P["MU"],
                                  damping_coefficient=P["ETA"])
    sim = Simulation(model, gravity=(0.0, 0.0, -9.81), dt=P["DT"], skin=skin,
                     threads=threads)
    sim.add_particles(xyzr[:, :3], xyzr[:, 3], density=gen.RHO)
    for point, normal in (((0, 0, 0), (0, 0, 1)), ((0, 0, 0), (1, 0, 0)),
                          ((width, 0, 0), (-1, 0, 0)), ((0, 0, 0), (0, 1, 0)),
                          ((0, width, 0), (0, -1, 0))):
        sim.add_wall(PlaneWall(point, normal))
    return sim


def run_bondem(P: dict, steps: int, threads: int, skin: float | None, kind="settled",
               samples=False) -> dict:
    stem, width = packing(kind)
    sim = build_bondem(np.loadtxt(stem.with_suffix(".txt")), width, P, threads, skin)
    trace = []
    if samples:  # the check: from step 0, sampled
        for _ in range(steps // SAMPLE):
            sim.run(SAMPLE)
            trace.append((sim.step, sim.energy()["kinetic"], len(sim.contacts()["i"])))
        return dict(code="bondem", trace=trace)
    sim.run(NWARM)
    b0, l0 = sim.n_rebuilds, load1()
    t0 = time.perf_counter()
    sim.run(steps)
    wall = time.perf_counter() - t0
    n = sim.particles.n
    return dict(code="bondem", n=n, threads=threads, skin=sim.skin, steps=steps, wall_s=wall,
                ps_per_s=n * steps / wall, contacts=len(sim.contacts()["i"]),
                ke=sim.energy()["kinetic"], rebuilds=sim.n_rebuilds - b0, load1=l0)


# ---------------------------------------------------------------------------- LAMMPS
def run_lammps(P: dict, steps: int, pair="hooke", kind="settled", samples=False) -> dict | None:
    lmp = shutil.which("lmp")
    if lmp is None:
        return None
    stem, width = packing(kind)
    nwarm, nsample = (0, SAMPLE) if samples else (NWARM, steps)
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "log.lammps"
        var = dict(data=stem.with_suffix(".lmp"), width=width, kn=P["KN"], kt=P["KT"],
                   gn=P["GN"], eta=P["ETA"], mu=P["MU"], dt=P["DT"], skin=SKIN, nwarm=nwarm,
                   nsteps=steps, nsample=nsample, pair=pair, out=Path(d) / "o")
        cmd = [lmp, "-in", str(PEERS3D / "settle3d.in"), "-log", str(log), "-screen", "none"]
        for k, v in var.items():
            cmd += ["-var", k, str(v)]
        l0 = load1()
        subprocess.run(cmd, check=True, env=ENV1, cwd=d)
        text = log.read_text()
    timed = text.split("TIMED_RUN_START")[-1]
    wall = float(re.findall(r"Loop time of (\S+) on", timed)[0])
    thermo = re.findall(r"^\s*(\d+)\s+(\d+)\s+(\S+)\s+(\S+)\s*$", timed, re.M)
    n = int(thermo[-1][1])
    if samples:
        return dict(code=f"lammps-{pair}",
                    trace=[(int(s), float(k), float(c)) for s, _, k, c in thermo[1:]])
    builds = re.findall(r"Neighbor list builds = (\d+)", timed)
    return dict(code=f"lammps-{pair}", n=n, threads=1, skin=SKIN, steps=steps, wall_s=wall,
                ps_per_s=n * steps / wall, contacts=float(thermo[-1][3]),
                ke=float(thermo[-1][2]), rebuilds=int(builds[0]) if builds else -1, load1=l0)


# ---------------------------------------------------------------------------- YADE
def run_yade(P: dict, steps: int, law="viscel", kind="settled", samples=False) -> dict | None:
    yade = shutil.which("yade")
    if yade is None:
        return None
    stem, width = packing(kind)
    nwarm, nsample = (0, SAMPLE) if samples else (NWARM, steps)
    with tempfile.TemporaryDirectory() as d:
        var = dict(data=stem.with_suffix(".txt"), width=width, kn=P["KN"], kt=P["KT"],
                   eta=P["ETA"], mu=P["MU"], dt=P["DT"], nwarm=nwarm, nsteps=steps,
                   nsample=nsample, law=law, out=Path(d) / "o")
        cmd = [yade, "-x", "-n", "-j1", str(PEERS3D / "settle3d_yade.py"),
               *[f"{k}={v}" for k, v in var.items()]]
        l0 = load1()
        text = subprocess.run(cmd, check=True, env=ENV1, cwd=d, capture_output=True,
                              text=True).stdout
    if samples:
        trace = [(int(a), float(b), float(c)) for a, b, c in
                 re.findall(r"^SAMPLE step=(\d+) ke=(\S+) contacts=(\d+)", text, re.M)]
        return dict(code=f"yade-{law}", trace=trace[1:])
    res = dict(kv.split("=") for kv in re.search(r"^RESULT (.*)$", text, re.M).group(1).split())
    n, wall = int(res["n"]), float(res["wall_s"])
    return dict(code=f"yade-{law}", n=n, threads=1, skin=float("nan"), steps=steps,
                wall_s=wall, ps_per_s=n * steps / wall, contacts=float(res["contacts"]),
                ke=float(res["ke"]), rebuilds=int(res["collider_runs"]), load1=l0)


# ---------------------------------------------------------------------------- scaling
def _status_kb(key: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


def rss_reset() -> int:
    """The resident memory now [kB], with the peak reset to it (Linux: clear_refs 5), so
    the input's transient arrays do not mask the simulation's peak; without /proc, the
    peak so far (``resource``)."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return _status_kb("VmRSS")
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def rss_peak() -> int:
    """The peak resident memory [kB] since ``rss_reset``."""
    try:
        return _status_kb("VmHWM")
    except (OSError, KeyError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def scaling_child(n: int, P: dict, steps: int, chunks: int, threads: int) -> None:
    stem, width = packing("settled")
    xyzr = np.loadtxt(stem.with_suffix(".txt"))
    small, w_small = gen.tile(xyzr, width, 500)
    build_bondem(small, w_small, P, threads, SKIN).run(10)  # compiled before the baseline
    pile, side = gen.tile(xyzr, width, n)  # the input (the user's arrays): before
    del xyzr
    base_kb = rss_reset()
    sim = build_bondem(pile, side, P, threads, SKIN)
    sim.run(NWARM)
    wall = math.inf
    for _ in range(chunks):
        t0 = time.perf_counter()
        sim.run(steps)
        wall = min(wall, time.perf_counter() - t0)
    peak_kb = rss_peak()
    n = sim.particles.n
    print(json.dumps(dict(n=n, steps=steps, threads=threads,
                          ns_per_particle_step=wall / (n * steps) * 1e9,
                          bytes_per_sphere=(peak_kb - base_kb) * 1024 / n,
                          pairs_per_sphere=sim.n_pairs_listed / n,
                          contacts_per_sphere=len(sim.contacts()["i"]) / n,
                          load1=load1())))


def scaling(sizes, steps: int, chunks: int, threads: int, rounds: int = 1) -> list[dict]:
    """Each size in its own process, the sizes in turn ``rounds`` times; each size keeps
    its fastest round (the machine's speed drifts between the minutes the sizes take, so
    one pass can put a slow phase on one size only)."""
    best: dict[int, dict] = {}
    for _ in range(rounds):
        for n in sizes:
            out = subprocess.run([sys.executable, __file__, "--child", str(n), "--steps",
                                  str(steps), "--chunks", str(chunks), "--threads",
                                  str(threads)], capture_output=True, text=True, check=True)
            row = json.loads(out.stdout.strip().splitlines()[-1])
            print(json.dumps(row), flush=True)
            if n not in best or row["ns_per_particle_step"] < best[n]["ns_per_particle_step"]:
                best[n] = row
    return [best[n] for n in sizes]


# ---------------------------------------------------------------------------- main
def check(P: dict, no_lammps: bool, no_yade: bool) -> list[dict]:
    """The unsettled lattice falling: KE and contacts every SAMPLE steps in each code."""
    runs = [run_bondem(P, CHECK_STEPS, 1, SKIN, "lattice", samples=True)]
    if not no_lammps:
        runs += [run_lammps(P, CHECK_STEPS, p, "lattice", samples=True)
                 for p in ("hooke", "granular")]
    if not no_yade:
        runs.append(run_yade(P, CHECK_STEPS, "viscel", "lattice", samples=True))
    runs = [r for r in runs if r]
    print("\nphysics check: 2 560 spheres falling from the lattice; KE [J] / contacts")
    print("| step | " + " | ".join(r["code"] for r in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for k in range(len(runs[0]["trace"])):
        cells = [f"{r['trace'][k][1]:.4g} / {r['trace'][k][2]:.0f}" for r in runs]
        print(f"| {runs[0]['trace'][k][0]} | " + " | ".join(cells) + " |")
    return runs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="timed steps (bondem, LAMMPS)")
    ap.add_argument("--yade-steps", type=int, default=300, help="timed steps of YADE")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=2, help="runs of each row, in turn")
    ap.add_argument("--no-lammps", action="store_true")
    ap.add_argument("--no-yade", action="store_true")
    ap.add_argument("--yade-frict", action="store_true",
                    help="also time YADE's FrictMat/CundallStrack law")
    ap.add_argument("--check", action="store_true", help="the physics check (module doc)")
    ap.add_argument("--scaling", action="store_true", help="cost and memory vs size")
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--scaling-steps", type=int, default=200)
    ap.add_argument("--chunks", type=int, default=2)
    ap.add_argument("--scaling-rounds", type=int, default=1,
                    help="the sizes in turn this many times, each keeping its fastest")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    P = params()
    if a.child:
        scaling_child(a.child, P, a.steps, a.chunks, a.threads[0])
        return 0
    print(f"# {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}, load {load1():.2f}, "
          f"params {json.dumps(P)}", flush=True)
    out: dict = {}
    if a.check:
        out["check"] = check(P, a.no_lammps, a.no_yade)
    best: dict[tuple, dict] = {}
    for _ in range(a.repeats):
        rows = []
        if not a.no_lammps:
            rows.append((("lammps",), run_lammps(P, a.steps)))
        for t in a.threads:
            rows.append((("bondem", t), run_bondem(P, a.steps, t, SKIN)))
        if not a.no_yade:
            rows.append((("yade",), run_yade(P, a.yade_steps)))
            if a.yade_frict:
                rows.append((("yade-frict",), run_yade(P, a.yade_steps, "frict")))
        for key, row in rows:
            print(json.dumps(row), flush=True)
            if row and (key not in best or row["ps_per_s"] > best[key]["ps_per_s"]):
                best[key] = row
    lam, yad = best.get(("lammps",)), best.get(("yade",))
    b1 = best.get(("bondem", 1))
    print("\n| code | threads | timed steps | p-s/s | vs LAMMPS | vs YADE | vs 1 thread | "
          "contacts | KE [J] | rebuilds | load |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for key, r in best.items():
        ratio = [f"{r['ps_per_s'] / ref['ps_per_s']:.2f}" if ref else "-"
                 for ref in (lam, yad)]
        per_t = f"{r['ps_per_s'] / b1['ps_per_s']:.2f}" if key[0] == "bondem" and b1 else "-"
        print(f"| {r['code']} | {r['threads']} | {r['steps']} | {r['ps_per_s']:.3g} | "
              f"{ratio[0]} | {ratio[1]} | {per_t} | {r['contacts']:.0f} | {r['ke']:.3g} | "
              f"{r['rebuilds']} | {r['load1']:.2f} |")
    out["rows"] = list(best.values())
    if a.scaling:
        sc = scaling(a.sizes, a.scaling_steps, a.chunks, 1, a.scaling_rounds)
        ref = sc[0]["ns_per_particle_step"]
        print("\n| spheres | ns per particle-step | relative | bytes per sphere | "
              "listed pairs per sphere | contacts per sphere |")
        print("|---|---|---|---|---|---|")
        for r in sc:
            print(f"| {r['n']} | {r['ns_per_particle_step']:.1f} | "
                  f"{r['ns_per_particle_step'] / ref:.2f} | {r['bytes_per_sphere']:.0f} | "
                  f"{r['pairs_per_sphere']:.2f} | {r['contacts_per_sphere']:.2f} |")
        out["scaling"] = sc
    print(f"# done {time.strftime('%H:%M:%S UTC', time.gmtime())}, load {load1():.2f}")
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
