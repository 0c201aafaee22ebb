"""bonded3d: every touching pair of a 10 000-sphere packing bonded, compressed between two
plates; bondem's 3D bond beside YADE's CohFrictMat, side by side in one run, same case.

The case (issue 33, "Speed"): the settled pile of ``settle3d.py`` (``peers3d/gen_packing3d.py``,
radii U[0.8, 1.2] mm, 2500 kg/m³) cropped to the ``--n`` ≈ 10 300 target (10 238 spheres,
``gen_packing3d.tile``), every pair with d < ``DETECT`` (R1 + R2) bonded (about 20 470
bonds: the overlapping pairs of the pile and those within 1e-6 of touching), unbreakable,
without dashpots (YADE's have none); a
frictionless plane under the lowest sphere (z = min(z - r)), fixed, and one on the highest
(z = max(z + r)), moving down at ``VEL`` = 0.01 m/s; free sides, no gravity, Cundall local
damping 0.2, dt = 0.5 × YADE's PWaveTimeStep = 0.5 R_min / sqrt(E/ρ) = 2.0 µs in both codes.
Contacts made after bonding (none break; a few between unbonded neighbours, and the two
plates) are linear frictional springs.

YADE (``peers3d/bonded3d_yade.py``, one thread, ``yade -x -n -j1``): CohFrictMat(young=E,
poisson=ν, alphaKr, alphaKtw, normalCohesion = shearCohesion = 1e30 Pa, momentRotationLaw)
with Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True) and
Law2_ScGeom6D_CohFrictPhys_CohesionMoment; interactionDetectionFactor = aabbEnlargeFactor =
``DETECT`` at the bonding step, then reset (-1: none), as YADE users do. The bonding step
runs with the integrator off and sets each bond's unp to its penetration, so YADE's bonds
start unstressed as bondem's do (its Fn = kn (un - unp); unp = 0 would pre-load the
overlaps of the pile).

The stiffness correspondence (YADE's Ip2_CohFrictMat_CohFrictMat_CohFrictPhys, one material
of Young's modulus E, Poisson ratio ν, alphaKr, alphaKtw; R1, R2 the radii):

=========================  =================================  ===========================
YADE CohFrictPhys           formula                            bondem 3D bond (bond3d.md)
=========================  =================================  ===========================
kn [N/m]                    2 E R1 R2 / (R1 + R2)               k_n: N = k_n δn
ks [N/m]                    ν kn                                k_t: T = k_t δt
kr [N m/rad]                R1 R2 ks alphaKr                    k_b: M_b = k_b φ_b
ktw [N m/rad]               R1 R2 ks alphaKtw                   k_tw: M_t = k_tw φ_t
=========================  =================================  ===========================

E = 1e8 Pa, ν = 0.5, alphaKr = alphaKtw = 2 (YADE's defaults): kn = 1.0e5 N/m, ks = 5e4 N/m,
kr = ktw = 0.1 N m/rad for two 1 mm spheres. bondem's bonds get exactly YADE's per-pair values
(written into ``sim.bonds.par``'s P_KN .. P_KTW columns after bonding; ``--constant`` uses the
mean pair's for every bond instead, ±20 % off YADE's with these radii). The two laws are the
same to first order in the displacements: YADE's shear force is incremental (rotated with the
contact), its moments are the total-angle ScGeom6D bending and twist of the same relative
rotation ΔQ1 ΔQ2ᵀ (bondem's φ_b, φ_t; YADE applies them as plain couples, bondem through the
log's Jacobian, the same to first order) and its shear lever arms are R1, R2 (ScGeom's
avoidGranularRatcheting) where bondem's are ℓ_i = R_i + g/2 (|g| <= 1.3 µm here).
Contacts after bonding: YADE's sphere-sphere CohFrictPhys (kn, ks per pair, tan φ = 0.5, no
moments once uncohesive) and sphere-plate FrictPhys (kn = E R, tan φ = 0); bondem's
``Linear(kn, kt = ν kn)`` with kn = E × the mean radius of the two spheres the plates touch at
the start (the plates carry the load), μ = 0.5 on spheres, 0 on the plates. The
run ends with the top plate's force and the kinetic energy of both codes at the same steps:
the same physics, up to the first-order differences above and the plates' contact stiffness.

Timing: after ``--warm`` steps, ``--steps`` (bondem) and ``--yade-steps`` (YADE) timed steps;
YADE's cost per *real* interaction-step (RESULTS.md's convention: bonds, new contacts and plate
contacts, the mean of the samples; its InteractionLoop also visits the collider's potential
pairs, printed as "listed") and per bond-step, bondem's per bond-step (the whole step: bond
pass, contacts, integration, plates). The machine's load average is printed with every run,
and cpu_frac (CPU time / (wall time × threads) of the window): well below 1, other jobs took
the cores and the row is not a measurement; each row keeps its fastest of ``--repeats``.
YADE's collider is set for this case: targetInterv = -1 (YADE's default, 100, sizes each
sweep from the body's velocity at the last collider run: a sample starting at rest gets
near-zero sweeps and the collider, about 13 ms a run here, then runs at ~70 % of the steps)
and verletDist = 0.1 R_min (YADE's default 0.5 R_min lists 115 000 potential pairs instead
of 50 000 for the InteractionLoop to visit): the collider runs twice in a run of 400 steps
(the bonding step included). ``--yade-verlet -0.5 --yade-target-interv 100`` gives YADE's defaults.

``--failure`` adds the throughput after failure (issue 33: >= 90 % of before): the loaded
sample with its bonds broken against the intact one at the same stage (``run_failure``).

Usage: python benchmarks/bonded3d.py [--n 10300] [--steps 1000] [--yade-steps 300]
       [--warm 100] [--sample 100] [--threads 1 2] [--repeats 2] [--constant] [--failure]
       [--no-yade] [--no-bondem] [--yade-verlet -0.1] [--yade-target-interv -1]
       [--json rows.json]
"""

