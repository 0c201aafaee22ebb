"""bondem.measure against closed forms and against the engine's own force sums."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem import measure
from bondem.state import FIX_X, FIX_Y

R = 1e-3
RHO = 2500.0
KN = 1e5


def _bond_model(kn=2e5, kt=8e4, kr=0.05, zeta=0.0):
    return bondem.bonds.BondModel(
        law=bondem.bonds.LinearElastic(kn=kn, kt=kt, kr=kr, damping_ratio=zeta),
        criterion=bondem.bonds.TensionOnly(fn_c=1e9))


# ---------------------------------------------------------------------------- stress
def test_pair_contact_stress_is_branch_times_force():
    t = 0.01  # a thickness other than 1: σ is divided by the volume A t
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN, friction=0.5,
                                                          damping_ratio=0.2), thickness=t)
    phi, delta = 0.3, 2e-5
    e = np.array([math.cos(phi), math.sin(phi)])
    ell = 2 * R - delta
    sim.add_particles(x=[[0.0, 0.0], ell * e], radius=R, density=RHO)  # at rest: no dashpot
    sim.compute_forces()
    f = KN * delta  # repulsive
    # the overlap is recomputed as 2R - |x2 - x1|: that cancellation loses log10(2R/δ) = 2 of
    # the 16 digits, so 1e-11 is the round-off scale of every force here
    np.testing.assert_allclose(sim.particles.force[0], -f * e, rtol=1e-11)
    area = 7e-6
    expected = -f * ell * np.outer(e, e) / (area * t)  # compression negative
    np.testing.assert_allclose(measure.stress(sim, area=area), expected, rtol=1e-11,
                               atol=1e-11 * np.abs(expected).max())
    # default area: the bounding box of the disks
    bbox = (ell * e[0] + 2 * R) * (ell * e[1] + 2 * R)
    np.testing.assert_allclose(measure.stress(sim), expected * area / bbox, rtol=1e-11,
                               atol=1e-11 * np.abs(expected).max())


def test_bonded_pair_in_tension_is_tension_positive():
    kb = 2e5
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN, friction=0.5))
    phi = -1.1
    e = np.array([math.cos(phi), math.sin(phi)])
    sim.add_particles(x=[[0.0, 0.0], 2 * R * e], radius=R, density=RHO)
    sim.bond([[0, 1]], _bond_model(kn=kb))
    with pytest.raises(bondem.BondemInputError, match="compute_forces"):
        measure.stress(sim, area=1.0)  # bonded since the last evaluation: no forces yet
    sim.compute_forces()
    assert np.abs(measure.stress(sim, area=1.0)).max() == 0.0  # the reference is unstressed
    d = 3e-6
    sim.particles.x[1] += d * e  # stretch the bond
    with pytest.raises(bondem.BondemInputError, match="compute_forces"):
        measure.stress(sim, area=1.0)  # state edited in place: stale forces are refused
    sim.compute_forces()
    # bonds report N tension-positive: a stretched bond has fn = k_n δn
    assert sim.bonds.fn[0] == pytest.approx(kb * d, rel=1e-9)
    area = 5e-6
    expected = kb * d * (2 * R + d) * np.outer(e, e) / area  # +f l / A: tension positive
    # δn = |x2 - x1| - d0 cancels 2R against d = 3e-6 (3 digits): round-off ~1e-12 relative
    np.testing.assert_allclose(measure.stress(sim, area=area), expected, rtol=1e-9,
                               atol=1e-9 * np.abs(expected).max())


def _square_column(ncol=3, nrow=4, delta=1e-6, t=1.0):
    """Square lattice, columns of disks between a floor and a lid, every contact (pair and
    wall) with the same overlap δ: each disk is in equilibrium exactly, without gravity."""
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN, friction=0.5,
                                                          damping_ratio=0.1), thickness=t)
    pitch = 2 * R * (1 + 1e-6)  # columns do not touch each other
    yk = (R - delta) + np.arange(nrow) * (2 * R - delta)
    x = np.array([[(c + 0.5) * pitch, y] for c in range(ncol) for y in yk])
    sim.add_particles(x=x, radius=R, density=RHO)
    top = float(yk[-1] + R - delta)
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
    sim.add_wall(bondem.walls.Line(point=(0, top), normal=(0, -1)))
    sim.compute_forces()
    return sim, ncol * pitch, top


def test_square_column_between_walls_gives_wall_pressure():
    t, ncol, delta = 0.02, 3, 1e-6
    sim, width, height = _square_column(ncol=ncol, delta=delta, t=t)
    f_top = sim.walls[1].force[1]  # the particles push the lid up
    # overlaps 1e-6 recomputed from coordinates ~5e-3: round-off 1e-16 * 5e-3 / 1e-6 = 5e-13
    assert f_top == pytest.approx(ncol * KN * delta, rel=1e-9)
    assert -sim.walls[0].force[1] == pytest.approx(f_top, rel=1e-9)
    s = measure.stress(sim, area=width * height)
    assert s[1, 1] == pytest.approx(-f_top / (width * t), rel=1e-9)  # compression negative
    # no lateral contact and no tangential force: the other components vanish exactly
    assert np.abs(s[[0, 0, 1], [0, 1, 0]]).max() == 0.0
    # at equilibrium to round-off: net forces are ~1e-12 of the contact forces
    assert measure.unbalanced_force_ratio(sim) < 1e-9


def _packing(law, axis, seed=7):
    """A jammed, moving, partly bonded, externally loaded packing between two walls whose
    normal is along ``axis``, with gravity along -axis; a few steps build contact history."""
    rng = np.random.default_rng(seed)
    nu, ns, pitch = 6, 5, 2 * R * 0.985
    u, s = np.meshgrid(np.arange(nu) * pitch, np.arange(ns) * pitch, indexing="ij")
    us = np.column_stack([u.ravel(), s.ravel()]) + rng.uniform(-0.02, 0.02, (nu * ns, 2)) * R
    r = R * rng.uniform(0.97, 1.03, nu * ns)
    x = us if axis == 1 else us[:, ::-1].copy()
    grav = np.zeros(2)
    grav[axis] = -9.81
    sim = bondem.Simulation(contact=law, gravity=tuple(grav))
    n = len(x)
    sim.add_particles(x=x, radius=r, density=RHO, v=rng.normal(0, 0.01, (n, 2)),
                      omega=rng.normal(0, 10.0, n))
    lo, hi = float((x[:, axis] - r).min()), float((x[:, axis] + r).max())
    normal = np.zeros(2)
    normal[axis] = 1.0
    lid_v = np.zeros(2)
    lid_v[axis] = -0.01
    sim.add_wall(bondem.walls.Line(point=tuple(normal * (lo + 0.03 * R)), normal=tuple(normal)))
    sim.add_wall(bondem.walls.Line(point=tuple(normal * (hi - 0.03 * R)),
                                   normal=tuple(-normal), velocity=tuple(lid_v)))
    d = np.hypot(*(x[:, None] - x[None]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(d < r[:, None] + r[None], 1))
    sim.bond(np.column_stack([i, j])[::3], _bond_model(zeta=0.2))  # a third of the contacts
    p = sim.particles
    p.ext_force[::4] = rng.normal(0, 1e-2, (len(p.ext_force[::4]), 2))
    p.ext_torque[::5] = rng.normal(0, 1e-5, len(p.ext_torque[::5]))
    sim.fix([0])
    sim.prescribe([7], velocity=(None, 0.02))
    sim.run(40)
    # new velocities: an edited state, so compute_forces probes it (dashpots at the current
    # v, as measure does; after a run they used v(t - dt/2)) and the sums below are exact
    p.v[:] = rng.normal(0, 0.01, (n, 2))
    p.omega[:] = rng.normal(0, 10.0, n)
    sim.compute_forces()
    return sim


LAWS = {
    "linear": bondem.contact.Linear(kn=KN, friction=0.4, damping_ratio=0.2),
    "hertz": bondem.contact.Hertz(young=1e8, poisson=0.25, friction=0.3, restitution=0.7),
    "luding": bondem.contact.Luding(k1=KN, k2=5 * KN, kc=0.2 * KN, friction=0.4,
                                    damping_ratio=0.2),
}


@pytest.mark.parametrize("axis", [1, 0], ids=["horizontal-walls", "vertical-walls"])
@pytest.mark.parametrize("name", list(LAWS))
def test_interactions_and_stress_match_the_engine(name, axis):
    sim = _packing(LAWS[name], axis)
    p = sim.particles
    it = measure._interactions(sim)
    assert it.contacts > 10 and it.bonds > 5 and it.walls > 3  # every kind is exercised
    # 1. per particle, the interactions plus gravity (on free components) and external
    # loads are the engine's net force and moment: same forces, summed in another order
    free = np.column_stack([(p.dof & FIX_X) == 0, (p.dof & FIX_Y) == 0])
    fint = p.force - p.ext_force - free * p.mass[:, None] * sim.gravity
    scale = np.abs(fint).max()
    assert np.abs(it.force - fint).max() < 1e-12 * scale
    assert np.abs(it.torque - (p.torque - p.ext_torque)).max() < 1e-12 * np.abs(p.torque).max()
    # 2. the row of σ along the wall normal, from the engine's numbers only: pair terms
    # cancel in Σ_c x_c ⊗ f_c, wall contact points lie on the walls (coordinate c_w), so
    # A t σ_ab = -Σ_w c_w F^w_b - Σ_p x_pa F^int_pb  (F^w: force on the wall)
    area = 4e-5
    s = measure.stress(sim, area=area) * area * sim.thickness
    walls = sum(w.point[axis] * w.force for w in sim.walls)
    row = -walls - p.x[:, axis] @ fint
    size = sum(abs(w.point[axis]) * np.abs(w.force).max() for w in sim.walls) \
        + np.abs(p.x[:, axis]) @ np.abs(fint).max(axis=1)
    assert np.abs(s[axis] - row).max() < 1e-12 * size  # round-off of ~50 terms
    # 3. antisymmetric part = total moment of the forces about the centres; no rolling
    # resistance and pair couples (bond moments) cancel: A t (σ_xy - σ_yx) = Σ_p torque_p
    tq = float(np.sum(p.torque - p.ext_torque))
    assert abs(tq) > 1e-3 * np.abs(p.torque).max()  # not symmetric by accident
    assert s[0, 1] - s[1, 0] == pytest.approx(tq, rel=1e-9, abs=1e-12 * np.abs(p.torque).sum())


def test_settled_pile_stress_is_symmetric_and_matches_weight():
    n, ncol, pitch = 48, 6, 2.5e-3
    rng = np.random.default_rng(3)
    r = rng.uniform(0.9e-3, 1.2e-3, n)
    k = np.arange(n)
    x = np.column_stack([(k % ncol + 0.5) * pitch + rng.uniform(-1e-4, 1e-4, n),
                         (k // ncol + 0.5) * pitch])
    grain = bondem.Material(density=RHO, friction=0.5, restitution=0.3)
    smooth = bondem.Material(density=RHO, friction=0.0, restitution=0.3)
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN), gravity=(0.0, -9.81),
                            local_damping=0.3)
    sim.add_particles(x=x, radius=r, material=grain)
    width = ncol * pitch
    for point, normal in (((0, 0), (0, 1)), ((0, 0), (1, 0)), ((width, 0), (-1, 0))):
        sim.add_wall(bondem.walls.Line(point=point, normal=normal, material=smooth))
    sim.run(20000)  # settles to net forces ~1e-11 of the weight (measured)
    p = sim.particles
    weight = p.mass.sum() * 9.81
    area = width * float((p.x[:, 1] + p.radius).max())
    s_run = measure.stress(sim, area=area)
    p.v[:] = 0.0  # the state at rest: forces without dashpots, probed afresh
    p.omega[:] = 0.0
    sim.compute_forces()
    s = measure.stress(sim, area=area)
    # the settled pile barely moves: its dashpot forces are negligible
    np.testing.assert_allclose(s_run, s, rtol=1e-6, atol=1e-6 * abs(s[1, 1]))
    # frictionless walls, floor at y = 0, left wall at x = 0: at equilibrium
    #   A t σ_yy = -Σ m g y_p (the weight times the height of the centre of mass),
    #   A t σ_xx = -L F^right_x,  σ_xy = σ_yx;
    # off equilibrium the exact residual is -Σ_p x_p ⊗ F_p (F_p: net force), bounded below
    fnet = p.force
    vol = area * sim.thickness
    assert s[1, 1] < 0 and s[0, 0] < 0  # compression negative
    bound_yy = np.abs(p.x[:, 1]) @ np.abs(fnet[:, 1])
    bound_xx = np.abs(p.x[:, 0]) @ np.abs(fnet[:, 0])
    assert bound_yy < 1e-4 * weight * pitch  # settled: the checks below are not vacuous
    assert abs(s[1, 1] * vol + 9.81 * p.mass @ p.x[:, 1]) <= bound_yy + 1e-12 * weight * pitch
    assert abs(s[0, 0] * vol + width * sim.walls[2].force[0]) <= bound_xx + \
        1e-12 * weight * pitch
    # symmetry: A t (σ_xy - σ_yx) = Σ torques (no rolling resistance), 0 at rest
    bound_t = np.abs(p.torque).sum()
    assert abs(s[0, 1] - s[1, 0]) * vol <= bound_t + 1e-12 * weight * pitch
    assert abs(s[0, 1] - s[1, 0]) < 1e-8 * abs(s[1, 1])  # net torques ~1e-12 W pitch
    assert abs(s[0, 1]) > 1e-3 * abs(s[1, 1])  # friction does shear the pile: not trivial


# ---------------------------------------------------------------------------- coordination
def _hex(nx=5, ny=4):
    a = 2 * R * (1 - 1e-4)  # nearest neighbours overlap slightly
    x = np.array([[(i + 0.5 * (j % 2)) * a, j * a * math.sqrt(3) / 2]
                  for j in range(ny) for i in range(nx)])
    return x, a


def test_coordination_of_hexagonal_lattice():
    nx, ny = 5, 4
    x, a = _hex(nx, ny)
    dangling = [-a, 0.0]  # touches particle 0 only
    isolated = [0.0, 10 * a]
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN))
    sim.add_particles(x=np.vstack([x, dangling, isolated]), radius=R, density=RHO)
    sim.add_wall(bondem.walls.Line(point=(0, -R + 0.01 * R), normal=(0, 1)))  # row 0 + dangling
    sim.compute_forces()
    c = measure.coordination_number(sim)
    # contacts: ny (nx - 1) in the rows, 2 nx - 1 between consecutive rows, + the dangling one
    n_c = ny * (nx - 1) + (ny - 1) * (2 * nx - 1) + 1
    n = nx * ny + 2
    assert c["contacts"] == n_c and c["bonds"] == 0 and c["wall_contacts"] == nx + 1
    z = c["per_particle"].reshape(-1)
    interior = [j * nx + i for j in (1, 2) for i in (1, 2, 3)]
    assert (z[interior] == 6).all()
    assert z[nx * ny] == 1 and z[nx * ny + 1] == 0 and c["rattlers"] == 2
    assert c["mean"] == pytest.approx(2 * n_c / n, rel=1e-15)
    # Thornton: (2C - N1) / (N - N0 - N1)
    assert c["mechanical"] == pytest.approx((2 * n_c - 1) / (n - 2), rel=1e-15)
    # bonding every touching pair: the same network, now counted as bonds, not twice
    sim.bond_touching(_bond_model())
    sim.compute_forces()
    cb = measure.coordination_number(sim)
    assert cb["contacts"] == 0 and cb["bonds"] == n_c
    assert cb["mean"] == c["mean"] and (cb["per_particle"] == c["per_particle"]).all()


# ---------------------------------------------------------------------------- porosity
def _one_disk(xy, r=R):
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN))
    sim.add_particles(x=np.atleast_2d(xy), radius=r, density=RHO)
    return sim


@pytest.mark.parametrize("box, solid", [
    ((-2 * R, 3 * R, -2 * R, 2.5 * R), math.pi * R**2),           # fully inside
    ((0.0, 3 * R, -2 * R, 2 * R), 0.5 * math.pi * R**2),          # centre on an edge: half
    ((0.0, 3 * R, 0.0, 3 * R), 0.25 * math.pi * R**2),            # centre on a corner
    ((0.3 * R, 5 * R, -5 * R, 5 * R),                             # circular segment
     R**2 * math.acos(0.3) - 0.3 * R * math.sqrt(R**2 - (0.3 * R) ** 2)),
    ((-0.2 * R, 0.3 * R, -0.1 * R, 0.4 * R), 0.5 * R * 0.5 * R),  # box inside the disk
    ((2 * R, 3 * R, -R, R), 0.0),                                 # disk outside the box
], ids=["inside", "half", "corner", "segment", "box-in-disk", "outside"])
def test_porosity_of_one_disk(box, solid):
    box_area = (box[1] - box[0]) * (box[3] - box[2])
    # closed forms evaluated with sqrt/asin: agreement to a few ulps of the box area
    assert measure.porosity(_one_disk([0.0, 0.0]), box) == pytest.approx(
        1 - solid / box_area, abs=1e-14)


def test_porosity_of_square_lattice_and_default_box():
    m = 7
    g = (np.arange(m) + 0.5) * 2 * R
    x = np.array([[a, b] for a in g for b in g])
    sim = _one_disk(x)
    # default box = bounding box of the disks = m 2R square: 1 - π/4 per cell
    assert measure.porosity(sim) == pytest.approx(1 - math.pi / 4, abs=1e-14)
    # a box cutting every boundary disk in half still holds whole cells: 1 - π/4 again
    box = (g[0], g[-1], g[0], g[-1])
    assert measure.porosity(sim, box) == pytest.approx(1 - math.pi / 4, abs=1e-14)


def test_disk_area_in_box_matches_quadrature():
    rng = np.random.default_rng(11)
    n = 40
    c = rng.uniform(-1.5, 1.5, (n, 2)) * R
    r = rng.uniform(0.3, 1.2, n) * R
    box = (-0.7 * R, 0.9 * R, -0.4 * R, 1.1 * R)
    got = measure.disk_area_in_box(c, r, box)
    # midpoint rule on x of the clipped chord length; the chord has sqrt singularities at
    # x = ±r, so the error is O(h^1.5) r² ~ (1e-5)^1.5 r² ~ 3e-8 r² with 2e5 intervals
    m = 200_000
    ref = np.empty(n)
    for k in range(n):
        x0, x1 = max(box[0], c[k, 0] - r[k]), min(box[1], c[k, 0] + r[k])
        if x1 <= x0:
            ref[k] = 0.0
            continue
        h = (x1 - x0) / m
        xs = x0 + (np.arange(m) + 0.5) * h
        half = np.sqrt(np.maximum(r[k] ** 2 - (xs - c[k, 0]) ** 2, 0.0))
        chord = np.minimum(box[3], c[k, 1] + half) - np.maximum(box[2], c[k, 1] - half)
        ref[k] = np.maximum(chord, 0.0).sum() * h
    assert (ref > 0).sum() > 20 and (ref < math.pi * r**2 * 0.99).sum() > 10  # clipped cases
    assert np.abs(got - ref).max() < 1e-6 * R**2


# ---------------------------------------------------------------------------- curves
def _synthetic(E=2.0e9, nu=0.22):
    """Compression (tension-positive: negative strains and stresses): a soft toe up to
    ε_t, linear at slope E up to the peak, then softening back through the window."""
    e = np.linspace(0.0, 0.02, 801)
    et, ep, soft = 2e-4, 1e-2, 0.8 * E
    sig = np.where(e < et, 0.25 * E * e, E * e - 0.75 * E * et)
    sp = E * ep - 0.75 * E * et
    sig = np.where(e > ep, sp - soft * (e - ep), sig)
    lat = nu * e  # lateral expansion
    return -e, -sig, lat, -sp, -ep


def test_elastic_constants_recover_young_and_poisson():
    E, nu = 2.0e9, 0.22
    e, s, lat, sp, ep = _synthetic(E, nu)
    out = measure.elastic_constants(e, s, lat)
    # exact linear data in the window: least squares is exact up to round-off
    assert out["young"] == pytest.approx(E, rel=1e-10)
    assert out["poisson"] == pytest.approx(nu, rel=1e-10)
    assert out["peak_stress"] == pytest.approx(sp, rel=1e-14)
    assert out["peak_strain"] == pytest.approx(ep, rel=1e-14)
    # the window [0.1, 0.5] of the peak holds (0.5 - 0.1) sp / (E de) points (± 1)
    assert abs(out["n_points"] - 0.4 * abs(sp) / (E * 0.02 / 800)) <= 1
    pk = measure.peak(e, s)
    assert pk["stress"] == pytest.approx(sp, rel=1e-14) and pk["index"] == 400
    # a window reaching into the toe sees its lower slope: the window is honoured
    assert measure.elastic_constants(e, s, window=(0.0, 0.5))["young"] < 0.999 * E
    assert math.isnan(measure.elastic_constants(e, s)["poisson"])


def test_elastic_constants_refuse_bad_input():
    e, s, lat, _, _ = _synthetic()
    with pytest.raises(bondem.BondemInputError, match="window"):
        measure.elastic_constants(e, s, window=(0.5, 0.1))
    with pytest.raises(bondem.BondemInputError, match="at least 2"):
        measure.elastic_constants(e[::200], s[::200], window=(0.1, 0.2))
    with pytest.raises(bondem.BondemInputError, match="values"):
        measure.elastic_constants(e[:-1], s)


# ---------------------------------------------------------------------------- quasi-statics
def test_unbalanced_force_of_a_disk_on_the_floor():
    t = 1.0
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN), gravity=(0.0, -9.81),
                            thickness=t)
    m = RHO * math.pi * R**2 * t
    delta = 2 * m * 9.81 / KN  # the floor pushes with twice the weight
    sim.add_particles(x=[[0.0, R - delta], [0.1, 0.1]], radius=R, density=RHO)
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
    sim.fix([1])
    sim.particles.ext_force[1] = (5.0, 0.0)  # a held particle: its reaction does not count
    sim.compute_forces()
    # net force m g over contact force 2 m g; δ/R ~ 1.5e-3: round-off ~1e-13
    assert measure.unbalanced_force_ratio(sim) == pytest.approx(0.5, rel=1e-10)


def test_inertial_number():
    # I = |ε̇| d sqrt(ρ/P) = 0.1 * 1e-3 * sqrt(2500 / 1e5) = 1e-4 * 0.158113883...
    assert measure.inertial_number(0.1, 1e-3, 2500.0, 1e5) == pytest.approx(
        1e-4 * math.sqrt(0.025), rel=1e-15)
    assert measure.inertial_number(-0.1, 1e-3, 2500.0, 1e5) == measure.inertial_number(
        0.1, 1e-3, 2500.0, 1e5)
    with pytest.raises(bondem.BondemInputError, match="pressure"):
        measure.inertial_number(0.1, 1e-3, 2500.0, 0.0)
