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
    # dashpot, slip and rolling booked with the trapezoid of the step's forces: measured
    # 0.046 % at ω dt = 0.1 (0.3 % when the dashpot took the end-of-step force, first order),
    # so a 0.2 % bound
    assert abs(e["balance"] - b0) < 2e-3 * (k0 + e["work_gravity"])


@pytest.mark.parametrize("zeta", [0.1, 0.3])
@pytest.mark.parametrize("against", ["disk", "wall"])
def test_dashpot_books_close_at_second_order(zeta, against):
    """A damped head-on collision (a disk on a disk, or on a wall), run until it is over:
    kinetic energy lost = dissipated_damping. The dashpot is booked with the trapezoid of its
    last and new forces, as velocity Verlet moves the kinetic energy, so what is left is the
    spring's first and last steps in contact (its force is 0 on the step before contact,
    though the overlap is not): O((ω0 dt)²) of the dissipation. Measured at ω0 dt = π/100:
    5.6e-4 and 1.9e-4 (disk, ζ = 0.1, 0.3), 4.4e-4 and 1.4e-4 (wall); the end-of-step force
    alone gave ζ ω0 dt: 3.4e-3 and 9.6e-3, on the disk and on the wall alike."""
    kn, r, rho = 1e5, 1e-3, 2500.0
    m = rho * np.pi * r**2
    m_eff = m / 2 if against == "disk" else m
    w0 = np.sqrt(kn / m_eff)
    dt = np.pi / w0 / 100
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=kn, kt=0.0, damping_ratio=zeta),
                            dt=dt)
    if against == "disk":
        sim.add_particles(x=[[0.0, 0.0], [2 * r + 1e-6, 0.0]], radius=r, density=rho,
                          v=[[0.5, 0.0], [-0.5, 0.0]])
    else:
        sim.add_particles(x=[[0.0, r + 1e-6]], radius=r, density=rho, v=[[0.0, -1.0]])
        sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
    k0 = sim.energy()["kinetic"]
    sim.run(400)  # the contact lasts about 100 steps
    e = sim.energy()
    assert e["elastic"] == 0.0 and e["work_external"] == 0.0  # over; a wall at rest
    assert e["dissipated_damping"] > 0.3 * k0  # e = 0.73 (ζ = 0.1), 0.37 (ζ = 0.3)
    err = abs(e["kinetic"] + e["dissipated_damping"] - k0) / e["dissipated_damping"]
    assert err < (w0 * dt) ** 2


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
