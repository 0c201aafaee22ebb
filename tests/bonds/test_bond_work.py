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


def _shadow(sim):
    """Σ (|F|² / m + τ² / I) dt² / 8 [J]: velocity Verlet's kinetic energy at full steps
    differs from the trapezoid of the work by the change of this (telescoped) term."""
    p = sim.particles
    return float(((p.force ** 2).sum(1) / p.mass + p.torque ** 2 / p.inertia).sum()
                 * sim.dt ** 2 / 8)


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
    s0 = _shadow(sim)
    sim.run(20000)
    e = sim.energy()
    assert e["dissipated_bond_damping"] > 0.5 * total0  # most of it is gone by now
    # the dashpots are booked with the trapezoid of their old and new loads, as velocity
    # Verlet books the kinetic energy: the balance then moves by the change of the
    # integrator's O(dt²) shadow term Σ (|F|² / m + τ² / I) dt² / 8 (here -1.15 % of E0 at
    # dt = 0.2 × critical, a quarter of that at half the step, the initial stretch, bend and
    # spin loads decaying), and closes to 5.5e-5 of E0 once it is counted (3e-4: a factor 5;
    # the end-of-step loads' booking came to 1.6e-4 here, by a cancellation of its O(dt)
    # error with the shadow term over a full decay, and to 11x the bound mid-oscillation in
    # the test below)
    drift = e["balance"] - e0["balance"]
    assert abs(drift - (_shadow(sim) - s0)) <= 3e-4 * total0


def test_damped_pair_closes_its_books_at_every_step_to_second_order():
    """Two equal disks, a bond with a normal dashpot (ζ = 0.2), released at rest from a
    stretch δ0 along x: the motion stays on the line (no shear, no rotation).

    Error bound. Velocity Verlet gives each particle, per step, exactly
    KE_{n+1} - KE_n = (F_n + F_{n+1})/2 · Δx + (F_{n+1}² - F_n²) dt²/(8 m). On a fixed line
    the spring's trapezoid work is exactly minus the change of ½ k_n δn², and Δδn is exactly
    δ̇n dt at the half-step rate the dashpot reads, so booking the dashpot with the trapezoid
    of its old and new loads leaves only the telescoped last term: after n steps the balance
    moved by (F_n² - F_0²) dt² / (4 m) (two particles, |F| alike). With |F| <= (1 + 2 ζ) k_n δ0
    (spring plus dashpot at most) and ω0² = k_n / m_eff = 2 k_n / m, that is at most
    (1 + 2 ζ)² (ω0 dt)² / 4 of E0 = ½ k_n δ0², at every step.

    The end-of-step loads alone (the first-order booking, c δ̇n² dt) differ from the
    trapezoid by Σ ½ (f_d,n+1 - f_d,n) δ̇n dt ≈ ¼ c dt δ̇n²: ζ ω0 dt of E0 where the pair moves
    fastest, first order in dt. It is reconstructed here from the recorded dashpot loads and
    must break the bound (11x at ω0 dt = 0.02, ζ = 0.2)."""
    from bondem.bonds import layout as BL

    r, rho, kn, zeta, d0, w0dt = 1e-3, 2500.0, 1e6, 0.2, 1e-5, 0.02
    m = rho * math.pi * r * r
    w0 = math.sqrt(kn / (0.5 * m))
    dt = w0dt / w0
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=kn, friction=0.0), dt=dt)
    sim.add_particles(x=[[0.0, 0.0], [2 * r, 0.0]], radius=r, density=rho)
    law = bondem.bonds.LinearElastic(kn=kn, kt=0.5 * kn, kr=0.1, damping_ratio=zeta)
    sim.bond([[0, 1]], bondem.bonds.BondModel(law=law, criterion=bondem.bonds.Unbreakable()))
    sim.particles.x[1, 0] += d0
    sim.compute_forces()
    e0 = sim.energy()
    E0 = 0.5 * kn * d0 * d0
    assert e0["elastic_bonds"] == pytest.approx(E0, rel=1e-9)
    cn = sim.bonds.par[0, BL.P_CN]
    f0 = sim.particles.force[0, 0]
    drift, fd, dissipated, shadow = [], [], [], []

    def sample(s):
        e = s.energy()
        drift.append(e["balance"] - e0["balance"])
        shadow.append((s.particles.force[0, 0] ** 2 - f0 * f0) * dt * dt / (4 * m))
        fd.append(s.bonds.state[0, BL.S_FDN])
        dissipated.append(e["dissipated_bond_damping"])

    sim.run(round(3 * 2 * math.pi / w0dt), callback=sample, every=1)  # three periods
    p = sim.particles
    assert np.abs(p.x[:, 1]).max() == 0.0 and np.abs(p.theta).max() == 0.0  # on the line
    assert dissipated[-1] > 0.99 * E0  # E0 is gone after three periods (measured 0.9994)
    bound = (1 + 2 * zeta) ** 2 * (w0 * dt) ** 2 / 4 * E0
    err = np.abs(drift).max()
    assert err <= bound  # measured 0.51 of it: F_n -> 0, the drift is -F_0² dt² / (4 m)
    # and the books close to round-off once that shadow term is counted
    assert np.abs(np.array(drift) - shadow).max() <= 1e-6 * bound  # measured 1e-9
    # the first-order booking, from the same dashpot loads f_d = c δ̇n
    f = np.array([0.0, *fd])
    first = np.cumsum(f[1:] ** 2 / cn * dt)
    trap = np.cumsum(0.5 * (f[:-1] + f[1:]) * f[1:] / cn * dt)
    np.testing.assert_allclose(trap, dissipated, rtol=1e-9, atol=1e-12 * E0)
    assert np.abs(np.array(drift) + first - trap).max() > 5 * bound  # measured 11x
