"""What a scenario will cost, told before computing it (``bondem check``).

``machine(sc)`` refuses what this machine cannot run (more threads than numba has).
``estimate(sc)`` gives the number of disks (from the packing fraction the generator assumes),
the time step, the steps of each phase and an expected wall time:

* the time step is the engine's own rule (``Simulation.dt``) on a triangular lattice of the
  smallest disks, bonded with the scenario's bonds: the lightest, stiffest pairs of the
  sample, which set its step;
* compaction between walls: the radius growth from the initial solid fraction to the
  packing's at the servo's fastest rate (0.2 % a stage of 200 steps), times 1.2 for the
  relaxation (measured on the shipped scenarios: 1.1–1.3); in a periodic cell: the strain
  from that fraction at the servo's quasi-static rate cap;
* loading: up to ``(max_strain + ramp_strain / 2) / strain_rate`` (indentation: twice the
  depth over the height for max_strain; the test stops earlier
  when the sample fails); the biaxial consolidation adds up to ``CONSOLIDATION_STEPS``;
* wall time: these steps × disks × the cost of a disk-step measured here and now on that
  lattice (bonded for the loading, unbonded and touching for the compaction), with the
  scenario's threads; the compilation of a first run on a machine comes on top.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import generation
from ..generation.compaction import FAST_GROWTH, INITIAL_FRACTION, STAGE_STEPS
from ..materials import Material
from ..parallel import default_threads
from ..periodic_cell.control import QUASI_STATIC
from ..run_context import PARALLEL_MIN_PARTICLES
from ..simulation import Simulation
from ..validation import BondemInputError
from . import indentation
from . import lab as L
from . import preparation as P
from .runner import CONSOLIDATION_STEPS  # the biaxial consolidation's limit
from .schema import Scenario

RELAXATION = 1.2  # compaction steps over its growth phase (shipped scenarios: 1.1–1.3)
LATTICE = 40  # the calibration lattice is LATTICE × LATTICE disks


def machine(sc: Scenario) -> None:
    """Refuse a scenario this machine cannot run."""
    import numba

    most = int(numba.config.NUMBA_NUM_THREADS)
    if sc.threads is not None and sc.threads > most:
        raise BondemInputError(f"threads={sc.threads}: this machine runs numba with at most "
                               f"{most} threads (NUMBA_NUM_THREADS); give 1..{most} or leave "
                               "it out")


def _lattice(sc: Scenario, radius: float, bonded: bool, threads: int) -> Simulation:
    """A triangular lattice of disks of ``radius`` [m], touching (overlap 0.1 % of the
    radius, so the contacts carry load), bonded with the scenario's bonds if ``bonded``."""
    s = sc.sample
    a = 2.0 * radius * (1.0 - 1e-3)
    i, j = np.meshgrid(np.arange(LATTICE), np.arange(LATTICE))
    x = np.column_stack([(i + 0.5 * (j % 2)).ravel() * a,
                         (j * a * math.sqrt(3.0) / 2.0).ravel()])
    sim = Simulation(contact=L.compaction_model(sc), thickness=s.thickness,
                     local_damping=sc.loading.local_damping, safety=sc.loading.safety,
                     threads=threads)
    sim.add_particles(x=x, radius=np.full(len(x), radius),
                      material=Material(density=s.density, friction=sc.contact.friction))
    if bonded:
        sim.bond_touching(L.bond_model(sc), gap=0.01 * radius)
    return sim


def _cost(sim: Simulation, steps: int = 1000) -> float:
    """Wall time of one disk-step [s] (after one chunk that compiles or loads the kernels)."""
    sim.run(10)
    t0 = time.perf_counter()
    sim.run(steps)
    return (time.perf_counter() - t0) / (steps * sim.particles.n)


