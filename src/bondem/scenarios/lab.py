"""The laboratory tests on a glued sample: how each is built, driven and measured.

Sign conventions of the records. Lab quantities are compression-positive, as geomechanics
reports them, except in the direct tension test: ``axial_strain`` > 0 shortens the sample in
compression tests (uniaxial, biaxial: ε1; Brazilian: the platen displacement over the
diameter D) and lengthens it in tension; ``axial_stress`` [Pa] is σ1 in the compression
tests (uniaxial, biaxial), the splitting tensile stress σ_t = 2F/(π D t) of the diametral
load F in the Brazilian test, and the (tension-positive) tensile stress in the direct tension
test. Biaxial: ``lateral_stress`` σ3 (compression-positive), the deviator
``deviator`` q = σ1 − σ3 and the volumetric strain ``volumetric_strain`` ε_v = 1 − A/A0 of
the area A between the walls (compression-positive: ε_v < 0 is dilation; ε_v = ε1 + ε3 −
ε1 ε3 with ε3 the lateral shortening). ``lateral_strain`` is extension-positive (the width's
relative change). The Love–Weber tensor ``sxx, syy, sxy`` is always tension-positive
(``bondem.measure``): a compressed sample has syy < 0.

Control: platens and grips move symmetrically at ± v/2 with v = ε̇ L0 (L0: the height, the
grips' distance, or the Brazilian diameter), the velocity ramped up linearly over
``ramp_strain``; it is set once per control period (``loading.control_every`` steps, on the
steps that are multiples of it, whatever the outputs). The Brazilian disc is flattened at
the top and bottom (half-angle α = ``loading.arc_angle``, the ISRM flattened disc); the
disks of each flat (one layer, at most one largest diameter deep, within the flat's width
2 (D/2) sin α) are the loading arcs: they move rigidly with the platens, glued to the disc by
their bonds, so the platen always bears on the whole flat (a flat wall on a ragged flat
bears on one disk and crushes it) and never loses the disc; the load F is the force the
disc exerts on them. The biaxial lateral walls are servo-controlled on the
confining stress (as in PFC and YADE), the wall velocity of each control period correcting
``servo_gain`` of the stress error with an estimate of the stiffness the wall sees: its
contacts (k_n each for a linear law, 1.5 f/δ for Hertz) in series with the sample (modulus
≈ k_n / t of the bonds), plus an integral term so the servo does not lag behind a sample
that dilates. The history records the lateral stress: the user sees how close to σ3 it
stayed. The tests in a periodic cell (``periodic_biaxial``, ``simple_shear``) are in
``cell_lab``: each function here hands them over.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import bonds as B
from .. import contact as C
from .. import generation, measure
from ..bonds import layout as BL
from ..materials import Material
from ..simulation import Simulation
from ..validation import BondemInputError
from ..walls import Line
from . import cell_lab, contact_match, indentation, preparation, results
from .schema import ContactLaw, Scenario

DEFAULT_DAMPING_RATIO = 0.1  # contacts of a scenario that sets neither ζ nor e
CONSOLIDATION_TOLERANCE = 0.02  # biaxial: |σ/σ3 - 1| below which loading starts
# integral share of the servo's correction per control period: a steady lag is closed in
# about 1/0.2 = 5 periods, slowly enough that the stiffness estimate (an upper bound: springs
# in series) cannot make the loop oscillate
SERVO_INTEGRAL = 0.2
CAP_DEPTH = 1.0  # Brazilian: depth of the loading arcs below the flat [largest diameters]
ENERGY_KEYS = ("kinetic", "elastic", "dissipated", "work", "balance")  # history columns


def contact_model(sc: Scenario, packing=None):
    """The contact law of the test of ``sc``. ``contact.match_hertz``: the linear law
    matched to Hertz on the compacted ``packing`` (``contact_match``; required then)."""
    c = sc.contact
    if c.match_hertz:
        if packing is None:
            raise BondemInputError("contact.match_hertz=true: k_n is matched on the compacted "
                                   "packing: give contact_model(sc, packing) (the compaction"
                                   "'s law is compaction_model(sc))")
        return contact_match.linear_law(sc, contact_match.match(sc, packing))
    return law_model(c)


def law_model(c: ContactLaw):
    """The contact model of the law keys ``c`` (``[contact]`` or
    ``[sample.compaction_contact]``); its friction comes from the materials (the grains'
    ``contact.friction``, the platens' ``loading.platen_friction``)."""
    if c.law == "hertz":
        return C.Hertz(young=c.young, poisson=c.poisson, restitution=c.restitution,
                       damping_ratio=c.damping_ratio, rolling_stiffness=c.rolling_stiffness,
                       rolling_friction=c.rolling_friction)
    zeta = DEFAULT_DAMPING_RATIO if c.damping_ratio is None and c.restitution is None \
        else c.damping_ratio
    if c.law == "luding":
        return C.Luding(k1=c.kn, k2=c.unloading_kn, kc=c.adhesion_kn, phi_f=c.plastic_limit,
                        kt=c.kt, damping_ratio=zeta, rolling_stiffness=c.rolling_stiffness,
                        rolling_friction=c.rolling_friction)
    return C.Linear(kn=c.kn, kt=c.kt, damping_ratio=zeta, restitution=c.restitution,
                    rolling_stiffness=c.rolling_stiffness, rolling_friction=c.rolling_friction)


def compaction_model(sc: Scenario):
    """The contact law the sample of ``sc`` is compacted with: ``[sample.compaction_contact]``
    when given, else the test's, or Hertz's for a ``contact.match_hertz`` scenario (the
    packing of its Hertz twin). (The compaction sets its friction to
    ``sample.compaction_friction`` in any case.)"""
    if sc.sample.compaction_contact is not None:
        return law_model(sc.sample.compaction_contact)
    return contact_model(contact_match.hertz_twin(sc) if sc.contact.match_hertz else sc)


def bond_model(sc: Scenario) -> B.BondModel:
    b = sc.bond
    if b.binder_young is not None:
        law = B.LinearElastic.from_binder(b.binder_young, b.binder_poisson, b.width_ratio,
                                          sc.sample.thickness, b.damping_ratio)
    else:
        law = B.LinearElastic(kn=b.kn, kt=b.kt, kr=b.kr, damping_ratio=b.damping_ratio)
    inf = math.inf
    crit = {"paraboloid": lambda: B.Paraboloid(b.fn_c, b.ft_c, b.m_c),
            "elliptic": lambda: B.Elliptic(b.fn_c, b.fc_c or inf, b.ft_c, b.m_c),
            "thresholds": lambda: B.Thresholds(b.fn_c, b.fc_c or inf, b.ft_c, b.m_c),
            "tension": lambda: B.TensionOnly(b.fn_c)}[b.criterion]()
    damage = None if b.damage is None else B.Damage(b.damage.softening_ratio, b.damage.law)
    plastic = None if b.plasticity is None else B.Plasticity(b.plasticity.hardening,
                                                             b.plasticity.ultimate)
    return B.BondModel(law=law, criterion=crit, damage=damage, plasticity=plastic,
                       rebond=b.rebond)


def build(sc: Scenario, prepared: preparation.Prepared | None = None
          ) -> tuple[Simulation, dict]:
    """Bond the compacted sample and set the test's boundaries. ``prepared``: the packing
    (``preparation.prepare``; compacted here when None). Returns the simulation and the test
    state (plain numbers, stored in checkpoints)."""
    if sc.test == "biaxial" and sc.loading.confining_stress <= 0:
        raise BondemInputError("loading.confining_stress=0: the biaxial test needs a "
                               "confining stress > 0 (use test='uniaxial' without one)")
    if prepared is None:
        prepared = preparation.prepare(sc, compaction_model(sc))
    matched = contact_match.match(sc, prepared.packing) if sc.contact.match_hertz else None
    contact = contact_model(sc) if matched is None else contact_match.linear_law(sc, matched)
    facts = {"packing_key": prepared.key, "reequilibrated": None}
    if preparation.needs_reequilibration(sc):  # another stiffness than the compaction's
        before = prepared.packing
        prepared = dataclasses.replace(prepared, packing=preparation.reequilibrate(
            sc, before, contact))
        facts["reequilibrated"] = {
            "why": "the test's contact stiffness differs from sample.compaction_contact's",
            "steps": prepared.packing.steps, "pressure_Pa": prepared.packing.pressure,
            "porosity_before": before.porosity, "porosity": prepared.packing.porosity}
    if sc.test in cell_lab.TESTS:
        sim, lab = cell_lab.build(sc, contact, bond_model(sc), prepared)
        if matched is not None:
            lab["contact_match"] = matched.report()
        return sim, {**lab, **facts}
    packing, rng = prepared.packing, prepared.rng
    s = sc.sample
    if sc.test == "brazilian":
        packing = generation.carve_disk(packing, flat_angle=sc.loading.arc_angle)
    grain = Material(density=s.density, friction=sc.contact.friction, name="grain")
    platen = Material(density=s.density, friction=sc.loading.platen_friction, name="platen")
    sim = Simulation(contact=contact, thickness=s.thickness,
                     local_damping=sc.loading.local_damping, safety=sc.loading.safety,
                     threads=sc.threads)
    sim.add_particles(x=packing.x, radius=packing.radius, material=grain)
    gap = sc.bond.gap_ratio * 2.0 * float(packing.radius.mean())
    generation.bond_packing(sim, bond_model(sc), gap=gap,
                            weibull_modulus=sc.bond.weibull_modulus or None, rng=rng)
    x, r = packing.x, packing.radius
    x0, x1 = float((x[:, 0] - r).min()), float((x[:, 0] + r).max())
    y0, y1 = float((x[:, 1] - r).min()), float((x[:, 1] + r).max())
    lab = {"test": sc.test, "width0": x1 - x0, "height0": y1 - y0, "phase": "loading",
           "t_load": 0.0, "n_particles": packing.n, "n_bonds": len(sim.bonds),
           "compaction_pressure": packing.pressure, "compaction_steps": packing.steps,
           "porosity": packing.porosity, "coordination": packing.coordination,
           "mean_diameter": 2.0 * float(r.mean()), "max_diameter": 2.0 * float(r.max()),
           "x0": x0, "y0": y0, "y1": y1}
    lab.update(facts)
    if matched is not None:
        lab["contact_match"] = matched.report()
    if sc.test == "tension":
        depth = sc.loading.grip_layers * 2.0 * float(r.max())
        bottom = np.flatnonzero(x[:, 1] - r < y0 + depth)
        top = np.flatnonzero(x[:, 1] + r > y1 - depth)
        sim.prescribe(bottom, velocity=(0.0, 0.0), omega=0.0)
        sim.prescribe(top, velocity=(0.0, 0.0), omega=0.0)
        lab["grip_bottom"] = bottom.tolist()
        lab["grip_top"] = top.tolist()
        lab["gauge0"] = float(x[top, 1].mean() - x[bottom, 1].mean())
        lab["grip_depth"] = depth
    elif sc.test == "brazilian":
        _loading_arcs(sim, sc, lab, packing)
    elif sc.test in indentation.TESTS:
        indentation.setup(sim, sc, lab)
    else:
        sim.add_wall(Line(point=(0.0, y0), normal=(0.0, 1.0), material=platen))
        sim.add_wall(Line(point=(0.0, y1), normal=(0.0, -1.0), material=platen))
        if sc.test == "biaxial":
            sim.add_wall(Line(point=(x0, 0.0), normal=(1.0, 0.0), material=platen))
            sim.add_wall(Line(point=(x1, 0.0), normal=(-1.0, 0.0), material=platen))
            lab["phase"] = "consolidation"
    return sim, lab


def _loading_arcs(sim: Simulation, sc: Scenario, lab: dict, packing) -> None:
    """Brazilian: the disks of the top and bottom flats move with the platens (rigidly)."""
    x, r = packing.x, packing.radius
    b = packing.box
    xc, yc, d = 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), b[1] - b[0]
    half = 0.5 * d * math.sin(math.radians(sc.loading.arc_angle))
    depth = CAP_DEPTH * 2.0 * float(r.max())
    inside = np.abs(x[:, 0] - xc) <= half
    top = np.flatnonzero(inside & (x[:, 1] + r >= float((x[:, 1] + r).max()) - depth))
    bottom = np.flatnonzero(inside & (x[:, 1] - r <= float((x[:, 1] - r).min()) + depth))
    if len(top) < 2 or len(bottom) < 2:
        raise BondemInputError(
            f"loading.arc_angle={sc.loading.arc_angle}: the loading arcs hold {len(top)} and "
            f"{len(bottom)} disks (at least 2 each); widen the arcs or use smaller disks")
    sim.prescribe(top, velocity=(0.0, 0.0), omega=0.0)
    sim.prescribe(bottom, velocity=(0.0, 0.0), omega=0.0)
    lab["grip_top"], lab["grip_bottom"] = top.tolist(), bottom.tolist()
    lab["gauge0"] = float(x[top, 1].mean() - x[bottom, 1].mean())
    lab["centre"] = [xc, yc]
    lab["diameter"] = d