from __future__ import annotations

import argparse
import json
import math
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
PEERS3D = HERE / "peers3d"
DATA = HERE / ".data"
E, NU, ALPHA_KR, ALPHA_KTW = 1.0e8, 0.5, 2.0, 2.0  # [Pa], [-], [-], [-]
RHO, MU, VEL, DAMPING = 2500.0, 0.5, 0.01, 0.2  # [kg/m³], [-], [m/s], [-]
DETECT = 1.0 + 1e-6  # YADE's interactionDetectionFactor at the bonding step [-]
DTFAC = 0.5  # dt = DTFAC × PWaveTimeStep [-]
COHESION = 1e30  # YADE normalCohesion = shearCohesion [Pa]: nothing breaks
ENV1 = os.environ | {"OMP_NUM_THREADS": "1"}
sys.path.insert(0, str(PEERS3D))
sys.path.insert(0, str(HERE))
import gen_packing3d as gen  # noqa: E402


def load1() -> float:
    """The 1-minute load average [-]."""
    return float(Path("/proc/loadavg").read_text().split()[0])


def packing(n: int) -> Path:
    """The bonded sample's packing file (``gen_packing3d`` format): the settle3d pile
    (made once, ``settle3d.packing``) cropped to about ``n`` spheres."""
    out = DATA / f"bonded3d_{n}"
    if not out.with_suffix(".txt").exists():
        import settle3d

        stem, width = settle3d.packing("settled")
        pile, side = gen.tile(np.loadtxt(stem.with_suffix(".txt")), width, n)
        gen.write(str(out), pile, side, dict(n=len(pile), width=side, source=stem.name))
    return out


def yade_stiffness(r1: np.ndarray, r2: np.ndarray) -> tuple[np.ndarray, ...]:
    """YADE's CohFrictPhys (kn [N/m], ks [N/m], kr [N m/rad], ktw [N m/rad]) of one material
    (Ip2_CohFrictMat_CohFrictMat_CohFrictPhys: harmonic means of E R, ks = ν kn)."""
    kn = 2.0 * E * r1 * r2 / (r1 + r2)
    ks = NU * kn
    return kn, ks, r1 * r2 * ks * ALPHA_KR, r1 * r2 * ks * ALPHA_KTW


