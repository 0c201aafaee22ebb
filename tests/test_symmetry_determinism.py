"""i<->j symmetry, rigid-motion objectivity, bitwise determinism (threads, split runs)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

import bondem
from conftest import random_packing


def two_disks(order, model):
    x = np.array([[0.0, 0.0], [1.9e-3, 0.4e-3]])
    r = np.array([1.0e-3, 0.95e-3])
    v = np.array([[0.1, 0.02], [-0.05, 0.03]])
    w = np.array([30.0, -12.0])
    sim = bondem.Simulation(contact=model, dt=1e-6)
    sim.add_particles(x=x[order], radius=r[order], density=2500.0, v=v[order], omega=w[order])
    return sim


@pytest.mark.parametrize("model", [
    bondem.contact.Linear(kn=1e5, friction=0.3, damping_ratio=0.2, rolling_stiffness=1e-4,
                          rolling_friction=0.1),
    bondem.contact.Hertz(young=1e8, poisson=0.25, friction=0.3, restitution=0.7,
                         rolling_stiffness=1e-4, rolling_friction=0.1)],
    ids=["linear", "hertz"])
def test_swapping_particles_gives_same_forces(model):
    a = two_disks([0, 1], model)
    b = two_disks([1, 0], model)
    for sim in (a, b):
        sim.run(200)  # the tangential spring and rolling moment build history
    pa, pb = a.particles, b.particles
    fa = np.column_stack([pa.force, pa.torque])
    fb = np.column_stack([pb.force, pb.torque])[[1, 0]]
    scale = np.abs(fa).max()
    assert scale > 0
    # the same physics evaluated with the roles swapped: only the order of a few additions
    # differs, so agreement is to round-off
    assert np.abs(fa - fb).max() < 1e-12 * scale
    assert np.abs(pa.x - pb.x[[1, 0]]).max() < 1e-15


def test_objectivity_under_rigid_motion():
    # a pair rotated and translated rigidly (positions, velocities) gives rotated forces
    model = bondem.contact.Linear(kn=1e5, friction=0.3, damping_ratio=0.2)
    base = two_disks([0, 1], model)
    base.run(100)
    phi = 0.7
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    x = np.array([[0.0, 0.0], [1.9e-3, 0.4e-3]]) @ rot.T + np.array([0.3, -2.0])
    v = np.array([[0.1, 0.02], [-0.05, 0.03]]) @ rot.T
    moved = bondem.Simulation(contact=model, dt=1e-6)
    moved.add_particles(x=x, radius=np.array([1.0e-3, 0.95e-3]), density=2500.0, v=v,
                        omega=[30.0, -12.0])
    moved.run(100)
    f0 = base.particles.force @ rot.T
    assert np.abs(moved.particles.force - f0).max() < 1e-9 * np.abs(f0).max()
    assert np.abs(moved.particles.torque - base.particles.torque).max() < \
        1e-9 * np.abs(base.particles.torque).max()


def settle(threads, rng_seed=7, split=None, n=400):
    rng = np.random.default_rng(rng_seed)
    x, r = random_packing(rng, n=n, box=0.06)
    model = bondem.contact.Linear(kn=1e5, friction=0.5, damping_ratio=0.1,
                                  rolling_stiffness=1e-4, rolling_friction=0.05)
    sim = bondem.Simulation(contact=model, gravity=(0.0, -9.81), threads=threads,
                            local_damping=0.02)
    sim.add_particles(x=x, radius=r, density=2500.0)
    for point, normal in (((0, 0), (0, 1)), ((0, 0), (1, 0)), ((0.06, 0), (-1, 0))):
        sim.add_wall(bondem.walls.Line(point=point, normal=normal))
    for k in split or [3000]:
        sim.run(k)
    p = sim.particles
    # (radius, mass and id too: the arrays a run never writes come back by another path)
    return np.concatenate([p.x.ravel(), p.v.ravel(), p.omega, p.theta, p.force.ravel(),
                           p.radius, p.mass, p.id, [sim.energy()["balance"],
                                                    sim.walls[0].force[1]]])


def test_same_inputs_same_trajectory_bitwise():
    assert np.array_equal(settle(1), settle(1))


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 cores")
def test_thread_count_does_not_change_the_trajectory():
    # several strips per phase so both threads work (n large enough for > 2 columns)
    assert np.array_equal(settle(1, n=600), settle(numba.config.NUMBA_NUM_THREADS, n=600))


def test_split_runs_equal_one_run_bitwise():
    assert np.array_equal(settle(1, split=[3000]), settle(1, split=[1000, 1, 1499, 500]))


def test_callbacks_do_not_perturb_the_run():
    rng = np.random.default_rng(3)
    x, r = random_packing(rng, n=150, box=0.04)

    def make():
        sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e5, friction=0.5,
                                                              damping_ratio=0.1),
                                gravity=(0.0, -9.81))
        sim.add_particles(x=x, radius=r, density=2500.0)
        sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
        return sim

    a, b = make(), make()
    a.run(2000)
    seen = []
    b.run(2000, callback=lambda s: seen.append(s.step), every=300)
    assert seen == [300, 600, 900, 1200, 1500, 1800, 2000]
    assert np.array_equal(a.particles.x, b.particles.x)


@pytest.mark.parametrize("local_damping", [0.0, 0.05])
def test_update_without_prescribed_dofs_equals_the_general_one(local_damping):
    # Without prescribed DOFs and external loads the step takes a shorter path
    # (engine.is_plain). Frictionless disks without rolling resistance receive no torque, so
    # holding one particle's rotation at its value (ω = 0) changes no physics but sends every
    # particle through the general path: the trajectories must agree bitwise.
    rng = np.random.default_rng(11)
    x, r = random_packing(rng, n=200, box=0.04)

    def make(hold):
        sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e5, damping_ratio=0.1),
                                gravity=(0.0, -9.81), local_damping=local_damping)
        sim.add_particles(x=x, radius=r, density=2500.0)
        for point, normal in (((0, 0), (0, 1)), ((0, 0), (1, 0)), ((0.04, 0), (-1, 0))):
            sim.add_wall(bondem.walls.Line(point=point, normal=normal))
        if hold:
            sim.prescribe([0], omega=0.0)
        sim.run(3000)
        return sim

    a, b = make(False), make(True)
    pa, pb = a.particles, b.particles
    assert np.abs(pa.v).max() > 0.01  # the disks fell and collided
    assert np.array_equal(pa.x, pb.x) and np.array_equal(pa.v, pb.v)
    assert np.array_equal(pa.omega, pb.omega) and not pa.omega.any()
    assert np.array_equal(a.walls[0].force, b.walls[0].force)
    # the energy sums are added in another order on each path: round-off of the terms
    ea, eb = a.energy(), b.energy()
    for key in ("work_gravity", "dissipated_local_damping", "dissipated_damping"):
        assert ea[key] == pytest.approx(eb[key], rel=1e-12, abs=1e-18), key