def _grip_force(sim: Simulation, lab: dict) -> float:
    """Mean of the forces [N] the sample exerts on the top grip (+y) and the bottom grip
    (−y): > 0 when the sample pushes the grips (or loading arcs) apart."""
    f = sim.particles.force
    top, bot = np.asarray(lab["grip_top"]), np.asarray(lab["grip_bottom"])
    return 0.5 * float(f[top, 1].sum() - f[bot, 1].sum())


def _gauge(sim: Simulation, lab: dict) -> float:
    """Distance [m] between the mean heights of the top and bottom grips (loading arcs)."""
    x = sim.particles.x
    return float(x[np.asarray(lab["grip_top"]), 1].mean()
                 - x[np.asarray(lab["grip_bottom"]), 1].mean())


def platen_velocity(sc: Scenario, lab: dict, t_mid: float) -> float:
    """Relative velocity [m/s] of the platens (or grips), ramped from 0 over ramp_strain."""
    length0 = {"tension": lab.get("gauge0"), "brazilian": lab.get("diameter")}.get(
        sc.test) or lab["height0"]
    v = sc.loading.strain_rate * length0
    t_ramp = sc.loading.ramp_strain / sc.loading.strain_rate
    return v * min(1.0, t_mid / t_ramp) if t_ramp > 0 else v


