"""Public API behaviour and clear errors for bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem import BondemInputError
from conftest import random_packing


def linear(**kw):
    return bondem.contact.Linear(kn=1e5, **kw)


def one_disk(**kw):
    sim = bondem.Simulation(contact=linear(), **kw)
    sim.add_particles(x=[[0.0, 0.0]], radius=1e-3, density=2500.0)
    return sim


@pytest.mark.parametrize("radius,match", [(-1e-3, r"radius\[0\]=-0.001"),
                                          (0.0, r"radius\[0\]=0.0"),
                                          (float("nan"), r"radius\[0\]=nan")])
def test_bad_radius(radius, match):
    sim = bondem.Simulation(contact=linear())
    with pytest.raises(BondemInputError, match=match):
        sim.add_particles(x=[[0.0, 0.0]], radius=radius, density=2500.0)


def test_nan_position_named():
    sim = bondem.Simulation(contact=linear())
    with pytest.raises(BondemInputError, match=r"x\[1, 0\]=nan.*finite"):
        sim.add_particles(x=[[0.0, 0.0], [math.nan, 0.0]], radius=1e-3, density=2500.0)


def test_nan_set_between_runs_is_caught():
    sim = one_disk()
    sim.particles.v[0, 1] = math.inf
    with pytest.raises(BondemInputError, match=r"particles.v\[0, 1\]=inf"):
        sim.run(1)
    sim.particles.v[0, 1] = 0.0
    sim.run(2)  # the next run may skip validating what the last run left: not a changed state
    sim.particles.x[0, 0] = math.nan
    with pytest.raises(BondemInputError, match=r"particles.x\[0, 0\]=nan"):
        sim.run(1)


def test_arrays_a_run_reorders_come_back_bitwise(rng):
    # a rebuild skips reordering an array whose elements are all bitwise equal; -0.0 among
    # zeros is not such an array and must come back at its particle, sign included
    x, r = random_packing(rng, n=120, box=0.03)
    sim = bondem.Simulation(contact=linear(damping_ratio=0.1), gravity=(0.0, -9.81), skin=1e-5)
    sim.add_particles(x=x, radius=r, density=2500.0)
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
    sim.particles.ext_force[7, 1] = -0.0
    sim.run(400)
    assert sim.n_rebuilds > 3  # the particles were reordered several times
    signs = np.signbit(sim.particles.ext_force)
    assert signs[7, 1] and signs.sum() == 1
    assert np.array_equal(sim.particles.radius, r)


def test_arrays_changed_in_place_between_runs_take_effect():
    # a run hands back the very arrays it never writes (loads, radii...) and keeps their
    # internal order for the next run: a change made in place must still reach that run
    sim = one_disk(dt=1e-5)
    sim.run(3)
    sim.run(2)
    v0 = float(sim.particles.v[0, 0])
    sim.particles.ext_force[0, 0] = 2.0e-3
    sim.run(10)
    # constant force, velocity Verlet: exactly F/m per step up to the rounding of 10 sums
    m = float(sim.particles.mass[0])
    assert sim.particles.v[0, 0] - v0 == pytest.approx(2.0e-3 / m * 10 * 1e-5, rel=1e-12)
    sim.particles.radius[0] = -1e-3
    with pytest.raises(BondemInputError, match=r"radius\[0\]=-0.001"):
        sim.run(1)


def test_dt_above_stable_is_an_error():
    sim = one_disk()
    dtc = sim.critical_dt()
    sim.dt = 1.01 * dtc
    with pytest.raises(BondemInputError, match=r"dt=.*above the stable time step"):
        sim.run(1)
    sim.dt = dtc  # exactly the limit is allowed
    sim.run(1)


def test_stable_step_is_rechecked_after_changes_between_runs():
    # the run entry reuses the last critical step when nothing changed: a lighter particle
    # or a stiffer model set between runs must still make dt too large
    sim = one_disk()
    sim.add_particles(x=[[3e-3, 0.0]], radius=1e-3, density=2500.0)
    sim.dt = sim.critical_dt()
    sim.run(2)
    sim.run(2)
    sim.particles.mass[1] *= 0.5
    with pytest.raises(BondemInputError, match=r"dt=.*above the stable time step"):
        sim.run(1)
    sim.particles.mass[1] *= 2.0
    sim.run(1)
    sim.contact = bondem.contact.Linear(kn=2e5)
    with pytest.raises(BondemInputError, match=r"dt=.*above the stable time step"):
        sim.run(1)


def test_default_dt_is_safety_times_critical():
    sim = one_disk(safety=0.3)
    assert sim.dt == pytest.approx(0.3 * sim.critical_dt(), rel=1e-15)
    m = 2500.0 * math.pi * 1e-6
    # two equal disks: tangential+rotational mode k_t (2/m + 2R²/I) = 6 k_t / m is the stiffest
    assert sim.critical_dt() == pytest.approx(2.0 / math.sqrt(6 * 0.5e5 / m), rel=1e-12)


def test_unknown_parameter_names():
    with pytest.raises(TypeError, match="stiffness"):
        bondem.contact.Linear(kn=1.0, stiffness=2.0)
    with pytest.raises(TypeError, match="gravty"):
        bondem.Simulation(contact=linear(), gravty=(0, -9.81))


@pytest.mark.parametrize("kwargs,match", [
    (dict(kn=-1.0), r"kn=-1.0: must be finite and > 0"),
    (dict(kn=1.0, kt=-2.0), r"kt=-2.0"),
    (dict(kn=1.0, friction=-0.1), r"friction=-0.1"),
    (dict(kn=1.0, damping_ratio=1.5), r"damping_ratio=1.5: must be in"),
    (dict(kn=1.0, restitution=0.5, damping_ratio=0.1), r"at most one of"),
    (dict(kn="stiff"), r"kn='stiff': expected a number"),
])
def test_bad_contact_parameters(kwargs, match):
    with pytest.raises(BondemInputError, match=match):
        bondem.contact.Linear(**kwargs)


def test_bad_simulation_parameters():
    with pytest.raises(BondemInputError, match="contact="):
        bondem.Simulation(contact="linear")
    with pytest.raises(BondemInputError, match="thickness=0"):
        bondem.Simulation(contact=linear(), thickness=0)
    with pytest.raises(BondemInputError, match="local_damping=1.2"):
        bondem.Simulation(contact=linear(), local_damping=1.2)
    with pytest.raises(BondemInputError, match="gravity"):
        bondem.Simulation(contact=linear(), gravity=(0, 0, -9.81))
    with pytest.raises(BondemInputError, match="no particles"):
        bondem.Simulation(contact=linear()).run(10)
    with pytest.raises(BondemInputError, match="steps=-1"):
        one_disk().run(-1)
    with pytest.raises(BondemInputError, match="particle 5 does not exist"):
        one_disk().prescribe([5], velocity=(0, 0))
    with pytest.raises(BondemInputError, match="Line.normal"):
        bondem.walls.Line(normal=(0, 0))
    with pytest.raises(BondemInputError, match="Hertz: material"):
        sim = bondem.Simulation(contact=bondem.contact.Hertz())
        sim.add_particles(x=[[0, 0]], radius=1e-3, density=1.0)
        sim.run(1)


def test_prescribed_velocity_and_rotation_are_held():
    sim = bondem.Simulation(contact=linear(), gravity=(0.0, -9.81))
    sim.add_particles(x=[[0.0, 0.0], [2.001e-3, 0.0]], radius=1e-3, density=2500.0)
    sim.prescribe([0], velocity=(0.02, None), omega=5.0)
    sim.run(1000)
    p = sim.particles
    assert p.v[0, 0] == 0.02 and p.omega[0] == 5.0
    assert p.x[0, 0] == pytest.approx(0.02 * sim.time, rel=1e-12)
    assert p.theta[0] == pytest.approx(5.0 * sim.time, rel=1e-12)
    assert p.v[0, 1] == pytest.approx(-9.81 * sim.time, rel=1e-9)  # y stays free
    sim.release([0])
    assert p.dof[0] == 0


def test_compute_forces_probes_without_advancing():
    sim = bondem.Simulation(contact=linear(), gravity=(0.0, -9.81))
    sim.add_particles(x=[[0.0, 0.0], [1.99e-3, 0.0]], radius=1e-3, density=2500.0)
    sim.compute_forces()
    p = sim.particles
    assert sim.step == 0 and sim.time == 0.0
    f = 1e5 * 0.01e-3  # k_n times the overlap
    assert p.force[0, 0] == pytest.approx(-f, rel=1e-9)
    assert p.force[0, 1] == pytest.approx(-p.mass[0] * 9.81, rel=1e-12)
    # moving a particle between runs is picked up
    p.x[1, 0] = 1.98e-3
    sim.compute_forces()
    assert p.force[1, 0] == pytest.approx(2 * f, rel=1e-9)


def test_external_force_and_local_damping():
    # a free disk under a constant force F: Cundall damping scales the acceleration by 1 - α
    sim = bondem.Simulation(contact=linear(), local_damping=0.25)
    sim.add_particles(x=[[0.0, 0.0]], radius=1e-3, density=2500.0)
    sim.particles.ext_force[0] = (1e-3, 0.0)
    sim.run(1000)
    m = sim.particles.mass[0]
    # sign(v) = 0 at rest, so the very first half kick is undamped: + α F/m dt/2
    expected = 1e-3 / m * (0.75 * sim.time + 0.25 * 0.5 * sim.dt)
    assert sim.particles.v[0, 0] == pytest.approx(expected, rel=1e-12)
    e = sim.energy()
    # the damping power is sampled at the start of each half kick: first order in dt, an
    # offset of about 1/(8 steps) here
    assert e["work_external"] == pytest.approx(e["kinetic"] + e["dissipated_local_damping"],
                                               rel=2e-4)


def test_materials_are_mixed_per_pair():
    soft = bondem.Material(density=2000.0, young=1e7, poisson=0.3, friction=0.2)
    hard = bondem.Material(density=2000.0, young=1e9, poisson=0.2, friction=0.6)
    sim = bondem.Simulation(contact=bondem.contact.Hertz(restitution=0.8))
    sim.add_particles(x=[[0, 0]], radius=1e-3, material=soft)
    sim.add_particles(x=[[3e-3, 0]], radius=1e-3, material=hard)
    coef = sim._coefficients()
    e_star = 1.0 / ((1 - 0.09) / 1e7 + (1 - 0.04) / 1e9)
    assert coef[0, 1, 0] == pytest.approx(4.0 / 3.0 * e_star, rel=1e-14)
    assert coef[0, 1, 2] == 0.2  # friction = min of the two
    np.testing.assert_array_equal(coef[0, 1], coef[1, 0])


def test_state_digest_notices_any_change():
    # the digest decides whether a run may reuse its neighbour list: one ulp in one entry,
    # a dtype or a shape change must all change it (FNV steps are bijections: never missed)
    from bondem.state import digest

    a = np.random.default_rng(3).random((500, 2))
    b = a.copy()
    b[250, 1] = np.nextafter(b[250, 1], 2.0)
    assert digest([a]) == digest([a.copy()])
    assert digest([b]) != digest([a])
    assert digest([a.reshape(1000)]) != digest([a])
    assert digest([a.view(np.int64)]) != digest([a])
    assert digest([np.zeros(3, bool)]) != digest([np.zeros(3, np.int8)])
    # two sign flips (a velocity reversed, a -0.0 become 0.0): changes in the top bits only
    v = np.array([[-0.0, 0.0], [0.02, 0.0]])
    w = np.array([[0.0, 0.0], [-0.02, 0.0]])
    assert digest([v]) != digest([w])
    c = a.copy()
    c[[3, 400], 0] *= -1.0
    assert digest([c]) != digest([a])


def test_contact_history_has_a_rolling_column_only_with_rolling_resistance():
    # without rolling resistance the list keeps (f_t, bond flag, dashpot force) per contact;
    # a model with rolling resistance set between runs gets its rolling-moment column,
    # starting at zero
    x = np.array([[0.0, 0.0], [1.99e-3, 0.0]])
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e5, friction=0.5), dt=1e-6)
    sim.add_particles(x=x, radius=[1e-3, 1e-3], density=2500.0, omega=[50.0, 0.0])
    sim.run(10)
    assert sim._hist.shape[1] == 3 and sim._wall_hist.shape[2] == 3
    assert (sim.contacts()["moment"] == 0.0).all()
    sim.contact = bondem.contact.Linear(kn=1e5, friction=0.5, rolling_stiffness=1e-3,
                                        rolling_friction=0.5)
    sim.run(10)
    assert sim._hist.shape[1] == 4
    # the rolling spring wound up by the relative spin over the 10 steps: |M| <= k_r Δθ
    m = sim.contacts()["moment"]
    assert m.size == 1 and 0.0 < abs(m[0]) <= 1e-3 * 50.0 * 10 * 1e-6 * (1 + 1e-9)
