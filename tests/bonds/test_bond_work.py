"""Bond loads are the work conjugates of (δn, δt, θ): an elastic bond does no work over a
closed path, a free bonded pair conserves energy to the integrator's O(dt²), the dashpot rates
are the exact time derivatives (zero under a rigid motion)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem.bonds.conjugates import conjugate_rates, lever_factor

R1, R2 = 1e-3, 0.5e-3
KN, KT, KR = 1e6, 5e5, 0.25
RHO = 2700.0


def touching_pair(zeta=0.0, dt=None):
    """Disks R1 (at the origin) and R2 (on +x) bonded at contact, never breaking."""
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN, friction=0.0), dt=dt)
    sim.add_particles(x=[[0.0, 0.0], [R1 + R2, 0.0]], radius=[R1, R2], density=RHO)
    law = bondem.bonds.LinearElastic(kn=KN, kt=KT, kr=KR, damping_ratio=zeta)
    sim.bond([[0, 1]], bondem.bonds.BondModel(law=law, criterion=bondem.bonds.Thresholds()))
    return sim


def loads_at(sim, dn, th1):
    """Generalised force on particle 0 (fx, fy, torque) with C1 at (-dn, 0), θ1 = th1 and
    particle 1 where it was bonded."""
    p = sim.particles
    p.x[0] = (-dn, 0.0)
    p.theta[0] = th1
    sim.compute_forces()
    return np.array([p.force[0, 0], p.force[0, 1], p.torque[0]])


def test_elastic_bond_does_no_work_over_a_closed_loop():
    # (δn, θ1): (0,0) → (1e-5, 0) → (1e-5, 0.02) → (0, 0.02) → (0, 0), 1000 increments per
    # leg, trapezoid of the loads at each increment's end. Forces -∇U make the loop integral
    # vanish; the rotation legs share the same δt(θ1) so their trapezoid errors cancel too:
    # what is left is round-off (≈1e-16 of the peak energy; the landed code gave 7.5e-3).
    sim = touching_pair()
    corners = [(0.0, 0.0), (1e-5, 0.0), (1e-5, 0.02), (0.0, 0.02), (0.0, 0.0)]
    work, peak = 0.0, 0.0
    for (a_dn, a_th), (b_dn, b_th) in zip(corners[:-1], corners[1:], strict=True):
        u = np.linspace(0.0, 1.0, 1001)
        dn, th = a_dn + (b_dn - a_dn) * u, a_th + (b_th - a_th) * u
        q = np.column_stack([-dn, np.zeros_like(dn), th])
        f = np.array([loads_at(sim, a, b) for a, b in zip(dn, th, strict=True)])
        work += float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(q, axis=0)))
        peak = max(peak, sim.energy()["elastic_bonds"])
    # the stored energy at the far corner: ½kn δn² + ½kt (R1 sin θ)² + ½kr θ² ≈ 2e-4 J
    assert peak == pytest.approx(0.5 * KN * 1e-10 + 0.5 * KT * (R1 * math.sin(0.02)) ** 2
                                 + 0.5 * KR * 0.02**2, rel=1e-6)
    assert abs(work) <= 1e-9 * peak


def test_tension_adds_no_bending_stiffness():
    # with f_n applied off the line of centres, the torque was k_r θ + N R θ/2: now the torque
    # on particle 0 at θ1 is exactly T (r1·n) - k_r θ, the same with and without tension
    sim = touching_pair()
    th = 1e-3
    free = loads_at(sim, 0.0, th)
    tight = loads_at(sim, 1e-5, th)
    b = sim.bonds
    r1_dot_n = -R1 * math.cos(th)  # r1 = R(θ1)(R1, 0), n = (C1 - C2)/d = (-1, 0)
    expected = b.ft[0] * r1_dot_n - KR * th
    assert tight[2] == pytest.approx(expected, rel=1e-12)
    # tension does not change the moment: N·R·θ/2 = 10 N × 1e-3 m × 5e-4 = 5e-6 N m, ≫ 1e-12
    assert tight[2] == pytest.approx(free[2], rel=1e-9)


def stiffness_period(sim):
    """Period [s] of the stiffest mode, from the finite-difference stiffness of the pair."""
    p = sim.particles
    x0, th0 = p.x.copy(), p.theta.copy()
    K = np.zeros((6, 6))
    h = 1e-9  # forces are linear to O(h/d) here; central differences leave O(h²)

    def gen_force():
        sim.compute_forces()
        return np.r_[p.force[0], p.torque[0], p.force[1], p.torque[1]]

    for k in range(6):
        for sgn in (1.0, -1.0):
            p.x[:], p.theta[:] = x0, th0
            if k % 3 == 2:
                p.theta[k // 3] += sgn * h
            else:
                p.x[k // 3, k % 3] += sgn * h
            K[:, k] -= sgn * gen_force() / (2 * h)
    p.x[:], p.theta[:] = x0, th0
    m = np.r_[p.mass[0], p.mass[0], p.inertia[0], p.mass[1], p.mass[1], p.inertia[1]]
    return 2 * math.pi / math.sqrt(np.linalg.eigvals(K / m[:, None]).real.max())


def free_vibration(dt, periods, t_min):
    sim = touching_pair(dt=dt)
    p = sim.particles
    p.x[0] = (-2e-5, 0.0)
    p.theta[0] = 0.05
    energies, momenta, scale = [], [], [0.0]

    def sample(s):
        e = s.energy()
        energies.append(e["kinetic"] + e["elastic"])
        lz = p.mass * (p.x[:, 0] * p.v[:, 1] - p.x[:, 1] * p.v[:, 0]) + p.inertia * p.omega
        momenta.append(lz.sum())
        scale[0] = max(scale[0], np.abs(lz).sum())

    sim.compute_forces()
    sample(sim)
    steps = round(periods * t_min / dt)
    sim.run(steps, callback=sample, every=max(1, round(t_min / dt / 20)))  # 20 per period
    e = np.array(energies)
    return np.abs(e - e[0]).max() / e[0], np.abs(momenta).max(), scale[0]


def test_free_bonded_pair_conserves_energy_to_second_order():
    t_min = stiffness_period(touching_pair())
    err, ang, scale = free_vibration(t_min / 200, 400, t_min)
    # velocity Verlet: a bounded O(dt²) energy error (measured 6.6e-5; the landed loads
    # gave 4.5e-3 here, not shrinking with dt)
    assert err <= 2.5e-4
    assert ang <= 1e-12 * scale  # released at rest: L = 0 to round-off
    err4, ang4, scale4 = free_vibration(t_min / 800, 400, t_min)
    assert 12.0 <= err / err4 <= 20.0  # second order: 16 expected
    assert ang4 <= 1e-12 * scale4


@pytest.mark.parametrize("spin", [0.0, 150.0])
def test_dashpots_see_no_rate_in_a_rigid_motion(spin):
    # a stretched, sheared and bent bond translated and spun rigidly: the dashpots are silent,
    # so the stored loads are the elastic ones exactly (the landed rate (v_I2 - v_I1)·t was
    # not zero for a spinning stretched bond)
    sim = touching_pair(zeta=0.5)
    p = sim.particles
    p.x[0] = (-3e-6, 1e-6)
    p.theta[:] = (4e-3, -1e-3)
    vel0 = np.array([0.3, -0.2])
    p.v[:] = vel0 + spin * np.column_stack([-p.x[:, 1], p.x[:, 0]])  # v = V + Ω × x
    p.omega[:] = spin
    sim.compute_forces()
    b = sim.bonds
    assert sim.bonds.par[0, bondem.bonds.layout.P_CN] > 0  # the dashpots are on
    assert b.fn[0] == pytest.approx(KN * b.dn[0], rel=1e-12)
    assert b.ft[0] == pytest.approx(KT * b.dt[0], rel=1e-12)
    assert b.moment[0] == pytest.approx(KR * b.theta[0], rel=1e-12)


def test_rates_are_the_time_derivatives_of_the_displacements(rng):
    # δ̇ from conjugate_rates against a central difference of δ(q(t)) along a random motion
    sim = touching_pair()
    p = sim.particles
    x0 = p.x + rng.normal(0.0, 2e-6, (2, 2))
    th0 = rng.normal(0.0, 3e-3, 2)
    v = rng.normal(0.0, 1.0, (2, 2))
    w = rng.normal(0.0, 100.0, 2)
    h = 1e-9

    def deltas(t):
        p.x[:], p.theta[:] = x0 + v * t, th0 + w * t
        sim.compute_forces()
        return np.array([sim.bonds.dn[0], sim.bonds.dt[0], sim.bonds.theta[0]])

    fd = (deltas(h) - deltas(-h)) / (2 * h)
    ref = sim.bonds.ref[0]
    c = np.cos(th0)
    s = np.sin(th0)
    r1 = np.array([c[0] * ref[0] - s[0] * ref[1], s[0] * ref[0] + c[0] * ref[1]])
    r2 = np.array([c[1] * ref[2] - s[1] * ref[3], s[1] * ref[2] + c[1] * ref[3]])
    dx = x0[0] - x0[1]
    d = math.hypot(*dx)
    n = dx / d
    g = lever_factor(n[0], n[1], d, *r1, *r2)
    exact = conjugate_rates(*v[0], w[0], *v[1], w[1], *n, g, *r1, *r2)
    # central difference: O(h² δ''') with |δ'''| ≲ ω³ R ≈ 1e6 × 1e-3: ~1e-15 m/s of ~1 m/s
    np.testing.assert_allclose(fd, exact, rtol=1e-6, atol=1e-9)


def test_damped_pair_books_what_its_dashpots_dissipate():
    # bond dashpots through the exact rates: kinetic + elastic + dissipated stays E0 to the
    # integrator's error (the dashpots' work is booked at the half-step rates: O(dt²))
    sim = touching_pair(zeta=0.05)
    p = sim.particles
    p.x[0] = (-2e-5, 0.0)
    p.theta[0] = 0.05
    p.omega[1] = 40.0  # and a spin, so the rigid part of the motion is exercised
    sim.compute_forces()
    e0 = sim.energy()
    total0 = e0["kinetic"] + e0["elastic"]
    sim.run(20000)
    e = sim.energy()
    assert e["dissipated_bond_damping"] > 0.5 * total0  # most of it is gone by now
    # the dissipation is booked from the half-step rates, the dashpot works on them too: the
    # books differ at O(dt²) over the decay (measured 1.6e-4 of E0 at dt = 0.2 × critical;
    # 1e-3 leaves a factor 6)
    assert abs(e["balance"] - e0["balance"]) <= 1e-3 * total0
