"""Static equilibrium of a pile under gravity."""

from __future__ import annotations

import numpy as np
import pytest

import bondem


def test_pile_floor_carries_total_weight(rng):
    n, width = 150, 0.02
    r = rng.uniform(0.8e-3, 1.2e-3, n)
    pitch = 2.5e-3
    ncol = int(width / pitch)
    k = np.arange(n)
    x = np.column_stack([(k % ncol + 0.5) * pitch + rng.uniform(-1e-4, 1e-4, n),
                         (k // ncol + 0.5) * pitch])
    grain = bondem.Material(density=2500.0, friction=0.5, restitution=0.3)
    smooth = bondem.Material(density=2500.0, friction=0.0, restitution=0.3)
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e5), gravity=(0.0, -9.81),
                            local_damping=0.3)
    sim.add_particles(x=x, radius=r, material=grain)
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1), material=grain))
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(1, 0), material=smooth))
    sim.add_wall(bondem.walls.Line(point=(ncol * pitch, 0), normal=(-1, 0), material=smooth))
    weight = sim.particles.mass.sum() * 9.81
    sim.run(60000)
    e = sim.energy()
    assert e["kinetic"] < 1e-9 * e["work_gravity"]  # at rest
    # frictionless side walls carry no vertical load: the floor takes the whole weight
    # (residual imbalance is the inertia of a pile whose kinetic energy is ~1e-9 of its work)
    assert -sim.walls[0].force[1] == pytest.approx(weight, rel=1e-4)
    assert abs(sim.walls[1].force[1]) < 1e-12 * weight
    # and every particle is in equilibrium: net force ~ 0 compared with its weight
    assert np.abs(sim.particles.force).max() < 1e-3 * sim.particles.mass.min() * 9.81
    # horizontal balance: side walls and floor friction cancel
    fx = sum(w.force[0] for w in sim.walls)
    assert abs(fx) < 1e-4 * weight
    assert sim.walls[1].force[0] < 0 < sim.walls[2].force[0]  # the pile pushes outwards