def time_step(radius: np.ndarray) -> float:
    """dt [s] = DTFAC × YADE's PWaveTimeStep, min R / sqrt(E/ρ)."""
    return DTFAC * float(radius.min()) / math.sqrt(E / RHO)


def bonded_pairs(xyzr: np.ndarray) -> np.ndarray:
    """(k, 2) pairs i < j with d < DETECT (R_i + R_j): YADE's bonding criterion."""
    from scipy.spatial import cKDTree

    x, r = xyzr[:, :3], xyzr[:, 3]
    pairs = cKDTree(x).query_pairs(DETECT * 2.0 * r.max(), output_type="ndarray")
    d = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
    keep = d < DETECT * (r[pairs[:, 0]] + r[pairs[:, 1]])
    return pairs[keep]


# ---------------------------------------------------------------------------- YADE
def run_yade(stem: Path, dt: float, warm: int, steps: int, sample: int, verlet: float,
             interv: int) -> dict | None:
    yade = shutil.which("yade")
    if yade is None:
        return None
    var = dict(data=stem.with_suffix(".txt"), young=E, poisson=NU, alphakr=ALPHA_KR,
               alphaktw=ALPHA_KTW, coh=COHESION, mu=MU, vel=VEL, dt=repr(dt),
               damping=DAMPING, detect=repr(DETECT), nwarm=warm, nsteps=steps,
               nsample=sample, density=RHO, verlet=verlet, targetinterv=interv)
    with tempfile.TemporaryDirectory() as d:
        cmd = [yade, "-x", "-n", "-j1", str(PEERS3D / "bonded3d_yade.py"),
               *[f"{k}={v}" for k, v in var.items()], f"out={Path(d) / 'o'}"]
        l0 = load1()
        text = subprocess.run(cmd, check=True, env=ENV1, cwd=d, capture_output=True,
                              text=True).stdout
    res = json.loads(re.search(r"^BONDED3D_RESULT (.*)$", text, re.M).group(1))
    bond = json.loads(re.search(r"^YADE_BOND (.*)$", text, re.M).group(1))
    mine = yade_stiffness(np.array(bond["r1"]), np.array(bond["r2"]))
    got = [bond[k] for k in ("kn", "ks", "kr", "ktw")]
    # the correspondence of the docstring, checked on YADE's own first bond (round-off)
    res["stiffness_check_rel_err"] = max(abs(g - float(m)) / abs(g) for g, m in zip(
        got, mine, strict=True))
    if res["stiffness_check_rel_err"] > 1e-12:
        print(f"WARNING: YADE's bond {bond} differs from yade_stiffness {mine}")
    res.update(load1=l0, load1_end=load1(), ns_per_step_unit=res["ns_per_interaction_step"])
    return res


