"""The laboratory tests in a periodic cell (no walls, ``bondem.periodic_cell``):
``periodic_biaxial`` and ``simple_shear``. ``lab`` delegates to these functions for the two tests.

The sample is compacted isotropically in the cell to ``sample.compaction_pressure``
(``preparation``, as ``generation.dense_cell``), bonded across the cell's sides like
inside, then consolidated by the cell's servo to σ_xx = σ_yy = -``loading.confining_stress``.
Loading:

* ``periodic_biaxial``: σ_xx held at -σ3 (the confining stress) by the servo, compression
  along y at ``loading.strain_rate`` (ramped over ``ramp_strain``), no shear;
* ``simple_shear``: σ_yy held at -σ_n (``confining_stress`` is the normal stress), shear
  rate γ̇ = ``strain_rate`` on xy, ε_xx = 0.

The cell's servo acts every ``loading.cell_control_every`` steps inside the run (on fixed
steps); the runner's control period only ramps the rate, switches the phases and tracks the
peak. Records (compression-positive like ``lab``): periodic_biaxial as biaxial (``axial_*``
σ1 = -σ_yy, ``lateral_stress`` σ3 = -σ_xx, ``deviator`` q, ``volumetric_strain``
ε_v = 1 - A/A0 of the cell area); simple_shear: ``axial_strain`` is the shear strain γ and
``axial_stress`` the shear stress τ = σ_xy (symmetric part), with ``normal_stress``
σ_n = -σ_yy, ``lateral_stress`` -σ_xx, ``stress_ratio`` τ/σ_n and ``volumetric_strain``.
Strains are measured from the start of loading (small-strain, from the cell's deformation
gradient).
"""

from __future__ import annotations

import math

import numpy as np

from .. import generation, measure
from ..materials import Material
from ..periodic_cell.control import StrainRate, Stress
from ..simulation import Simulation
from . import results
from .schema import Scenario

TESTS = ("periodic_biaxial", "simple_shear")
CONSOLIDATION_TOLERANCE = 0.02


def build(sc: Scenario, contact, bond_model, prepared) -> tuple[Simulation, dict]:
    """The compacted sample of ``prepared`` (``preparation.Prepared``) bonded in its cell,
    under consolidation."""
    packing, rng = prepared.packing, prepared.rng
    s = sc.sample
    grain = Material(density=s.density, friction=sc.contact.friction, name="grain")
    sim = Simulation(contact=contact, thickness=s.thickness,
                     local_damping=sc.loading.local_damping, safety=sc.loading.safety,
                     threads=sc.threads)
    sim.add_particles(x=packing.x, radius=packing.radius, material=grain)
    cell = sim.set_cell([[packing.box[1], 0.0], [0.0, packing.box[3]]])
    gap = sc.bond.gap_ratio * 2.0 * float(packing.radius.mean())
    generation.bond_packing(sim, bond_model, gap=gap,
                            weibull_modulus=sc.bond.weibull_modulus or None, rng=rng)
    target = Stress(-sc.loading.confining_stress)
    cell.control(xx=target, yy=target, every=sc.loading.cell_control_every)
    r = packing.radius
    lab = {"test": sc.test, "width0": packing.box[1], "height0": packing.box[3],
           "phase": "consolidation", "t_load": 0.0, "n_particles": packing.n,
           "n_bonds": len(sim.bonds), "compaction_pressure": packing.pressure,
           "compaction_steps": packing.steps, "porosity": packing.porosity,
           "coordination": packing.coordination, "mean_diameter": 2.0 * float(r.mean()),
           "max_diameter": 2.0 * float(r.max()), "F0": np.eye(2).ravel().tolist(),
           "area0": cell.area}
    return sim, lab


def _rate(sc: Scenario, lab: dict, steps: int, dt: float) -> float:
    """The loading rate [1/s] of the next control period, ramped from 0 over ramp_strain."""
    t_mid = lab["t_load"] + 0.5 * steps * dt
    t_ramp = sc.loading.ramp_strain / sc.loading.strain_rate
    return sc.loading.strain_rate * (min(1.0, t_mid / t_ramp) if t_ramp > 0 else 1.0)


def control(sim: Simulation, sc: Scenario, lab: dict, steps: int) -> None:
    """The loading rate of the next ``steps`` steps (the servo runs by itself)."""
    if lab["phase"] != "loading":
        return
    rate = _rate(sc, lab, steps, sim.dt)
    lab["t_load"] += steps * sim.dt
    comps = sim.cell.controller.components
    if sc.test == "periodic_biaxial":
        comps["yy"] = StrainRate(-rate)
    else:
        comps["xy"] = StrainRate(rate)
    sim.cell.controller.apply_rates(sim._cellv)


