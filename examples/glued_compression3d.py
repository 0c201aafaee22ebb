"""Example: a glued sample of spheres in uniaxial compression until it fails (3D).

The 3D analogue of ``glued_compression.py``, scripted from ``bondem.spheres`` directly:

1. a dense box of polydisperse spheres (radii uniform in [0.8, 1.2] mm, height twice the
   width), compacted without friction between six walls (``spheres.generation.dense_box``)
   to 1e5 Pa (contact forces ~ 0.4 N, the largest overlap under 1 % of a radius);
2. every pair closer than 5 % of the smallest radius bonded (``sim.bond_touching``) with
   the binder law ``LinearElastic.from_binder`` (a circular bridge of radius λ min(r1, r2),
   E = 1 GPa, ν = 0.25, λ = 0.5: k_n = E π r_b²/L, L = r1 + r2, about 3.9e5 N/m) and the
   criterion named on the command line; the strengths of every criterion come from one
   binder, σ_c = 2 MPa in tension and c = 2 MPa in shear, on the bridge of a 1 mm sphere
   (``criterion``);
3. compressed between two frictionless plane walls, the bottom one fixed, the top one moving
   down at v = ε̇ H0 (reached by a smooth ramp over the first 5e-4 of strain: a sudden
   start rings), the sides free, until the axial stress falls below ``stop_fraction`` (0.7)
   of its peak.

The axial stress is the top wall's force over the initial cross-section (compression
positive); the Love–Weber σ_zz of the sample (``spheres.measure.stress``, bonds included)
and the bottom wall's force are recorded beside it: in a quasi-static test the three agree.
It prints the peak stress and the strain at the peak, the broken bonds by mode, the energy
books (``sim.energy()``; the balance kinetic + elastic + dissipated - work over the work of
the walls) and writes the curve as CSV (atomically).

Run: python examples/glued_compression3d.py [--criterion NAME] [--spheres N] [--out DIR]
[--rate EPS_DOT] [--threads T]; NAME in tension, thresholds, elliptic, paraboloid (default),
linear_sum, beam, or all (every criterion on one packing). Writes DIR/curve_NAME.csv
(default DIR results/glued_compression3d).

Measured with ``python examples/glued_compression3d.py --criterion all --out
/tmp/gc3all`` on 2026-12-24, on a 2-core x86_64 VM (numba cache warm, one thread): 3 min
13 s in all, the packing 89 s (1994 spheres, porosity 0.405 of the box, 5999 bonds:
coordination 6.0), then per criterion (ε̇ = 1/s, dt = 6.75e-7 s)::

    criterion    peak [MPa]  strain at peak  broken (main modes)              balance  time
    tension        1.899       0.0207        2551 (all tension)               5.5e-4   44 s
    thresholds     0.608       0.0053         983 (mixed 550, bending 353)    1.1e-3   13 s
    elliptic       0.547       0.0048         812 (bending 509, mixed 182)    1.0e-3   10 s
    paraboloid     0.550       0.0049         753 (bending 451, mixed 212)    1.0e-3   11 s
    linear_sum     0.365       0.0032        1090 (mixed 680, bending 362)    1.4e-3    9 s
    beam           0.478       0.0042         780 (mixed 405, bending 353)    8.4e-4   14 s

(balance: kinetic + elastic + dissipated - work over the walls' work, at the end). What it
shows: the sample is linear elastic until close to the peak (E = 1.23e8 Pa with the
paraboloid, the first break at 0.55 of the peak strain, 129 bonds broken at the peak), then
fails brittly: the stress falls below 0.7 of the peak within a tenth of the peak strain more.
The bonds fail mostly in bending and in mixed modes (the bridge's bending strength
σ_c I/r_b is the weak one); the tension-only criterion, blind to shear and bending, holds
four times longer. At the bond level the linear sum is the most severe criterion for the
same strengths (the terms t_i <= 1 before failure: Σ t_i >= sqrt(Σ t_i²) >= max t_i and
Σ t_i >= Σ t_i², compression aside), and the sample follows. The top wall, the bottom
wall and the Love–Weber stress agree within 2 % of the peak while the bonds are intact
(quasi-static), and the energy books close to ~1e-3 of the work of the walls: O(dt²) while
intact (< 1e-7 on the test's 300 spheres), the rest a first-order error of the breaks
(halved at dt/2); the breaks release 11-14 % of that work, the bond dashpots 7-9 % (22 % with
tension only, the longest run).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

import bondem
from bondem.bonds import (
    Beam,
    BondModel,
    Elliptic,
    LinearElastic,
    LinearSum,
    Paraboloid,
    TensionOnly,
    Thresholds,
)
from bondem.bonds.criteria import Criterion
from bondem.materials import Material
from bondem.spheres import PlaneWall, Simulation
from bondem.spheres import generation as G
from bondem.spheres import measure as M

CRITERIA = ("tension", "thresholds", "elliptic", "paraboloid", "linear_sum", "beam")
DEFAULT_CRITERION = "paraboloid"
R_MIN, R_MAX = 0.8e-3, 1.2e-3  # sphere radii [m], uniform
R_REF = 1.0e-3  # the radius whose bridge sets the force strengths [m]
DENSITY = 2500.0  # [kg/m³]
ASPECT = 2.0  # height / width of the box [-]
PACKING_FRACTION = 0.55  # dense_box's guess [-]: sets the box for a number of spheres
COMPACTION_PRESSURE = 1e5  # [Pa]: contact forces ~ P (2R)² ≈ 0.4 N, overlaps ~ 1e-3 R
CONTACT_KN = 4e5  # contact stiffness [N/m], about the bonds' k_n
YOUNG, POISSON, WIDTH_RATIO = 1e9, 0.25, 0.5  # binder E [Pa], ν [-], λ = r_b/min(r) [-]
BOND_DAMPING = 0.1  # bond damping ratio ζ [-]
SIGMA_C, COHESION, FRICTION_ANGLE = 2e6, 2e6, 30.0  # binder strengths [Pa], [Pa], [deg]
COMPRESSIVE_RATIO = 8.0  # compressive / tensile strength of the binder [-]
GAP_RATIO = 0.05  # largest gap bonded / R_MIN [-]
GRAIN_FRICTION = 0.5  # [-] between spheres (broken bonds become frictional contacts)
DT_FACTOR = 0.2  # dt = DT_FACTOR sqrt(m_min / k_n,max) (see ``sample``)
RATE = 1.0  # default axial strain rate [1/s]


def criterion(name: str) -> Criterion:
    """The criterion ``name`` (one of ``CRITERIA``) with the strengths of one binder: the
    bridge of radius r_b = λ R_REF (A = π r_b², I = π r_b⁴/4, J = 2I) breaks in tension at
    F_n = σ_c A, in compression at 8 F_n, in shear at F_t = c A, in bending at
    M_b = σ_c I/r_b and in twist at M_t = c J/r_b (the beam's outer-fibre stresses);
    ``beam`` scales them per bond with its own radii (PFC's parallel bond, β̄ = 1, φ = 30°).
    """
    rb = WIDTH_RATIO * R_REF
    area, inertia = math.pi * rb**2, math.pi * rb**4 / 4.0
    fn, ft = SIGMA_C * area, COHESION * area
    mb, mt = SIGMA_C * inertia / rb, COHESION * 2.0 * inertia / rb
    if name == "tension":
        return TensionOnly(fn)
    if name == "thresholds":
        return Thresholds(fn_c=fn, fc_c=COMPRESSIVE_RATIO * fn, ft_c=ft, m_c=mb, mt_c=mt)
    if name == "elliptic":
        return Elliptic(fn_c=fn, fc_c=COMPRESSIVE_RATIO * fn, ft_c=ft, m_c=mb, mt_c=mt)
    if name == "paraboloid":
        return Paraboloid(fn, ft, mb, mt_c=mt)
    if name == "linear_sum":
        return LinearSum(fn, ft, mb, mt)
    if name == "beam":
        return Beam(SIGMA_C, COHESION, FRICTION_ANGLE, moment_factor=1.0,
                    radius_ratio=WIDTH_RATIO)
    raise bondem.BondemInputError(f"criterion={name!r}: expected one of {', '.join(CRITERIA)}")


def contact() -> bondem.contact.Linear:
    """The contact law (friction from the materials: grains 0.5, platens 0)."""
    return bondem.contact.Linear(kn=CONTACT_KN, damping_ratio=0.1)


def packing(spheres: int = 2000, seed: int = 1, threads: int | None = None
            ) -> G.SpherePacking:
    """A dense box of about ``spheres`` spheres (width w, height 2w, frictionless, compacted
    to 1e5 Pa): w³ ASPECT = spheres <V> / 0.55, <V> the mean sphere volume. (At 1e4 Pa
    the servo's balance criterion failed with 2000 spheres after 2000 stages.)"""
    mean_r3 = (R_MAX**4 - R_MIN**4) / (4.0 * (R_MAX - R_MIN))  # <R³> of U[R_MIN, R_MAX]
    volume = spheres * 4.0 / 3.0 * math.pi * mean_r3 / PACKING_FRACTION
    w = (volume / ASPECT) ** (1.0 / 3.0)
    return G.dense_box((w, w, ASPECT * w), "uniform", np.random.default_rng(seed),
                       contact=contact(), density=DENSITY, pressure=COMPACTION_PRESSURE,
                       threads=threads, rmin=R_MIN, rmax=R_MAX)


def bond_model(name: str = DEFAULT_CRITERION) -> BondModel:
    """The binder bond with the criterion ``name``."""
    law = LinearElastic.from_binder(YOUNG, POISSON, WIDTH_RATIO, damping_ratio=BOND_DAMPING)
    return BondModel(law, criterion(name))


def sample(pk: G.SpherePacking, name: str = DEFAULT_CRITERION, threads: int | None = None
           ) -> Simulation:
    """The glued sample of packing ``pk``: bonds of criterion ``name``, a fixed bottom wall
    and a top wall at the spheres' extreme surfaces (so no wall contact is pre-loaded),
    frictionless (platen material μ = 0).

    The time step: a sphere with Z bonds of stiffness k_n (k_t = 0.4 k_n, bending and
    twist) has ω² below a Gershgorin bound of order 2 Σ k / m ≈ 2 (Z <= 8) (1.4 k_n) / m,
    ω ≈ 5 sqrt(k_n/m); dt = 0.2 sqrt(m_min/k_n,max) keeps ω dt <= 1, inside velocity
    Verlet's limit 2 with the energy error O((ω dt)²) small (the default, 0.2 of the
    two-body ``critical_dt`` of the contacts and bonds, ignores the many bonds of a
    sphere); and at most half that two-body step."""
    grain = Material(density=DENSITY, friction=GRAIN_FRICTION, name="grain")
    platen = Material(density=DENSITY, friction=0.0, name="platen")
    sim = Simulation(contact(), threads=threads)
    sim.add_particles(pk.x, pk.radius, material=grain)
    sim.bond_touching(bond_model(name), gap=GAP_RATIO * R_MIN)
    p = sim.particles
    kn = LinearElastic.from_binder(YOUNG, POISSON, WIDTH_RATIO).stiffness3(R_MAX, R_MAX)[0]
    sim.dt = min(DT_FACTOR * math.sqrt(float(p.mass.min()) / float(kn)),
                 0.5 * sim.critical_dt())
    z_lo = float((p.x[:, 2] - p.radius).min())
    z_hi = float((p.x[:, 2] + p.radius).max())
    sim.add_wall(PlaneWall((0.0, 0.0, z_lo), (0.0, 0.0, 1.0), material=platen))
    sim.add_wall(PlaneWall((0.0, 0.0, z_hi), (0.0, 0.0, -1.0), material=platen))
    return sim


def cross_section(pk: G.SpherePacking) -> float:
    """The sample's initial cross-section [m²]: the compaction box's."""
    b = pk.box
    return (b[1] - b[0]) * (b[3] - b[2])


COLUMNS = ("step", "time_s", "axial_strain", "axial_stress_Pa", "bottom_stress_Pa",
           "love_weber_stress_Pa", "broken_bonds", "kinetic_J", "work_walls_J",
           "energy_balance_J")


def ramped_speed(t: float, speed: float, ramp_time: float) -> tuple[float, float, float]:
    """The top wall's velocity [m/s] at time ``t`` [s]: down, ramped up to ``speed`` [m/s]
    over ``ramp_time`` t_r [s] by the smooth step v (3τ² - 2τ³), τ = t/t_r (no jump of
    the acceleration; the wall travels v t_r/2 during the ramp, as with a linear ramp). A
    sudden start would launch a stress wave of amplitude ρ c v, ~2 % of the peak here,
    ringing for many crossings of the sample."""
    tau = min(t / ramp_time, 1.0)
    return (0.0, 0.0, -speed * tau * tau * (3.0 - 2.0 * tau))


def compress(sim: Simulation, area: float, rate: float = RATE, stop_fraction: float = 0.7,
             max_strain: float = 0.05, ramp_strain: float = 5e-4, every: int = 50,
             callback: Callable[[Simulation], object] | None = None) -> dict:
    """Move the top wall down at v = ``rate`` H0 [m/s] (``area`` [m²]: the cross-section;
    the speed ramped up smoothly until the strain is ``ramp_strain``, so at a time
    t >= t_r = 2 ramp_strain/rate the strain is rate (t - t_r/2)) until the axial stress
    falls below ``stop_fraction`` of its peak (after a break) or the strain reaches
    ``max_strain``, recording a row of ``COLUMNS`` every ``every`` steps (and calling
    ``callback(sim)`` after each); returns the curve (an array per column), the peak and
    the ramp time."""
    bottom, top = sim.walls
    h0 = float(top.point[2] - bottom.point[2])
    speed, ramp_time = rate * h0, 2.0 * ramp_strain / rate
    t0 = sim.time
    top.set_velocity(partial(ramped_speed, speed=speed, ramp_time=ramp_time) if ramp_time > 0
                     else (0.0, 0.0, -speed))
    rows = []
    peak, strain_at_peak = 0.0, 0.0
    while True:
        sim.run(every)
        if sim.time - t0 >= ramp_time:  # the same velocity, without a call per step
            top.set_velocity((0.0, 0.0, -speed))
        h = float(top.point[2] - bottom.point[2])
        strain = 1.0 - h / h0
        s_top = float(top.force[2]) / area
        s_bottom = -float(bottom.force[2]) / area
        s_lw = -float(M.stress(sim, volume=area * h)[2, 2])
        broken = int(np.sum(~sim.bonds.intact))
        e = sim.energy()
        rows.append((sim.step, sim.time, strain, s_top, s_bottom, s_lw, broken, e["kinetic"],
                     e["work_walls"], e["balance"]))
        if callback is not None:
            callback(sim)
        if s_top > peak:
            peak, strain_at_peak = s_top, strain
        if (broken and s_top < stop_fraction * peak) or strain >= max_strain:
            break
    curve = {c: np.array([r[k] for r in rows]) for k, c in enumerate(COLUMNS)}
    return {"curve": curve, "peak_stress_Pa": peak, "strain_at_peak": strain_at_peak,
            "height0": h0, "wall_speed": speed, "ramp_time": ramp_time}


def write_csv(path: Path, curve: dict) -> Path:
    """Write the curve's columns to ``path`` atomically (a temporary file in the same
    folder, then ``os.replace``: a reader never sees half a file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = np.column_stack([curve[c] for c in COLUMNS])
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            np.savetxt(f, data, delimiter=",", header=",".join(COLUMNS), comments="",
                       fmt="%.10g")
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
    return path


def run(name: str = DEFAULT_CRITERION, spheres: int = 2000, out: Path | None = None,
        rate: float = RATE, threads: int | None = None, seed: int = 1,
        pk: G.SpherePacking | None = None, **kw) -> dict:
    """Build (or take ``pk``), bond, compress; returns a summary (and writes
    ``out/curve_<name>.csv`` when ``out`` is given). ``kw``: ``compress``'s options."""
    t0 = time.perf_counter()
    pk = packing(spheres, seed, threads) if pk is None else pk
    t1 = time.perf_counter()
    sim = sample(pk, name, threads)
    res = compress(sim, cross_section(pk), rate, **kw)
    e = sim.energy()
    res.update(criterion=name, spheres=sim.particles.n, bonds=len(sim.bonds),
               broken_by_mode=sim.bonds.counts_by_mode(), energy=e,
               balance_rel=e["balance"] / e["work_walls"], steps=sim.step, dt=sim.dt,
               seconds_packing=t1 - t0, seconds_loading=time.perf_counter() - t1, sim=sim)
    if out is not None:
        res["csv"] = write_csv(Path(out) / f"curve_{name}.csv", res["curve"])
    return res


def report(res: dict) -> str:
    """The summary as text."""
    e = res["energy"]
    books = ", ".join(f"{k} {e[k]:.4g}" for k in (
        "work_walls", "kinetic", "elastic_bonds", "elastic", "dissipated_bond_damping",
        "released_bond_breaks", "dissipated"))
    modes = ", ".join(f"{k} {v}" for k, v in res["broken_by_mode"].items() if v)
    return (f"{res['criterion']}: {res['spheres']} spheres, {res['bonds']} bonds, "
            f"{res['steps']} steps of {res['dt']:.3g} s\n"
            f"  peak stress {res['peak_stress_Pa'] / 1e6:.4g} MPa at axial strain "
            f"{res['strain_at_peak']:.4g}\n"
            f"  broken bonds {sum(res['broken_by_mode'].values())}: {modes}\n"
            f"  energy [J]: {books}; balance {e['balance']:.3g} "
            f"({res['balance_rel']:.2e} of the walls' work)\n"
            f"  loading {res['seconds_loading']:.1f} s" + (f"; curve {res['csv']}"
                                                          if "csv" in res else ""))


def main(argv: list[str] | None = None) -> list[dict]:
    """The command line (module doc); ``--criterion all`` runs every criterion on one
    packing. Returns the summaries."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--criterion", default=DEFAULT_CRITERION, choices=(*CRITERIA, "all"))
    ap.add_argument("--spheres", type=int, default=2000, help="about this many spheres")
    ap.add_argument("--out", type=Path, default=Path("results/glued_compression3d"))
    ap.add_argument("--rate", type=float, default=RATE, help="axial strain rate [1/s]")
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    pk = packing(a.spheres, threads=a.threads)
    print(f"packing: {pk.n} spheres, porosity {pk.porosity:.3f}, "
          f"{time.perf_counter() - t0:.1f} s", flush=True)
    out = []
    for name in CRITERIA if a.criterion == "all" else (a.criterion,):
        res = run(name, out=a.out, rate=a.rate, threads=a.threads, pk=pk)
        print(report(res), flush=True)
        out.append(res)
    return out


if __name__ == "__main__":
    main(sys.argv[1:])