def control(sim: Simulation, sc: Scenario, lab: dict, steps: int) -> None:
    """Set the boundary velocities for the next ``steps`` steps."""
    if sc.test in cell_lab.TESTS:
        return cell_lab.control(sim, sc, lab, steps)
    if sc.test in indentation.TESTS:
        return indentation.control(sim, sc, lab, steps)
    dt = sim.dt
    t_mid = lab["t_load"] + 0.5 * steps * dt
    if lab["phase"] == "consolidation":
        v = 0.0
    else:
        v = platen_velocity(sc, lab, t_mid)
        lab["t_load"] += steps * dt
    if sc.test in ("tension", "brazilian"):
        p = sim.particles
        sign = 1.0 if sc.test == "tension" else -1.0  # grips pulled apart, arcs pushed in
        p.v[np.asarray(lab["grip_bottom"]), 1] = -0.5 * sign * v
        p.v[np.asarray(lab["grip_top"]), 1] = 0.5 * sign * v
        return
    sim.walls[0].set_velocity((0.0, 0.5 * v))
    sim.walls[1].set_velocity((0.0, -0.5 * v))
    if sc.test == "biaxial":
        target = sc.loading.confining_stress
        period = steps * dt
        for w in (2, 3):
            sim.walls[w].set_velocity(_servo(sim, lab, w, target, period, sc))
        if lab["phase"] == "consolidation":  # isotropic: the platens follow the servo too
            vt = _servo(sim, lab, 1, target, period, sc)
            sim.walls[1].set_velocity(vt)
            sim.walls[0].set_velocity((0.0, 0.0))