# ---------------------------------------------------------------------------- bondem
def build_bondem(xyzr: np.ndarray, pairs: np.ndarray, dt: float, threads: int,
                 constant: bool, criterion=None):
    """bondem's case; ``criterion``: the bonds' (None: unbreakable, as YADE's)."""
    import bondem
    from bondem.bonds import BondModel, LinearElastic, Unbreakable
    from bondem.spheres import PlaneWall, Simulation
    from bondem.spheres.bonds import layout as BL

    x, r = xyzr[:, :3], xyzr[:, 3]
    k_pair = yade_stiffness(r[pairs[:, 0]], r[pairs[:, 1]])
    kn, kt, kb, ktw = (float(k.mean()) for k in k_pair)
    grain = bondem.Material(density=RHO, friction=MU)
    smooth = bondem.Material(density=RHO, friction=0.0)
    # contacts: YADE's plate contacts have kn = E R (FrictPhys of a wall and a sphere of
    # radius R): the plates carry the load, so bondem's single contact kn is E × the mean
    # radius of the two spheres the plates touch at the start
    low, high = int(np.argmin(x[:, 2] - r)), int(np.argmax(x[:, 2] + r))
    kc = E * 0.5 * float(r[low] + r[high])
    sim = Simulation(bondem.contact.Linear(kn=kc, kt=NU * kc), dt=dt,
                     local_damping=DAMPING, threads=threads)
    sim.add_particles(x, r, material=grain)
    zbot, ztop = float((x[:, 2] - r).min()), float((x[:, 2] + r).max())
    sim.add_wall(PlaneWall((0.0, 0.0, zbot), (0.0, 0.0, 1.0), material=smooth))
    sim.add_wall(PlaneWall((0.0, 0.0, ztop), (0.0, 0.0, -1.0), velocity=(0.0, 0.0, -VEL),
                           material=smooth))
    # no bond dashpots (YADE's CohFrictPhys has none; the 4th positional argument of
    # LinearElastic is the damping ratio, which this call once received ktw as)
    sim.bond(pairs, BondModel(LinearElastic(kn, kt, kb, damping_ratio=0.0, ktw=ktw),
                              Unbreakable() if criterion is None else criterion))
    if not constant:  # YADE's per-pair stiffnesses, bond by bond
        par = sim.bonds.par
        for col, k in zip((BL.P_KN, BL.P_KT, BL.P_KB, BL.P_KTW), k_pair, strict=True):
            par[:, col] = k
        if not np.array_equal(sim.bonds.par[:, BL.P_KN], k_pair[0]):
            raise RuntimeError("sim.bonds.par is not writable in place: per-bond stiffness "
                               "not set (use --constant)")
    return sim, ztop - zbot


