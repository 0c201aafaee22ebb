"""Energy and momentum balances."""

from __future__ import annotations

import numpy as np
import pytest

import bondem
from conftest import random_packing


def gas(rng, model, n=60, box=0.03, speed=0.5, walls=True, **kw):
    x, r = random_packing(rng, n=n, box=box)
    v = rng.normal(0, speed, (n, 2))
    w = rng.normal(0, speed / 1e-3, n)
    sim = bondem.Simulation(contact=model, **kw)
    sim.add_particles(x=x, radius=r, density=2500.0, v=v, omega=w)
    if walls:
        for point, normal in (((0, 0), (0, 1)), ((0, 0), (1, 0)), ((box, box), (0, -1)),
                              ((box, box), (-1, 0))):
            sim.add_wall(bondem.walls.Line(point=point, normal=normal))
    return sim


def momenta(sim):
    p = sim.particles
    lin = (p.mass[:, None] * p.v).sum(axis=0)
    ang = np.sum(p.mass * (p.x[:, 0] * p.v[:, 1] - p.x[:, 1] * p.v[:, 0]) + p.inertia * p.omega)
    return lin, ang


def test_momentum_conserved_to_roundoff(rng):
    # friction, rolling resistance and damping: all internal forces come in action-reaction
    # pairs with lever arms summing to the distance, so both momenta are conserved exactly
    model = bondem.contact.Linear(kn=1e5, friction=0.4, damping_ratio=0.3,
                                  rolling_stiffness=1e-3, rolling_friction=0.1)
    sim = gas(rng, model, walls=False, safety=0.1)
    lin0, ang0 = momenta(sim)
    p = sim.particles
    scale_lin = np.sum(p.mass * np.hypot(*p.v.T))
    scale_ang = np.sum(p.mass * np.hypot(*p.x.T) * np.hypot(*p.v.T) + p.inertia * abs(p.omega))
    sim.run(3000)
    lin, ang = momenta(sim)
    assert sim.energy()["dissipated_friction"] > 0  # the test exercises sliding contacts
    # 3000 steps x ~1e-16 relative round-off per step
    assert np.abs(lin - lin0).max() < 1e-12 * scale_lin
    assert abs(ang - ang0) < 1e-12 * scale_ang


def test_energy_conserved_without_damping(rng):
    model = bondem.contact.Linear(kn=1e5, kt=0.0)  # elastic, frictionless
    sim = gas(rng, model, safety=0.05)
    e0 = sim.energy()["balance"]
    k0 = sim.energy()["kinetic"]
    drift = []
    for _ in range(10):
        sim.run(2000)
        drift.append(sim.energy()["balance"] - e0)
    # velocity Verlet: bounded energy error ~ (ω dt)²/8 of a contact's energy; ω dt = 0.1 here
    assert max(abs(d) for d in drift) < 2e-3 * k0
    assert sim.n_rebuilds > 5  # many collisions and list rebuilds happened


def test_energy_balance_with_all_dissipation(rng):
    model = bondem.contact.Linear(kn=1e5, friction=0.4, restitution=0.6,
                                  rolling_stiffness=1e-3, rolling_friction=0.05)
    sim = gas(rng, model, gravity=(0.0, -9.81), local_damping=0.05, safety=0.05)
    k0 = sim.energy()["kinetic"]
    b0 = sim.energy()["balance"]
    sim.run(20000)
    e = sim.energy()
    for term in ("dissipated_damping", "dissipated_friction", "dissipated_rolling",
                 "dissipated_local_damping", "work_gravity"):
        assert e[term] > 1e-3 * k0, term  # every term is active
    # dissipation uses the half-step velocity: first-order error, ~ ζ ω dt of each collision's
    # energy; measured 0.3 % at ω dt = 0.1, so a 1 % bound
    assert abs(e["balance"] - b0) < 1e-2 * (k0 + e["work_gravity"])


def test_prescribed_particle_and_moving_wall_work():
    # a disk pushed at constant speed by a wall into a fixed disk: the energy put in by the
    # wall and the driver equals what the contacts store and dissipate
    model = bondem.contact.Linear(kn=1e5, damping_ratio=0.2)
    sim = bondem.Simulation(contact=model, safety=0.05)
    r = 1e-3
    sim.add_particles(x=[[0.0, 0.0], [2 * r, 0.0]], radius=r, density=2500.0)
    sim.fix([0])
    sim.add_wall(bondem.walls.Line(point=(3 * r + 1e-5, 0.0), normal=(-1.0, 0.0),
                                   velocity=lambda t: (-0.01, 0.0)))
    sim.run(4000)
    e = sim.energy()
    assert e["work_external"] > 0
    assert abs(e["balance"]) < 1e-2 * e["work_external"]
    assert sim.walls[0].force[0] > 0  # the disks push the wall back (+x)
    assert sim.walls[0].point[0] == pytest.approx(3 * r + 1e-5 - 0.01 * sim.time, rel=1e-12)