def estimate(sc: Scenario, measure: bool = True) -> dict:
    """The module's estimate for ``sc`` (``measure=False``: no wall time, nothing run)."""
    machine(sc)
    s, d = sc.sample, P.domain(sc)
    n = generation._disk_count(d["width"], d["height"], s.distribution, s.size_kwargs())
    rng = np.random.default_rng(sc.seed)
    r = generation.radii(n, s.distribution, rng, **s.size_kwargs())
    n_test = n
    if sc.test == "brazilian":  # the disc carved from the square, flats removed
        a = math.radians(sc.loading.arc_angle)
        n_test = int(n * (math.pi / 4 - (a - math.sin(a) * math.cos(a)) / 2))
    # the calibration runs with the threads the run would have (its small lattice would get
    # one by default)
    threads = sc.threads or default_threads(n_test, PARALLEL_MIN_PARTICLES)
    bonded = _lattice(sc, float(r.min()), bonded=True, threads=threads)
    dt = bonded.dt
    solid = float(np.sum(np.pi * r**2))
    fraction = solid / (d["width"] * d["height"])  # the packing's, about 0.82
    if d["kind"] == "cell":  # each side shrinks by sqrt of the area ratio at the rate cap
        strain = 0.5 * math.log(fraction / INITIAL_FRACTION)
        rate = QUASI_STATIC / (2.0 * float(r.mean())
                               * math.sqrt(s.density / s.compaction_pressure))
        compaction = int(strain / rate / dt)
    else:
        stages = 0.5 * math.log(fraction / INITIAL_FRACTION) / math.log1p(FAST_GROWTH)
        compaction = int(RELAXATION * stages * STAGE_STEPS)
    ld = sc.loading
    strain = ld.max_strain
    if sc.test == "indentation":  # down to the depth and back up, ramped twice
        depth = sc.indenter.depth or indentation.DEFAULT_DEPTH * 2.0 * float(r.mean())
        strain = 2.0 * depth / s.height + 0.5 * ld.ramp_strain
    loading = int((strain + 0.5 * ld.ramp_strain) / ld.strain_rate / dt) + 1
    consolidation = CONSOLIDATION_STEPS if sc.test in ("biaxial", "periodic_biaxial",
                                                       "simple_shear") else 0
    out = {"disks": n_test, "disks_compacted": n, "dt_s": dt, "compaction_steps": compaction,
           "consolidation_steps_at_most": consolidation,
           "loading_steps_at_most": loading,
           "threads": threads}
    if measure:
        c_bonded = _cost(bonded)
        c_loose = _cost(_lattice(sc, float(r.min()), bonded=False, threads=threads))
        out.update(ns_per_disk_step_bonded=1e9 * c_bonded,
                   ns_per_disk_step_unbonded=1e9 * c_loose,
                   wall_s_compaction=compaction * n * c_loose,
                   wall_s_at_most=(compaction * n * c_loose
                                   + (consolidation + loading) * n_test * c_bonded))
    return out


def inertial_number(sc: Scenario) -> dict:
    """The loading's inertial number I = ε̇ d sqrt(ρ/p) estimated before the run where the
    run's verdict (``summary.quasi_static``) finds it largest: at the start of the loading
    branch, p = the confining stress of a confined test, else ``LOADING_FROM`` (10 %) of the
    compaction pressure (the stress the sample was made at stands for its strength); d =
    2 sqrt(E[R²]) of the size distribution. ``too_fast`` when above the verdict's bound
    ``MAX_INERTIAL_NUMBER`` (a warning: the run's own verdict decides)."""
    from .summary import LOADING_FROM, MAX_INERTIAL_NUMBER

    s, ld = sc.sample, sc.loading
    confined = sc.test in ("biaxial", "periodic_biaxial", "simple_shear")
    p = (ld.confining_stress if confined and ld.confining_stress > 0
         else LOADING_FROM * s.compaction_pressure)
    d = 2.0 * math.sqrt(s.mean_disk_area() / math.pi)
    value = ld.strain_rate * d * math.sqrt(s.density / p)
    return {"inertial_number": value, "pressure_Pa": p, "bound": MAX_INERTIAL_NUMBER,
            "too_fast": value > MAX_INERTIAL_NUMBER}


def inertial_warning(sc: Scenario) -> str | None:
    """``bondem check``'s warning for a loading too fast to be quasi-static (else None)."""
    e = inertial_number(sc)
    if not e["too_fast"]:
        return None
    return (f"warning: loading.strain_rate = {sc.loading.strain_rate:g} /s gives an inertial "
            f"number of ~{e['inertial_number']:.2g} at {e['pressure_Pa']:.3g} Pa, above "
            f"{e['bound']:g}: the test would not be quasi-static (inertia carries load and the "
            "strength comes out too high); lower loading.strain_rate below "
            f"{sc.loading.strain_rate * e['bound'] / e['inertial_number']:.2g} /s")


def _duration(s: float) -> str:
    return f"{s:.0f} s" if s < 120 else (f"{s / 60:.0f} min" if s < 7200 else
                                          f"{s / 3600:.1f} h")


def text(e: dict) -> str:
    """``estimate``'s result as ``bondem check`` prints it."""
    lines = [f"  disks          ~{e['disks']}" + (f" (carved from {e['disks_compacted']})"
                                                  if e["disks"] != e["disks_compacted"]
                                                  else ""),
             f"  time step      {e['dt_s']:.3g} s",
             f"  compaction     ~{e['compaction_steps']:,} steps",
             f"  loading        up to {e['loading_steps_at_most']:,} steps (the test ends "
             "earlier when the sample fails)"]
    if e["consolidation_steps_at_most"]:
        lines.append(f"  consolidation  up to {e['consolidation_steps_at_most']:,} steps "
                     "(usually far fewer)")
    if "wall_s_at_most" in e:
        lines.append(f"  wall time      compaction ~{_duration(e['wall_s_compaction'])}, in "
                     f"all up to ~{_duration(e['wall_s_at_most'])} on {e['threads']} "
                     f"thread(s) ({e['ns_per_disk_step_bonded']:.0f} ns a bonded disk-step, "
                     f"{e['ns_per_disk_step_unbonded']:.0f} unbonded, measured now; a first "
                     "run also compiles, ~1 min)")
    return "\n".join(lines)