def _servo(sim, lab, w, target, period, sc) -> tuple[float, float]:
    """Velocity of wall ``w`` (along its normal, towards the sample for a stress below
    target) that removes servo_gain of the stress error in one control period."""
    wall = sim.walls[w]
    dims = _dimensions(sim, lab)
    length = dims[1] if w in (2, 3) else dims[0]
    sigma = float(wall.force @ wall.normal) / (length * sim.thickness)
    sigma = abs(sigma)
    # the wall contacts in series with the sample: E ≈ k_n / t for bonded disks (k_n of the
    # bonds, else of the contacts), each wall compressing half the sample
    k_ref = float(np.median(sim.bonds.par[:, BL.P_KN])) if len(sim.bonds) else getattr(
        sim.contact, "kn", sc.contact.kn)
    across = dims[0] if w in (2, 3) else dims[1]
    k_sample = 2.0 * k_ref * length / across
    k = 1.0 / (1.0 / _wall_stiffness(sim, wall, sc) + 1.0 / k_sample)
    # proportional-integral in velocity form: the integral removes the lag behind a sample
    # that keeps dilating (a ramp disturbance), and the stiffness estimate's error
    e = sc.loading.servo_gain * (target - sigma) * length * sim.thickness / k
    integral = lab.setdefault("servo_integral", {})
    acc = integral.get(str(w), 0.0) + SERVO_INTEGRAL * e
    limit = 0.01 * lab["mean_diameter"]  # per period: the wall never jumps into the sample
    if abs(e + acc) <= limit:
        integral[str(w)] = acc  # anti-windup: the integral only grows while unclipped
    dx = float(np.clip(e + integral.get(str(w), 0.0), -limit, limit))
    return (dx / period * wall.normal[0], dx / period * wall.normal[1])


