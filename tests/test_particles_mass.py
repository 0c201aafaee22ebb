"""``add_particles`` with given masses or per-particle densities: the inertia of a uniform
disk, the checks, and a head-on elastic collision of unequal masses."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem import BondemInputError

R = 1e-3
X2 = [[0.0, 0.0], [3e-3, 0.0]]


def linear(**kw):
    return bondem.contact.Linear(kn=1e5, **kw)


def test_given_masses_and_uniform_disk_inertia():
    sim = bondem.Simulation(contact=linear())
    r = np.array([1e-3, 1.5e-3])
    m = np.array([2e-3, 7e-3])
    sim.add_particles(x=X2, radius=r, mass=m)
    sim.add_particles(x=[[0.0, 6e-3]], radius=R, mass=4e-3)  # a scalar mass
    p = sim.particles
    np.testing.assert_array_equal(p.mass, [2e-3, 7e-3, 4e-3])  # stored as given
    # I = m R²/2: the same two products in float64, bitwise
    np.testing.assert_array_equal(p.inertia, 0.5 * p.mass * p.radius**2)


def test_per_particle_density_gives_rho_pi_r2_t():
    t = 0.01
    sim = bondem.Simulation(contact=linear(), thickness=t)
    r = np.array([1e-3, 1.5e-3, 0.8e-3])
    rho = np.array([1000.0, 2500.0, 7800.0])
    sim.add_particles(x=[[0.0, 0.0], [3e-3, 0.0], [6e-3, 0.0]], radius=r, density=rho)
    p = sim.particles
    # ρπR²t and mR²/2: a product of four and of three floats, each within 2 ulp (4.4e-16)
    np.testing.assert_allclose(p.mass, rho * math.pi * r**2 * t, rtol=5e-16, atol=0)
    np.testing.assert_allclose(p.inertia, 0.5 * p.mass * r**2, rtol=5e-16, atol=0)


def test_material_gives_contact_properties_mass_or_density_the_inertia():
    mat = bondem.Material(density=1000.0, friction=0.4)
    sim = bondem.Simulation(contact=linear())
    sim.add_particles(x=X2, radius=R, material=mat, mass=[1e-3, 2e-3])
    sim.add_particles(x=[[0.0, 6e-3]], radius=R, material=mat, density=[3000.0])
    sim.add_particles(x=[[0.0, 9e-3]], radius=R, material=mat)
    p = sim.particles
    assert p.mass[0] == 1e-3 and p.mass[1] == 2e-3
    assert p.mass[2] == pytest.approx(3000.0 * math.pi * R**2, rel=5e-16)  # 2 ulp, as above
    assert p.mass[3] == pytest.approx(1000.0 * math.pi * R**2, rel=5e-16)  # the material's
    assert set(p.material) == {0} and sim.materials == [mat]
    assert sim._coefficients()[0, 0, 2] == 0.4  # friction from the material


@pytest.mark.parametrize("kw, message", [
    (dict(mass=[1e-3, -1e-3]), r"mass\[1\]=-0\.001: must be > 0"),
    (dict(mass=[1e-3, 0.0]), r"mass\[1\]=0\.0: must be > 0"),
    (dict(mass=[math.nan, 1e-3]), r"mass\[0\]=nan: must be finite"),
    (dict(mass=[1e-3, math.inf]), r"mass\[1\]=inf: must be finite"),
    (dict(mass=[1e-3, 1e-3, 1e-3]), r"mass: expected 2 rows, got 3"),
    (dict(mass=[[1e-3, 1e-3]]), r"mass: expected shape \(n,\), got \(1, 2\)"),
    (dict(mass=-1.0), r"mass=-1\.0: must be finite and > 0"),
    (dict(mass=math.nan), r"mass=nan: must be finite and > 0"),
    (dict(mass="1"), r"mass='1': expected a number"),
    (dict(mass=[True, 1e-3]), r"mass: expected numbers"),
    (dict(density=[2500.0, -1.0]), r"density\[1\]=-1\.0: must be > 0"),
    (dict(density=[math.nan, 2500.0]), r"density\[0\]=nan: must be finite"),
    (dict(density=[2500.0]), r"density: expected 2 rows, got 1"),
    (dict(density=0.0), r"density=0\.0: must be finite and > 0"),
    (dict(density=2500.0, mass=1e-3), r"give density= or mass=, not both"),
    (dict(), r"give density=, mass= or material="),
])
def test_bad_mass_or_density_is_refused_and_changes_nothing(kw, message):
    sim = bondem.Simulation(contact=linear())
    with pytest.raises(BondemInputError, match=message):
        sim.add_particles(x=X2, radius=R, **kw)
    assert sim.particles.n == 0 and sim.materials == []


def test_mass_whose_inertia_underflows_is_refused():
    sim = bondem.Simulation(contact=linear())
    with pytest.raises(BondemInputError, match=r"mass\[0\]=0\.001: with radius\[0\]=1e-200 m "
                                               r"the inertia mR²/2 = 0\.0 kg m²"):
        sim.add_particles(x=[[0.0, 0.0]], radius=1e-200, mass=1e-3)


@pytest.mark.parametrize("refine", [1, 4])
def test_elastic_collision_of_unequal_masses(refine):
    m1, m2 = 2e-3, 6e-3
    u1, u2 = 0.3, -0.1
    kn = 1e5
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=kn, kt=0.0))  # no dashpot
    sim.add_particles(x=[[0.0, 0.0], [2.5e-3 + 1e-6, 0.0]], radius=[1e-3, 1.5e-3],
                      mass=[m1, m2], v=[[u1, 0.0], [u2, 0.0]])
    sim.dt = sim.dt / refine  # the default step (0.2 of the critical one), then a quarter
    w = math.sqrt(kn * (m1 + m2) / (m1 * m2))
    sim.run(int(3 * math.pi / w / sim.dt) + 5)  # gap, contact (π/ω), and apart again
    assert sim.contacts()["i"].size == 0
    v1, v2 = sim.particles.v[:, 0]
    # the 1D elastic collision
    v1_cf = ((m1 - m2) * u1 + 2 * m2 * u2) / (m1 + m2)
    v2_cf = ((m2 - m1) * u2 + 2 * m1 * u1) / (m1 + m2)
    # momentum: the pair forces are opposite, so it is kept to round-off
    assert m1 * v1 + m2 * v2 == pytest.approx(m1 * u1 + m2 * u2, abs=1e-15 * m2 * abs(u1))
    # velocity Verlet keeps a shadow energy inside the contact, not the energy itself; the
    # contact opening and closing between steps leaves |e - 1| <= (ω dt)²/8 (measured worst
    # over the contact phase: 0.1246 (ω dt)², ω dt = 0.33 at the default step). Each velocity
    # is off by (m_other/M) |e - 1| |u1 - u2|; the tolerance doubles the bound on e
    tol = 0.25 * (w * sim.dt) ** 2 * abs(u1 - u2)
    assert v1 == pytest.approx(v1_cf, abs=tol * m2 / (m1 + m2))
    assert v2 == pytest.approx(v2_cf, abs=tol * m1 / (m1 + m2))