def run_failure(stem: Path, pairs: np.ndarray, dt: float, threads: int, warm: int,
                steps: int) -> dict:
    """Throughput after failure (issue 33: >= 90 % of before). Two copies of the case are
    loaded for ``warm + steps`` steps with bonds breakable in principle (per-DOF thresholds
    of 1e30 N, N m: never reached, the criterion code of ``Unbreakable``). Then one copy's
    strengths drop to 1e-9 N and 1e-12 N m and it runs 10 steps: every loaded bond breaks,
    the compressed ones hand over to contacts that carry their load (the contact law from
    where the bond stood). Both copies are then timed for ``steps`` steps, in turn by
    quarters: the intact sample and the failed one at the same stage of the same test."""
    from bondem.bonds import Thresholds

    xyzr = np.loadtxt(stem.with_suffix(".txt"))
    big = Thresholds(fn_c=1e30, fc_c=1e30, ft_c=1e30, m_c=1e30, mt_c=1e30)
    sims = [build_bondem(xyzr, pairs, dt, threads, False, big)[0] for _ in range(2)]
    for sim in sims:
        sim.run(warm + steps)
    failed = sims[1]
    failed.bonds.strength[:, :3] = 1e-9
    failed.bonds.strength[:, 3:] = 1e-12
    failed.run(10)
    row = dict(code="bondem-failure", threads=threads, n_spheres=failed.particles.n,
               n_interactions=len(pairs), steps=steps, preload_steps=warm + steps,
               intact_after_failure=int(np.sum(failed.bonds.intact)),
               contacts_intact=len(sims[0].contacts()["i"]),
               contacts_failed=len(failed.contacts()["i"]))
    wall = {"intact": 0.0, "failed": 0.0}
    for _ in range(4):  # in turn, a quarter of the steps each time: the machine's drift
        for key, sim in (("intact", sims[0]), ("failed", failed)):
            t0 = time.perf_counter()
            sim.run(steps // 4)
            wall[key] += time.perf_counter() - t0
    for key, w in wall.items():
        row[f"ps_per_s_{key}"] = failed.particles.n * 4 * (steps // 4) / w
    row["failed_over_intact"] = row["ps_per_s_failed"] / row["ps_per_s_intact"]
    row["seconds"] = row["n_spheres"] * steps / row["ps_per_s_failed"]
    return row


def run_bondem(stem: Path, pairs: np.ndarray, dt: float, threads: int, warm: int,
               steps: int, sample: int, constant: bool) -> dict:
    xyzr = np.loadtxt(stem.with_suffix(".txt"))
    sim, height = build_bondem(xyzr, pairs, dt, threads, constant)
    samples, marks = [], []  # marks: (callback entered, left) [s]

    def record(s):
        t_in = time.perf_counter()
        e = s.energy()
        samples.append([int(s.step), float(s.walls[1].force[2]),
                        -float(s.walls[0].force[2]), e["kinetic"]])
        marks.append((t_in, time.perf_counter()))

    sim.run(10)  # compile (or load the cache) outside the timer
    sim.run(warm - 10)
    record(sim)
    l0 = load1()
    marks[0] = (0.0, time.perf_counter())
    c0 = time.process_time()
    sim.run(steps, callback=record, every=sample)
    # CPU time of all the process's threads over the window's wall time × threads: < 1 when
    # the machine's other jobs took the cores
    cpu_frac = (time.process_time() - c0) / ((marks[-1][1] - marks[0][1]) * threads)
    # the stepping time only: the samples' energy() calls are left out
    chunk = [t_in - marks[k][1] for k, (t_in, _) in enumerate(marks[1:])]
    wall = float(sum(chunk))
    best = min(c / (b[0] - a[0]) for c, a, b in zip(chunk, samples[:-1], samples[1:],
                                                       strict=True))
    nb = len(pairs)
    n = sim.particles.n
    return dict(code="bondem", threads=threads, n_spheres=n, n_interactions=nb,
                n_bonds_end=int(np.sum(sim.bonds.intact)), steps=steps, warm_steps=warm,
                seconds=wall, ms_per_step=1e3 * wall / steps,
                best_chunk_ms_per_step=1e3 * best,
                ns_per_bond_step=wall / (steps * nb) * 1e9,
                ns_per_step_unit=wall / (steps * nb) * 1e9,
                contacts_end=len(sim.contacts()["i"]), dt=dt, constant_stiffness=constant,
                cpu_frac=cpu_frac,
                f_top=samples[-1][1], strain=VEL * sim.time / height, samples=samples,
                load1=l0, load1_end=load1())


# ---------------------------------------------------------------------------- main
def physics_table(yade: dict, bondem_row: dict) -> None:
    """Top plate force [N] and kinetic energy [J] of both codes at their common steps."""
    ys = {int(s[0]): s for s in yade["samples"]}
    common = [s for s in bondem_row["samples"] if int(s[0]) in ys]
    print("\nsame physics: top plate force [N] / kinetic energy [J] at the same steps")
    print("| step | YADE F_top | bondem F_top | ratio | YADE KE | bondem KE |")
    print("|---|---|---|---|---|---|")
    for s in common:
        y = ys[int(s[0])]
        ratio = s[1] / y[1] if y[1] else float("nan")
        print(f"| {int(s[0])} | {y[1]:.4g} | {s[1]:.4g} | {ratio:.3f} | {y[3]:.3g} | "
              f"{s[3]:.3g} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10300, help="target sphere count of the crop")
    ap.add_argument("--steps", type=int, default=1000, help="timed steps of bondem")
    ap.add_argument("--yade-steps", type=int, default=300, help="timed steps of YADE")
    ap.add_argument("--warm", type=int, default=100, help="steps before the timer (> 10)")
    ap.add_argument("--sample", type=int, default=100, help="steps between samples")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=2, help="runs of each row, in turn")
    ap.add_argument("--yade-verlet", type=float, default=-0.1,
                    help="YADE's InsertionSortCollider.verletDist (< 0: x min radius)")
    ap.add_argument("--yade-target-interv", type=int, default=-1,
                    help="YADE's InsertionSortCollider.targetInterv (YADE's default: 100)")
    ap.add_argument("--constant", action="store_true",
                    help="bondem: the mean pair's stiffnesses for every bond")
    ap.add_argument("--failure", action="store_true",
                    help="also bondem's throughput after failure: the loaded sample with its "
                         "bonds broken against the intact one at the same stage")
    ap.add_argument("--no-yade", action="store_true")
    ap.add_argument("--no-bondem", action="store_true")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    a = ap.parse_args(argv)
    stem = packing(a.n)
    xyzr = np.loadtxt(stem.with_suffix(".txt"))
    pairs = bonded_pairs(xyzr)
    dt = time_step(xyzr[:, 3])
    k = yade_stiffness(xyzr[pairs[:, 0], 3], xyzr[pairs[:, 1], 3])
    print(f"# {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}, load {load1():.2f}, "
          f"{len(xyzr)} spheres, {len(pairs)} bonds, dt {dt:.4g} s, mean kn {k[0].mean():.4g} "
          f"N/m, ks {k[1].mean():.4g} N/m, kr {k[2].mean():.4g}, ktw {k[3].mean():.4g} "
          "N m/rad", flush=True)
    best: dict[tuple, dict] = {}
    for _ in range(a.repeats):
        rows = []
        if not a.no_yade:
            rows.append((("yade", 1), run_yade(stem, dt, a.warm, a.yade_steps, a.sample,
                                               a.yade_verlet, a.yade_target_interv)))
        if not a.no_bondem:
            rows += [(("bondem", t), run_bondem(stem, pairs, dt, t, a.warm, a.steps,
                                                a.sample, a.constant))
                     for t in a.threads]
        if a.failure and not a.no_bondem:
            rows += [(("bondem-failure", t), run_failure(stem, pairs, dt, t, a.warm, a.steps))
                     for t in a.threads]
        for key, row in rows:
            if row is None:
                continue
            print(json.dumps({k_: v for k_, v in row.items() if k_ != "samples"}), flush=True)
            if key not in best or row["seconds"] / row["steps"] < (
                    best[key]["seconds"] / best[key]["steps"]):
                best[key] = row
    yad, b1 = best.get(("yade", 1)), best.get(("bondem", 1))
    if yad and yad["n_interactions"] != len(pairs):
        print(f"WARNING: YADE bonded {yad['n_interactions']} pairs, bondem {len(pairs)}")
    print("\n| code | threads | spheres | bonds | timed steps | ms/step | ns per interaction-step "
          "(YADE) / bond-step (bondem) | YADE / bondem | vs 1 thread | cpu_frac | load |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for key, r in best.items():
        if key[0] == "bondem-failure":
            continue
        vs_y = f"{yad['ns_per_step_unit'] / r['ns_per_step_unit']:.2f}" if yad else "-"
        vs_1 = (f"{b1['seconds'] / b1['steps'] / (r['seconds'] / r['steps']):.2f}"
                if key[0] == "bondem" and b1 else "-")
        print(f"| {r['code']} | {r['threads']} | {r['n_spheres']} | {r['n_interactions']} | "
              f"{r['steps']} | {r['ms_per_step']:.3g} | {r['ns_per_step_unit']:.0f} | {vs_y} "
              f"| {vs_1} | {r['cpu_frac']:.2f} | {r['load1']:.2f} |")
    if yad:
        print(f"(YADE: {yad['ns_per_bond_step']:.0f} ns per bond-step, "
              f"{yad['n_listed_pairs']:.0f} pairs visited by its InteractionLoop, "
              f"{yad['n_real_interactions']:.0f} real, cpu_frac {yad['cpu_frac']:.2f})")
    if yad and b1:
        physics_table(yad, b1)
    fail = [r for key, r in best.items() if key[0] == "bondem-failure"]
    if fail:
        print("\nthroughput after failure: the sample loaded for the run's steps, its bonds "
              "then broken (the compressed ones now contacts), against the intact sample at "
              "the same stage (particle-steps/s of the next timed steps)")
        print("| threads | bonds intact after failure | contacts intact / failed | ps/s intact "
              "| ps/s failed | failed / intact |")
        print("|---|---|---|---|---|---|")
        for r in fail:
            print(f"| {r['threads']} | {r['intact_after_failure']} of {r['n_interactions']} | "
                  f"{r['contacts_intact']} / {r['contacts_failed']} | {r['ps_per_s_intact']:.3g} "
                  f"| {r['ps_per_s_failed']:.3g} | {r['failed_over_intact']:.2f} |")
    print(f"# done {time.strftime('%H:%M:%S UTC', time.gmtime())}, load {load1():.2f}")
    if a.json:
        a.json.write_text(json.dumps(list(best.values()), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
