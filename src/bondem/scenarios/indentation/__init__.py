"""The indentation (hardness) test: a rigid indenter pushed into a bonded sample that rests
on a base, then withdrawn. ``lab`` delegates to these functions for ``test = "indentation"``.

The sample (compacted between walls and bonded as for the other wall tests) rests on a
fixed base (``walls.Line``, friction ``indenter.base_friction``) between smooth fixed side
walls (``indenter.confined``; without them a small sample splits and spreads). The
indenter (``indenter.shape``) is a flat punch (``walls.Box`` of width w = ``indenter.size``,
sharp corners) or a circle (``walls.Circle`` of radius R = ``indenter.size``), of friction
``indenter.friction``, a rigid body driven kinematically with the contact law of walls. It
starts touching the sample's top at mid-width (zero overlap with the highest disk under it)
and moves down at v = ``loading.strain_rate`` × the sample height (ramped over
``loading.ramp_strain``) to the penetration h_max = ``indenter.depth``, then up at the same
speed (ramped again) until it carries no force: the test ends there.

Records: ``penetration`` h [m] (the indenter's displacement from first touch, positive
down), ``indenter_force`` F [N] (the sample's push on it, positive up), ``contact_length``
L [m] (the projected contact length: w for the punch, the chord 2 sqrt(2 R h − h²) for the
circle, Meyer's rule: neither pile-up nor sink-in is counted), ``axial_stress`` = F / (L t)
the mean contact pressure [Pa] and ``axial_strain`` = h / H (H the sample height).

Results (``results``, from the per-control-period series, independent of the outputs):
hardness H = F_max / (L t) [Pa] at the largest force F_max, L at that penetration; the
residual depth h_r (where the force vanished on unloading), the elastic recovery
(h_max − h_r) / h_max; the indenter's work W = ∫ F dh on loading, the work given back on
unloading W_e, their difference W − W_e (the irreversible work of the cycle) and how the
books split it (fracture: bond breaks and damage; friction; damping).
"""

from __future__ import annotations

import math

import numpy as np

from ... import measure
from ...materials import Material
from ...validation import BondemInputError
from ...walls import Box, Circle, Line
from .. import monitor
from ..results import bond_columns
from ..schema import Scenario

TESTS = ("indentation",)
DEFAULT_SIZE = 0.2  # the indenter's default width / radius [sample widths]
DEFAULT_DEPTH = 2.0  # the default largest penetration [mean disk diameters]
PUNCH_ASPECT = 0.5  # the punch's height / width (only its bottom face touches the sample)


def setup(sim, sc: Scenario, lab: dict) -> None:
    """Add the base and the indenter (touching the sample's top) to the bonded sample."""
    ind = sc.indenter
    p = sim.particles
    base = Material(density=sc.sample.density, friction=ind.base_friction, name="base")
    tip = Material(density=sc.sample.density, friction=ind.friction, name="indenter")
    sim.add_wall(Line(point=(0.0, lab["y0"]), normal=(0.0, 1.0), material=base))
    if ind.confined:  # smooth side walls, fixed: after the indenter (walls[1] is the indenter)
        side = Material(density=sc.sample.density, friction=0.0, name="side")
        sides = [Line(point=(lab["x0"], 0.0), normal=(1.0, 0.0), material=side),
                 Line(point=(lab["x0"] + lab["width0"], 0.0), normal=(-1.0, 0.0),
                      material=side)]
    else:
        sides = []
    size = ind.size or DEFAULT_SIZE * lab["width0"]
    if ind.shape == "flat" and size >= lab["width0"]:
        raise BondemInputError(f"indenter.size={size!r}: the flat punch must be narrower "
                               f"than the sample (width {lab['width0']:.6g} m)")
    xc = lab["x0"] + 0.5 * lab["width0"]
    if ind.shape == "flat":
        half = 0.5 * PUNCH_ASPECT * size
        body = Box(point=(xc, lab["y1"] + half + size), size=(size, 2.0 * half), material=tip)
    else:
        body = Circle(point=(xc, lab["y1"] + 2.0 * size), radius=size, material=tip)
    # down by the clearance until it touches: the vertical gap is never below the distance,
    # so each move keeps it above the sample (converges in a few moves)
    for _ in range(60):
        clearance = float((body.distance(p.x, p.radius) - p.radius).min())
        if clearance <= 1e-9 * lab["mean_diameter"]:
            break
        body.point[1] -= clearance
    sim.add_wall(body)
    for wall in sides:
        sim.add_wall(wall)
    lab.update({"indenter_shape": ind.shape, "indenter_size": size,
                "max_depth": ind.depth or DEFAULT_DEPTH * lab["mean_diameter"],
                "y_touch": float(body.point[1]), "t_unload": 0.0})


def _ramped(sc: Scenario, lab: dict, t: float) -> float:
    v = sc.loading.strain_rate * lab["height0"]
    t_ramp = sc.loading.ramp_strain / sc.loading.strain_rate
    return v * min(1.0, t / t_ramp) if t_ramp > 0 else v


def penetration(sim, lab: dict) -> float:
    """The indenter's displacement [m] from first touch, positive down."""
    return lab["y_touch"] - float(sim.walls[1].point[1])


def contact_length(lab: dict, h: float) -> float:
    """Projected contact length L [m] at penetration h (module docstring)."""
    if h <= 0.0:
        return 0.0
    if lab["indenter_shape"] == "flat":
        return lab["indenter_size"]
    r = lab["indenter_size"]
    return 2.0 * math.sqrt(max(2.0 * r * h - h * h, 0.0)) if h < r else 2.0 * r


