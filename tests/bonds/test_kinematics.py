"""Bond kinematics (eqs. 4-6): closed forms, objectivity, swap symmetry, momentum."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import KN, KR, KT, R, bonded_pair, rotation

import bondem

NEVER = bondem.bonds.Thresholds()  # all thresholds infinite: never breaks


def set_state(sim, x, theta):
    sim.particles.x[:] = x
    sim.particles.theta[:] = theta
    sim.compute_forces()
    return sim.bonds


def test_deltas_match_their_definitions():
    sim = bonded_pair(NEVER)
    # move particle 1 by (a, b) and rotate the disks by t0, t1 (small)
    a, b, t0, t1 = 3e-6, 5e-6, 2e-3, -1e-3
    bo = set_state(sim, [[0.0, 0.0], [2 * R + a, b]], [t0, t1])
    d = np.hypot(2 * R + a, b)
    n = -np.array([2 * R + a, b]) / d  # from particle 2 (index 1) to particle 1 (index 0)
    t = np.array([-n[1], n[0]])
    i1 = rotation(t0) @ [R, 0.0]
    i2 = np.array([2 * R + a, b]) + rotation(t1) @ [-R, 0.0]
    assert bo.dn[0] == pytest.approx(d - 2 * R, rel=1e-12)  # eq. 4
    assert bo.dt[0] == pytest.approx((i2 - i1) @ t, rel=1e-9)  # eq. 5
    assert bo.theta[0] == pytest.approx(t0 - t1, rel=1e-12)  # eq. 6
    # ψ: linear elastic, the loads conjugate to (δn, δt, θ): N = k_n δn (tension positive),
    # T = k_t δt, M = k_r θ
    assert bo.fn[0] == pytest.approx(KN * bo.dn[0], rel=1e-12)
    assert bo.ft[0] == pytest.approx(KT * bo.dt[0], rel=1e-12)
    assert bo.moment[0] == pytest.approx(KR * bo.theta[0], rel=1e-12)


@pytest.mark.parametrize("phi", [0.3, 2.0, -2.9])
def test_rigid_motion_gives_no_deformation(phi):
    sim = bonded_pair(NEVER)
    x0 = np.array([[0.0, 0.0], [2 * R, 0.0]])
    shift = np.array([0.7, -0.2])
    bo = set_state(sim, x0 @ rotation(phi).T + shift, [phi, phi])
    # positions of size ~1 m carry a round-off of ~1e-16 m
    assert abs(bo.dn[0]) < 1e-15
    assert abs(bo.dt[0]) < 1e-15
    assert abs(bo.theta[0]) < 1e-15
    assert np.abs(sim.particles.force).max() < KN * 1e-15


def test_deformation_is_objective():
    # the same deformation seen after a rigid rotation + translation of the whole pair
    sim = bonded_pair(NEVER)
    xdef = np.array([[0.0, 0.0], [2 * R + 2e-6, 3e-6]])
    th = np.array([1e-3, -2e-3])
    ref = set_state(sim, xdef, th)
    d0 = (ref.dn[0], ref.dt[0], ref.theta[0])
    phi = 1.1
    moved = set_state(sim, xdef @ rotation(phi).T + [0.4, 0.1], th + phi)
    assert (moved.dn[0], moved.dt[0], moved.theta[0]) == pytest.approx(d0, rel=1e-9)


def test_bond_swap_gives_same_forces():
    ends = []
    for pair in ([0, 1], [1, 0]):
        sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN))
        sim.add_particles(x=[[0.0, 0.0], [2 * R, 0.0]], radius=R, density=2500.0)
        model = bondem.bonds.BondModel(law=bondem.bonds.LinearElastic(KN, KT, KR),
                                       criterion=NEVER)
        sim.bond([pair], model)
        sim.particles.x[1] += (1e-6, 2e-6)
        sim.particles.theta[:] = (1e-3, -4e-3)
        sim.compute_forces()
        ends.append((sim.particles.force.copy(), sim.particles.torque.copy(),
                     sim.bonds.dt[0], sim.bonds.theta[0]))
    (fa, ta, dta, tha), (fb, tb, dtb, thb) = ends
    np.testing.assert_allclose(fa, fb, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(ta, tb, rtol=1e-12, atol=1e-21)
    assert dta == pytest.approx(dtb, rel=1e-12)  # δt does not depend on the order
    assert tha == pytest.approx(-thb, rel=1e-12)  # θ = θ1 - θ2 flips


def test_bonded_cluster_conserves_momentum(rng):
    n = 40
    k = np.arange(n)
    x = np.column_stack([(k % 8) * 2 * R, (k // 8) * 2 * R])
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN, friction=0.3), safety=0.1)
    sim.add_particles(x=x, radius=R, density=2500.0, v=rng.normal(0, 0.02, (n, 2)),
                      omega=rng.normal(0, 20.0, n))
    model = bondem.bonds.BondModel(law=bondem.bonds.LinearElastic(KN, KT, KR, 0.1),
                                   criterion=NEVER)
    bonds = sim.bond_touching(model)
    assert len(bonds) == 7 * 5 + 8 * 4  # the square lattice's touching pairs
    p = sim.particles

    def momenta():
        lin = (p.mass[:, None] * p.v).sum(axis=0)
        ang = np.sum(p.mass * (p.x[:, 0] * p.v[:, 1] - p.x[:, 1] * p.v[:, 0])
                     + p.inertia * p.omega)
        return lin, ang

    lin0, ang0 = momenta()
    sc_l = np.sum(p.mass * np.hypot(*p.v.T))
    sc_a = np.sum(p.mass * np.hypot(*p.x.T) * np.hypot(*p.v.T) + p.inertia * abs(p.omega))
    sim.run(5000)
    lin, ang = momenta()
    assert np.abs(lin - lin0).max() < 1e-12 * sc_l  # round-off over 5000 steps
    assert abs(ang - ang0) < 1e-12 * sc_a
    # energy: the bond dashpots dissipate what the cluster loses
    e = sim.energy()
    assert e["dissipated_bond_damping"] > 0