def _wall_stiffness(sim, wall, sc) -> float:
    """Tangent normal stiffness [N/m] of all contacts on ``wall`` (at least one contact's)."""
    p = sim.particles
    ov = p.radius - (p.x - wall.point) @ wall.normal
    touching = ov > 0
    if isinstance(sim.contact, C.Linear):  # a match_hertz scenario's k_n is computed
        return max(int(touching.sum()), 1) * sim.contact.kn
    if isinstance(sim.contact, C.Luding):  # the un/reloading slope k2, the stiffer (eq. 10)
        return max(int(touching.sum()), 1) * sim.contact.k2
    f = abs(float(wall.force @ wall.normal))
    if touching.sum() == 0 or f == 0.0:
        r = float(p.radius.mean())
        return 4.0 / 3.0 * sc.contact.young * math.sqrt(r * 1e-3 * r)  # 0.1 % overlap
    return 1.5 * f / float(ov[touching].mean())


def _dimensions(sim, lab) -> tuple[float, float]:
    """Current sample width and height [m] (between the walls when there are walls)."""
    if lab["test"] == "biaxial":
        w = sim.walls
        return float(w[3].point[0] - w[2].point[0]), float(w[1].point[1] - w[0].point[1])
    if lab["test"] == "tension":
        return lab["width0"], lab["height0"]
    if lab["test"] == "brazilian":  # the flats' distance follows the loading arcs
        return lab["width0"], lab["height0"] - (lab["gauge0"] - _gauge(sim, lab))
    return lab["width0"], float(sim.walls[1].point[1] - sim.walls[0].point[1])


def _lateral_width(sim) -> float:
    """Width [m] of the middle half (in height) of a sample with free sides: mean of the
    outermost 5 disks on each side, which smooths the ragged edge."""
    p = sim.particles
    y = p.x[:, 1]
    lo, hi = np.quantile(y, [0.25, 0.75])
    mid = (y > lo) & (y < hi)
    left = np.sort(p.x[mid, 0] - p.radius[mid])[:5]
    right = np.sort(p.x[mid, 0] + p.radius[mid])[-5:]
    return float(right.mean() - left.mean())


def axial(sim: Simulation, sc: Scenario, lab: dict) -> dict[str, float]:
    """The boundary measures (cheap: no pass over the contacts), the same in the history
    rows and in the per-control-period tracking of the peak and failure: ``axial_strain``,
    ``axial_stress``, ``lateral_strain``, ``broken``; biaxial also ``lateral_stress`` σ3,
    ``deviator`` q = σ1 − σ3, ``volumetric_strain`` ε_v (see the module docstring)."""
    if sc.test in cell_lab.TESTS:
        return cell_lab.axial(sim, sc, lab)
    if sc.test in indentation.TESTS:
        return indentation.axial(sim, sc, lab)
    width, height = _dimensions(sim, lab)
    t = sim.thickness
    m = {}
    if sc.test == "tension":
        m["axial_strain"] = (_gauge(sim, lab) - lab["gauge0"]) / lab["gauge0"]
        m["axial_stress"] = -_grip_force(sim, lab) / (lab["width0"] * t)
    elif sc.test == "brazilian":
        m["axial_strain"] = (lab["gauge0"] - _gauge(sim, lab)) / lab["diameter"]
        m["axial_stress"] = 2.0 * _grip_force(sim, lab) / (math.pi * lab["width0"] * t)
    else:
        m["axial_strain"] = (lab["height0"] - height) / lab["height0"]
        force = 0.5 * float(sim.walls[1].force[1] - sim.walls[0].force[1])  # pushed apart
        m["axial_stress"] = force / (width * t)
    if sc.test == "biaxial":
        lat = 0.5 * float(sim.walls[3].force[0] - sim.walls[2].force[0])
        m["lateral_stress"] = lat / (height * t)
        m["lateral_strain"] = (width - lab["width0"]) / lab["width0"]
        m["deviator"] = m["axial_stress"] - m["lateral_stress"]
        m["volumetric_strain"] = 1.0 - width * height / (lab["width0"] * lab["height0"])
    elif sc.test == "brazilian":
        m["lateral_strain"] = 0.0  # no free sides to refer it to
    else:
        m["lateral_strain"] = (_lateral_width(sim) - lab["lateral0"]) / lab["lateral0"] \
            if "lateral0" in lab else 0.0
    m["broken"] = float(np.count_nonzero(~sim.bonds.intact)) if len(sim.bonds) else 0.0
    return m