def control(sim, sc: Scenario, lab: dict, steps: int) -> None:
    """The indenter's velocity for the next ``steps`` steps (down, then up)."""
    dt = sim.dt
    if lab["phase"] == "loading" and penetration(sim, lab) >= lab["max_depth"]:
        lab["phase"] = "unloading"
    if lab["phase"] == "loading":
        v = -_ramped(sc, lab, lab["t_load"] + 0.5 * steps * dt)
        lab["t_load"] += steps * dt
    else:
        v = _ramped(sc, lab, lab["t_unload"] + 0.5 * steps * dt)
        lab["t_unload"] += steps * dt
    sim.walls[1].set_velocity((0.0, v))


def axial(sim, sc: Scenario, lab: dict) -> dict[str, float]:
    """The boundary measures (module docstring); ``unloaded`` = 1 once the indenter,
    going up, carries no force: the end of the test."""
    h = penetration(sim, lab)
    force = float(sim.walls[1].force[1])
    length = contact_length(lab, h)
    m = {"axial_strain": h / lab["height0"],
         "axial_stress": force / (length * sim.thickness) if length > 0 else 0.0,
         "penetration": h, "indenter_force": force, "contact_length": length,
         "lateral_strain": 0.0,
         "broken": float(np.count_nonzero(~sim.bonds.intact)) if len(sim.bonds) else 0.0}
    m["unloaded"] = float(lab["phase"] == "unloading" and (force <= 0.0 or h <= 0.0))
    return m


def record(sim, sc: Scenario, lab: dict, energy_keys) -> dict[str, float]:
    """One row of the history (``axial`` and the common columns)."""
    row = {"step": float(sim.step), "time": sim.time}
    m = axial(sim, sc, lab)
    for key in ("axial_strain", "axial_stress", "penetration", "indenter_force",
                "contact_length"):
        row[key] = m[key]
    sig = measure.stress(sim)
    row["sxx"], row["syy"], row["sxy"] = float(sig[0, 0]), float(sig[1, 1]), float(sig[0, 1])
    bond_columns(sim, row)
    row["porosity"] = measure.porosity(sim)
    e = sim.energy()
    for key in energy_keys:
        row[f"energy_{key}"] = e[key]
    row.update(quasi_static(sim, sc, lab, row["axial_stress"]))
    return row


def quasi_static(sim, sc: Scenario, lab: dict, stress: float) -> dict:
    """The unbalanced force ratio and the inertial number at the indenter's pressure (its
    rate: the indenter speed over the sample height)."""
    return {"unbalanced_force_ratio": float(measure.unbalanced_force_ratio(sim)),
            "inertial_number": float(measure.inertial_number(
                sc.loading.strain_rate, lab["mean_diameter"], sc.sample.density,
                max(abs(stress), 1.0)))}


def results(sc: Scenario, mon: dict, lab: dict, energy: dict, breaks: dict) -> dict:
    """The hardness, the recovery and the works of the cycle (module docstring) from the
    per-control-period series ``monitor.series(mon)``; ``energy``: ``sim.energy()`` at
    the end (the split of the dissipation); ``breaks``: ``sim.breaks``."""
    c = monitor.series(mon)
    h, f = c["penetration"], c["indenter_force"]
    if len(h) < 2 or not np.isfinite(f).any():
        return {"hardness_Pa": None}
    k = int(np.nanargmax(f))
    h_max = float(np.nanmax(h))
    turn = int(np.nanargmax(h))
    dh = np.diff(h)
    mean_f = 0.5 * (f[1:] + f[:-1])
    loading = np.arange(len(dh)) < turn
    w_load = float(np.sum((mean_f * dh)[loading]))
    w_back = float(-np.sum((mean_f * dh)[~loading]))
    after = np.flatnonzero((np.arange(len(h)) > turn) & (f <= 0.0))
    h_res = float(h[after[0]]) if len(after) else None
    length = contact_length(lab, float(h[k]))
    fracture = energy.get("released_bond_breaks", 0.0) + energy.get(
        "dissipated_bond_damage", 0.0) + energy.get("dissipated_bond_plastic", 0.0)
    return {
        "hardness_Pa": float(f[k]) / (length * sc.sample.thickness) if length > 0 else None,
        "hardness_rule": "H = F_max / (L t): F_max the largest indenter force, L the "
                         "projected contact length at its penetration (flat punch: its "
                         "width; circle: the chord 2 sqrt(2 R h - h^2), Meyer), t the "
                         "thickness",
        "max_force_N": float(f[k]), "penetration_at_max_force_m": float(h[k]),
        "contact_length_at_max_force_m": length, "max_penetration_m": h_max,
        "residual_penetration_m": h_res,
        "elastic_recovery": (h_max - h_res) / h_max if h_res is not None and h_max > 0
        else None,
        "indenter_work_J": w_load, "recovered_work_J": w_back,
        "irreversible_work_J": w_load - w_back,
        "dissipation_J": {"fracture": fracture,
                          "friction": energy.get("dissipated_friction", 0.0)
                          + energy.get("dissipated_rolling", 0.0)
                          + energy.get("dissipated_plastic_contacts", 0.0),
                          "damping": energy.get("dissipated_local_damping", 0.0)
                          + energy.get("dissipated_damping", 0.0)
                          + energy.get("dissipated_bond_damping", 0.0),
                          "stored_at_end": energy.get("elastic", 0.0),
                          "kinetic_at_end": energy.get("kinetic", 0.0)},
        "broken_bonds_at_max_force_by_mode": dict(zip(*[
            a.tolist() for a in np.unique(breaks["mode"][breaks["step"] <= c["step"][k]]
                                          .astype(str), return_counts=True)], strict=True)),
    }