def consolidated(sim: Simulation, sc: Scenario, lab: dict) -> bool:
    s = sim.cell.stress()["total"]
    p = sc.loading.confining_stress
    return max(abs(-s[0, 0] / p - 1.0), abs(-s[1, 1] / p - 1.0)) < CONSOLIDATION_TOLERANCE


def start_loading(sim: Simulation, sc: Scenario, lab: dict) -> None:
    """Reference state and the loading's control (module doc)."""
    cell = sim.cell
    lab["phase"] = "loading"
    lab["t_load"] = 0.0
    lab["F0"] = cell.deformation_gradient.ravel().tolist()
    lab["area0"] = cell.area
    h = cell.h
    lab["width0"], lab["height0"] = float(h[0, 0]), float(h[1, 1])
    every = sc.loading.cell_control_every
    sigma = Stress(-sc.loading.confining_stress)
    if sc.test == "periodic_biaxial":
        cell.control(xx=sigma, yy=StrainRate(0.0), xy=StrainRate(0.0), every=every)
    else:
        cell.control(xx=StrainRate(0.0), yy=sigma, xy=StrainRate(0.0), every=every)


def _strain(sim: Simulation, lab: dict) -> np.ndarray:
    """Small strain since the start of loading (tension-positive, xy: half the shear)."""
    f = sim.cell.deformation_gradient @ np.linalg.inv(np.reshape(lab["F0"], (2, 2)))
    return 0.5 * (f + f.T) - np.eye(2)


def axial(sim: Simulation, sc: Scenario, lab: dict) -> dict[str, float]:
    """The cell's measures (the same in history rows and in the tracking): module doc."""
    s = sim.cell.stress()["total"]
    e = _strain(sim, lab)
    m = {"volumetric_strain": 1.0 - sim.cell.area / lab["area0"]}
    if sc.test == "periodic_biaxial":
        m["axial_strain"] = -float(e[1, 1])
        m["axial_stress"] = -float(s[1, 1])
        m["lateral_stress"] = -float(s[0, 0])
        m["lateral_strain"] = float(e[0, 0])
        m["deviator"] = m["axial_stress"] - m["lateral_stress"]
    else:
        m["axial_strain"] = 2.0 * float(e[0, 1])  # γ
        m["axial_stress"] = 0.5 * float(s[0, 1] + s[1, 0])  # τ
        m["normal_stress"] = -float(s[1, 1])
        m["lateral_stress"] = -float(s[0, 0])  # σ_xx: with σ_n and τ, the principal stresses
        m["stress_ratio"] = m["axial_stress"] / m["normal_stress"] \
            if m["normal_stress"] > 0 else math.nan
        m["lateral_strain"] = float(e[1, 1])
    m["broken"] = float(np.count_nonzero(~sim.bonds.intact)) if len(sim.bonds) else 0.0
    return m


def record(sim: Simulation, sc: Scenario, lab: dict, energy_keys) -> dict[str, float]:
    """One history row (module doc; the Love–Weber ``sxx, syy, sxy`` of the cell, total)."""
    row = {"step": float(sim.step), "time": sim.time}
    m = axial(sim, sc, lab)
    keys = ("lateral_stress", "lateral_strain", "deviator", "volumetric_strain") \
        if sc.test == "periodic_biaxial" else ("normal_stress", "stress_ratio",
                                               "lateral_strain", "volumetric_strain")
    for key in ("axial_strain", "axial_stress", *keys):
        row[key] = m[key]
    s = sim.cell.stress()
    row["sxx"], row["syy"] = float(s["total"][0, 0]), float(s["total"][1, 1])
    row["sxy"] = float(0.5 * (s["total"][0, 1] + s["total"][1, 0]))
    row["sxx_kinetic"], row["syy_kinetic"] = float(s["kinetic"][0, 0]), float(
        s["kinetic"][1, 1])
    results.bond_columns(sim, row)
    row["porosity"] = measure.porosity(sim)
    e = sim.energy()
    for key in energy_keys:
        row[f"energy_{key}"] = e[key]
    row["energy_work_cell"] = e["work_cell"]
    row.update(quasi_static(sim, sc, lab, row["axial_stress"]))
    return row


def quasi_static(sim: Simulation, sc: Scenario, lab: dict, stress: float) -> dict:
    """The unbalanced force ratio and the cell's inertial number (its fastest rate)."""
    return {"unbalanced_force_ratio": float(measure.unbalanced_force_ratio(sim)),
            "inertial_number": float(sim.cell.inertial_number())}
