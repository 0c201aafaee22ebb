"""Bond and contact bugs known from other DEM codes, as regression tests: breaks at the end of
a run, the reference state through checkpoints, rigid motions by every route, strengths
lowered to zero, repeated break/re-bond, and grazing impacts that must not create energy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import KN, KR, KT, RHO, R, bonded_pair, rotation

import bondem
from bondem.bonds import Damage, Plasticity, TensionOnly, Thresholds

FN, FC, FT, MC = 2.0, 20.0, 1.0, 4e-4
V = 0.01  # m/s


def steps_to(sim, opening):
    return math.ceil(opening / (V * sim.dt))


def test_break_in_the_last_step_of_a_run_stays_broken_and_logged_once(tmp_path):
    sim = bonded_pair(TensionOnly(FN), contact=bondem.contact.Linear(kn=KN, friction=0.3))
    sim.fix([0])
    sim.prescribe([1], velocity=(V, 0.0), omega=0.0)
    k = steps_to(sim, FN / KN)  # the first step with k_n δn >= f_n^c (δn = V dt × steps)
    while KN * V * sim.dt * (k - 1) >= FN:  # (ceil's rounding: the exact first step)
        k -= 1
    sim.run(k - 1)
    assert sim.bonds.intact[0]
    sim.run(1)  # breaks in the very last step of this call
    assert not sim.bonds.intact[0] and len(sim.breaks["step"]) == 1
    assert sim.breaks["step"][0] == sim.step
    sim.save_checkpoint(tmp_path / "ck.npz")
    resumed = bondem.Simulation.load_checkpoint(tmp_path / "ck.npz")
    for s in (sim, resumed):
        s.run(50)
        s.run(1)
        assert not s.bonds.intact[0] and len(s.breaks["step"]) == 1
        s.compute_forces()
        assert np.abs(s.particles.force).max() == 0.0  # apart: no bond force left behind
    for key, val in sim.breaks.items():
        np.testing.assert_array_equal(val, resumed.breaks[key], err_msg=key)
    assert np.array_equal(sim.particles.x, resumed.particles.x)


def mixed_cluster(rng):
    """A 5×4 lattice of touching disks with brittle, damaging, plastic and re-bonding bonds
    of scattered strengths, shaken so that every kind of state is non-zero."""
    k = np.arange(20)
    x = np.column_stack([(k % 5) * 2 * R, (k // 5) * 2 * R])
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN, friction=0.3), safety=0.1)
    sim.add_particles(x=x, radius=R, density=RHO, v=rng.normal(0, 0.05, (20, 2)),
                      omega=rng.normal(0, 50.0, 20))
    law = bondem.bonds.LinearElastic(KN, KT, KR, damping_ratio=0.05)
    pairs = bondem.neighbors.pairs_within(sim.particles.x, sim.particles.radius, 1e-9 * R)
    models = [bondem.bonds.BondModel(law, Thresholds(FN, FC, FT, MC)),
              bondem.bonds.BondModel(law, Thresholds(FN, FC, FT, MC), damage=Damage(3.0)),
              bondem.bonds.BondModel(law, Thresholds(FN, FC, FT, MC),
                                     plasticity=Plasticity(0.5, 4.0)),
              bondem.bonds.BondModel(law, TensionOnly(FN), rebond=True)]
    for m, chunk in enumerate(np.array_split(pairs, 4)):
        sim.bond(chunk, models[m])
    sim.bonds.strength[:] *= rng.uniform(0.02, 0.2, (len(sim.bonds), 1))  # Weibull-like
    return sim


def test_full_bond_state_survives_checkpoint_bitwise(tmp_path, rng):
    ref = mixed_cluster(rng)
    ref.run(3000)
    b = ref.bonds
    assert (~b.intact).any() and (b.damage > 0).any() and (b.plastic != 0).any()
    ref.save_checkpoint(tmp_path / "ck.npz")
    resumed = bondem.Simulation.load_checkpoint(tmp_path / "ck.npz")
    for name in ("int", "ref", "par", "state"):  # material points, d0, rotations, damage,
        assert np.array_equal(getattr(b, name), getattr(resumed.bonds, name)), name
    ref.run(2000)
    resumed.run(2000)
    for name in ("int", "ref", "par", "state"):
        assert np.array_equal(getattr(ref.bonds, name), getattr(resumed.bonds, name)), name
    assert np.array_equal(ref.particles.x, resumed.particles.x)
    assert np.array_equal(ref.particles.theta, resumed.particles.theta)


def lattice(n=24):
    k = np.arange(n)
    x = np.column_stack([(k % 6) * 2 * R, (k // 6) * 2 * R])
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN, friction=0.3))
    sim.add_particles(x=x, radius=R, density=RHO)
    sim.bond_touching(bondem.bonds.BondModel(bondem.bonds.LinearElastic(KN, KT, KR),
                                             Thresholds(FN, FC, FT, MC)))
    return sim


def assert_unstressed(sim):
    b = sim.bonds
    # positions ~0.3 m: 5e-17 m of round-off per update, a few thousand updates: ≲ 1e-13 m
    # of relative drift; 1e-12 m is 1e-9 R (and 1e-6 N of bond force)
    assert np.abs(b.dn).max() < 1e-12 and np.abs(b.dt).max() < 1e-12
    assert np.abs(b.theta).max() < 1e-9  # that drift over R (angles alone: ~1e-15)
    assert np.abs(sim.particles.force).max() < KN * 1e-12
    assert np.abs(sim.particles.torque).max() < KN * 1e-12 * R
    assert b.intact.all()


def test_rigid_motions_by_every_route_leave_bonds_unstressed():
    sim = lattice()
    p = sim.particles
    x0 = p.x.copy()
    # 1. positions and angles set by the user: a rotation about a far point and a shift
    phi = 2.3
    p.x[:] = (x0 - [0.3, -0.1]) @ rotation(phi).T + [0.05, 0.2]
    p.theta[:] += phi
    sim.compute_forces()
    assert_unstressed(sim)
    # 2. every particle prescribed to the same velocity, several runs with rebuilds between
    sim.prescribe(np.arange(p.n), velocity=(0.37, -0.21), omega=0.0)
    builds = sim.n_rebuilds
    for _ in range(4):
        sim.run(700)
        assert_unstressed(sim)
    assert sim.n_rebuilds > builds + 3  # the list was rebuilt (0.25 R skin) along the way
    # 3. a rigid turn by hand between runs, then free runs from rest
    p.x[:] = p.x @ rotation(-1.1).T
    p.theta[:] -= 1.1
    sim.release(np.arange(p.n))
    p.v[:] = 0.0
    sim.run(500)
    sim.run(500)
    assert_unstressed(sim)


@pytest.mark.parametrize("fraction", [1e-3, 1e-6, 1e-9])
def test_strength_lowered_towards_zero_behaves_like_no_bond(fraction):
    # the same pair, bonded at contact with a bond of strength f × (f_n^c, f_c^c, f_t^c, M^c)
    # and not bonded, pressed together and sheared: after the break the bonded pair is the
    # plain frictional contact (same overlap, contact measured from R1 + R2), its tangential
    # spring short of the unbonded one by what it gathered before the break (the lowered
    # strength + one step's increment k_t v dt): no spurious force is left
    contact = bondem.contact.Linear(kn=KN, friction=0.5, damping_ratio=0.0)
    crit = Thresholds(fraction * FN, fraction * FC, fraction * FT, fraction * MC)
    bonded = bonded_pair(crit, contact=contact)
    plain = bondem.Simulation(contact=contact)
    plain.add_particles(x=[[0.0, 0.0], [2 * R, 0.0]], radius=R, density=RHO)
    for s in (bonded, plain):
        s.fix([0])
        s.prescribe([1], velocity=(-0.2 * V, V), omega=0.0)
    steps = 400  # 1.3 µm of overlap, 6.6 µm of shear: sliding after ~1 µm (μ k_n / k_t)
    bonded.run(steps)
    plain.run(steps)
    assert not bonded.bonds.intact[0] and bonded.breaks["step"][0] <= 2
    f_b, f_p = bonded.particles.force[1], plain.particles.force[1]
    assert np.abs(f_p).max() > 0.5  # a real contact force to compare with
    slack = fraction * max(FN, FT) + 2 * KT * V * bonded.dt
    assert np.abs(f_b - f_p).max() <= slack
    assert abs(bonded.particles.torque[1] - plain.particles.torque[1]) <= slack * R


def test_repeated_break_and_rebond_keeps_energy_closed_and_table_bounded():
    contact = bondem.contact.Linear(kn=KN, friction=0.3, damping_ratio=0.0)
    sim = bonded_pair(TensionOnly(FN), rebond=True, contact=contact)
    sim.fix([0])
    opening = 2.0 * FN / KN  # twice the failure opening each way
    half = steps_to(sim, opening)
    sim.particles.x[1, 0] -= 0.5 * V * sim.dt  # half a step inside contact: each return
    sim.bonds.ref[0, bondem.bonds.layout.R_D0] -= 0.5 * V * sim.dt  # lands on d < 2R
    e0 = sim.energy()["balance"]
    for cycle in range(30):
        sim.prescribe([1], velocity=(V, 0.0), omega=0.0)
        sim.run(half + 3)
        assert not sim.bonds.intact[0]
        sim.prescribe([1], velocity=(-V, 0.0), omega=0.0)
        sim.run(half + 3)  # back where it started: touching again, whatever the round-off
        assert sim.bonds.intact[0]  # re-formed, at the first step the disks touched
        assert len(sim.bonds) == 1 and len(sim.breaks["step"]) == cycle + 1
    e = sim.energy()
    # each break releases ½ k_n δn², δn between f_n^c/k_n and one step's opening more (the
    # pair is apart: the contact takes nothing over)
    low = 30 * 0.5 * FN**2 / KN
    high = 30 * 0.5 * KN * (FN / KN + V * sim.dt) ** 2
    assert low <= e["released_bond_breaks"] <= high
    # kinematic driving: the driver's work is the trapezoid of its reaction over each step,
    # which misses half a step's work of the failure force at each break (the force drops
    # to 0 within the step): ½ (f_n^c + k_n v dt) v dt per cycle, measured 2.2e-7 J of the
    # 2e-6 J that goes through each cycle; the books are otherwise closed
    per_break = 0.5 * (FN + KN * V * sim.dt) * V * sim.dt
    assert abs(e["balance"] - e0) <= 30 * per_break * 1.05


def kinetic(p):
    return float(np.sum(0.5 * p.mass * (p.v**2).sum(axis=1) + 0.5 * p.inertia * p.omega**2))


def impact(law, target, angle, dt_factor):
    c = (bondem.contact.Linear(kn=KN, friction=0.5, damping_ratio=0.0) if law == "linear"
         else bondem.contact.Hertz(young=1e8, poisson=0.3, friction=0.5, restitution=1.0))
    sim = bondem.Simulation(contact=c)
    a = math.radians(angle)
    if target == "wall":  # angle between the velocity and the wall
        sim.add_wall(bondem.walls.Line(point=(0.0, 0.0), normal=(0.0, 1.0)))
        sim.add_particles(x=[[0.0, R + 1e-6]], radius=R, density=RHO,
                          v=[[math.cos(a), -math.sin(a)]])
    else:  # a disk at rest hit with an impact parameter 2R cos(angle)
        sim.add_particles(x=[[0.0, 0.0], [-4 * R, 2 * R * math.cos(a)]], radius=R,
                          density=RHO, v=[[0.0, 0.0], [1.0, 0.0]])
    sim.dt = dt_factor * sim.dt
    e0 = kinetic(sim.particles)
    balance0 = sim.energy()["balance"]
    sim.run(math.ceil(8 * R / sim.dt))  # 1 m/s: in, through and out of the contact
    # velocity Verlet's energy error over one contact oscillation: ≤ (ω dt)²/8 of the energy,
    # ω dt ≤ 2 dt/dt_crit (the critical step is 2/ω of the stiffest mode)
    bound = (2 * sim.dt / sim.critical_dt()) ** 2 / 8
    return kinetic(sim.particles) / e0 - 1.0, (sim.energy()["balance"] - balance0) / e0, bound


@pytest.mark.parametrize("law", ["linear", "hertz"])
@pytest.mark.parametrize("target", ["wall", "disk"])
def test_grazing_impacts_create_no_energy(law, target):
    for angle in (10, 30, 45, 60, 80):
        drifts = []
        for factor in (1.0, 0.25, 0.0625):
            gain, drift, bound = impact(law, target, angle, factor)
            # (measured: gains ≤ 7e-3 at the default dt, bound 2e-2; < 0 at dt/4, bound 1e-3)
            assert gain <= bound, (angle, factor, gain, bound)
            drifts.append(abs(drift))
        # the balance: friction's dissipation is booked to first order (measured: up to
        # 3e-2 of the energy at the default dt, 2.3-3.6x smaller at each division by 4).
        # Not for Hertz: its Mindlin spring k_t ∝ sqrt(δ) is updated incrementally, so
        # ½ f_t²/k_t is not a potential and the books do not converge with dt (see the
        # notes of issue 13: measured 2e-3 to 1e-2 at dt/16)
        if law == "linear":
            assert drifts[2] <= max(drifts[1] / 2, bound), (angle, drifts, bound)
