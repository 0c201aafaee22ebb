"""Hertz contact with Tsuji's damping ratio: c = 2ζ sqrt(m* df_e/dδ) on the tangent stiffness
df_e/dδ = 2E* sqrt(R* δ), so c ∝ δ^{1/4} and the restitution is that of a scale-free
collision, the same at every impact velocity."""

from __future__ import annotations

import math

import pytest

import bondem
from bondem import BondemInputError
from bondem.contact.pair import C_DA
from bondem.contact.restitution import hertz_collision_closed_form, hertz_damped_collision
from conftest import pair_sim

R, RHO = 1e-3, 2500.0
M = RHO * math.pi * R**2  # unit thickness
M_EFF = M / 2
E_YOUNG, NU = 1e8, 0.3
E_STAR = E_YOUNG / (2 * (1 - NU**2))  # two equal materials
R_EFF = R / 2


def hertz(zeta, **kw):
    return bondem.contact.Hertz(young=E_YOUNG, poisson=NU, damping_ratio=zeta, **kw)


@pytest.mark.parametrize("zeta", [0.0, 0.3, 0.9])
def test_normal_force_is_elastic_plus_tsuji_dashpot(zeta):
    ov, v = 2e-6, 0.4  # overlap [m], approach speed [m/s]
    sim = bondem.Simulation(contact=hertz(zeta))
    sim.add_particles(x=[[0.0, 0.0], [2 * R - ov, 0.0]], radius=R, density=RHO,
                      v=[[0.5 * v, 0.0], [-0.5 * v, 0.0]])
    sim.compute_forces()
    f_e = 4.0 / 3.0 * E_STAR * math.sqrt(R_EFF) * ov**1.5
    c_n = 2.0 * zeta * math.sqrt(M_EFF * 2.0 * E_STAR * math.sqrt(R_EFF * ov))
    p = sim.particles
    # n points from particle 1 to 0: the repulsion pushes particle 0 towards -x. The kernel
    # evaluates the same products in another order (and the overlap from positions near
    # 2e-3 m, 2e-16 relative): a few ulps, far below 1e-12
    assert -p.force[0, 0] == pytest.approx(f_e + c_n * v, rel=1e-12)
    assert p.force[1, 0] == pytest.approx(f_e + c_n * v, rel=1e-12)
    assert p.force[0, 1] == 0.0 and p.torque[0] == 0.0  # no tangential dashpot, no friction


def test_critical_step_sees_the_damping_ratio():
    zeta = 0.4
    sim = pair_sim(hertz(zeta), gap=1e-6)
    p = sim.particles
    coef_max = sim._coefficients().max(axis=1)[p.material]
    w2, z = sim.contact.omega2_and_zeta(coef_max, p.radius, p.mass, p.inertia)
    # c / (2 sqrt(m* k_tangent)) is ζ at every overlap (A sqrt(2/3)/2 with A = sqrt(6) ζ):
    # two roundings of the square roots
    assert z == pytest.approx([zeta, zeta], rel=1e-15)
    dt = 2.0 * (math.sqrt(1.0 + zeta**2) - zeta) / math.sqrt(w2.max())
    assert sim.critical_dt() == pytest.approx(dt, rel=1e-15)


def collision_restitution(zeta, v, steps_per_contact=4000):
    tc, _ = hertz_collision_closed_form(M_EFF, R_EFF, E_STAR, v)
    sim = pair_sim(hertz(zeta), dt=tc / steps_per_contact, gap=0.0, v=v)
    sim.run(2 * steps_per_contact)  # the contact lasts < t_c (damped): separated by then
    vel = sim.particles.v
    assert sim.contacts()["i"].size == 0  # apart
    return (vel[1, 0] - vel[0, 0]) / v


def test_restitution_is_independent_of_impact_velocity():
    zeta = 0.3
    e_slow = collision_restitution(zeta, 0.1)
    e_fast = collision_restitution(zeta, 1.0)
    # With c ∝ δ^{1/4} the Hertz collision is self-similar (Tsuji 1992): scaling δ by
    # δ_max ∝ v^{4/5} and t by t_c ∝ v^{-1/5} removes v from the equation. The time step is
    # the same fraction of t_c at both speeds, so even the discrete collisions map onto each
    # other: they differ by the rounding of positions near 2e-3 m (1e-16 relative) on
    # overlaps of 6e-5..4e-4 m over 8000 steps (measured 3e-13); 1e-10 bounds that. A
    # dashpot of any other power of δ leaves v in the scaled equation, and e would follow it.
    assert e_slow == pytest.approx(e_fast, rel=1e-10)
    # and both are the restitution of the dimensionless ODE with a = sqrt(6) ζ: the dashpot
    # sees the half-step velocity of velocity Verlet, a first-order error ~ζ ω dt ~ 1e-4 at
    # 4000 steps per contact (measured 2e-5), hence 2e-4 as in test_collisions
    e_ode, _ = hertz_damped_collision(math.sqrt(6.0) * zeta)
    assert e_fast == pytest.approx(e_ode, abs=2e-4)
    assert 0.3 < e_fast < 0.6  # really damped (0.42 for ζ = 0.3)


def test_damping_ratio_overrides_the_materials_restitution():
    mat = bondem.Material(density=RHO, young=E_YOUNG, poisson=NU, restitution=0.5)
    sim = bondem.Simulation(contact=bondem.contact.Hertz(damping_ratio=0.2))
    sim.add_particles(x=[[0.0, 0.0]], radius=R, material=mat)
    # the table column holds A = 2ζ sqrt(3/2) (one product and one square root)
    assert sim._coefficients()[0, 0, C_DA] == pytest.approx(2 * 0.2 * math.sqrt(1.5),
                                                            rel=1e-15)


@pytest.mark.parametrize("kw, message", [
    (dict(damping_ratio=-0.1), r"damping_ratio=-0\.1: must be in \[0\.0, 0\.999\]"),
    (dict(damping_ratio=1.0), r"damping_ratio=1\.0: must be in \[0\.0, 0\.999\]"),
    (dict(damping_ratio=2.5), r"damping_ratio=2\.5: must be in \[0\.0, 0\.999\]"),
    (dict(damping_ratio=math.nan), r"damping_ratio=nan: must be in"),
    (dict(damping_ratio="0.1"), r"damping_ratio='0\.1': expected a number"),
    (dict(damping_ratio=0.1, restitution=0.5),
     r"Hertz: give at most one of \['damping_ratio', 'restitution'\]"),
])
def test_bad_damping_ratio_is_refused(kw, message):
    with pytest.raises(BondemInputError, match=message):
        bondem.contact.Hertz(young=E_YOUNG, poisson=NU, **kw)