def record(sim: Simulation, sc: Scenario, lab: dict) -> dict[str, float]:
    """One row of the history: time, strains, stresses, breaks by mode, quasi-static checks."""
    if sc.test in cell_lab.TESTS:
        return cell_lab.record(sim, sc, lab, ENERGY_KEYS)
    if sc.test in indentation.TESTS:
        return indentation.record(sim, sc, lab, ENERGY_KEYS)
    width, height = _dimensions(sim, lab)
    row = {"step": float(sim.step), "time": sim.time}
    m = axial(sim, sc, lab)
    keys = ("lateral_stress", "lateral_strain", "deviator", "volumetric_strain") \
        if sc.test == "biaxial" else ("lateral_strain",)
    for key in ("axial_strain", "axial_stress", *keys):
        row[key] = m[key]
    sig = measure.stress(sim, area=width * height if sc.test != "brazilian"
                         else math.pi * lab["width0"] ** 2 / 4)
    row["sxx"], row["syy"], row["sxy"] = float(sig[0, 0]), float(sig[1, 1]), float(sig[0, 1])
    results.bond_columns(sim, row)
    if sc.test == "biaxial":
        w = sim.walls
        box = (float(w[2].point[0]), float(w[3].point[0]), float(w[0].point[1]),
               float(w[1].point[1]))
        row["porosity"] = measure.porosity(sim, box)
    elif sc.test == "brazilian":
        row["porosity"] = math.nan  # no rectangle to refer it to
    else:
        row["porosity"] = measure.porosity(sim)  # the disks' bounding box
    e = sim.energy()
    for key in ENERGY_KEYS:
        row[f"energy_{key}"] = e[key]
    row.update(quasi_static(sim, sc, lab, row["axial_stress"]))
    return row


def quasi_static(sim: Simulation, sc: Scenario, lab: dict, stress: float) -> dict:
    """The unbalanced force ratio and the inertial number (at the pressure of ``stress``)."""
    if sc.test in cell_lab.TESTS:
        return cell_lab.quasi_static(sim, sc, lab, stress)
    if sc.test in indentation.TESTS:
        return indentation.quasi_static(sim, sc, lab, stress)
    pressure = max(abs(stress), sc.loading.confining_stress
                   if sc.test == "biaxial" else 0.0, 1.0)
    return {"unbalanced_force_ratio": float(measure.unbalanced_force_ratio(sim)),
            "inertial_number": float(measure.inertial_number(
                sc.loading.strain_rate, lab["mean_diameter"], sc.sample.density, pressure))}


def consolidated(sim: Simulation, sc: Scenario, lab: dict) -> bool:
    """Biaxial: is the isotropic confining stress reached on the lateral walls and platen?"""
    if sc.test in cell_lab.TESTS:
        return cell_lab.consolidated(sim, sc, lab)
    width, height = _dimensions(sim, lab)
    t = sim.thickness
    target = sc.loading.confining_stress
    sig = [abs(float(sim.walls[w].force @ sim.walls[w].normal)) / (ln * t)
           for w, ln in ((1, width), (2, height), (3, height))]
    return max(abs(s / target - 1.0) for s in sig) < CONSOLIDATION_TOLERANCE


def start_loading(sim: Simulation, sc: Scenario, lab: dict) -> None:
    """Reference dimensions at the start of axial loading."""
    if sc.test in cell_lab.TESTS:
        return cell_lab.start_loading(sim, sc, lab)
    if sc.test in indentation.TESTS:  # the sample's own dimensions (no platens)
        lab["phase"], lab["t_load"] = "loading", 0.0
        return None
    width, height = _dimensions(sim, lab)
    lab["phase"] = "loading"
    lab["height0"], lab["width0"] = height, width
    lab["t_load"] = 0.0
    if sc.test in ("uniaxial", "tension"):
        lab["lateral0"] = _lateral_width(sim)


def test_results(sc: Scenario, mon: dict, failure: dict, lab: dict, sim: Simulation) -> dict:
    """The results proper to the test (``results.test_results``; the indentation's own)."""
    if sc.test in indentation.TESTS:
        return indentation.results(sc, mon, lab, sim.energy(), sim.breaks)
    return results.test_results(sc, mon, failure)
