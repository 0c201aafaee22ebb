"""A glued 2D sample in uniaxial compression (the seed's validation test, small): cracks
initiate, the platen force peaks and drops; bitwise determinism with bonds."""

from __future__ import annotations

import numba
import numpy as np
import pytest

import bondem

PITCH = 2e-3


def glued_sample(threads=1, nx=16, ny=24, seed=4):
    rng = np.random.default_rng(seed)
    rows = np.arange(ny)
    x = np.array([((i + 0.5 * (j % 2)) * PITCH + PITCH, (j * np.sqrt(3) / 2) * PITCH + PITCH)
                  for j in rows for i in range(nx)])
    r = rng.uniform(0.45, 0.5, len(x)) * PITCH
    grain = bondem.Material(density=2500.0, friction=0.5)
    smooth = bondem.Material(density=2500.0, friction=0.0)
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6, damping_ratio=0.1),
                            local_damping=0.3, threads=threads)
    sim.add_particles(x=x, radius=r, material=grain)
    ytop = float((x[:, 1] + r).max())
    sim.add_wall(bondem.walls.Line(point=(0, float((x[:, 1] - r).min())), normal=(0, 1),
                                   material=smooth))
    sim.add_wall(bondem.walls.Line(point=(0, ytop), normal=(0, -1), velocity=(0.0, -0.002),
                                   material=smooth))
    model = bondem.bonds.BondModel(
        law=bondem.bonds.LinearElastic(kn=1e6, kt=4e5, kr=0.1, damping_ratio=0.1),
        criterion=bondem.bonds.Paraboloid(fn_c=1.0, ft_c=1.0, m_c=1e-3))
    sim.bond_touching(model, gap=0.12 * PITCH)  # interposed binder across the gaps
    return sim


def compress(sim, steps=6000, every=200):
    hist = []
    sim.run(steps, every=every, callback=lambda s: hist.append(
        (s.walls[1].force[1], int(np.sum(~s.bonds.intact)))))
    return np.array(hist)


def test_glued_sample_cracks_and_fails():
    sim = glued_sample()
    nb = len(sim.bonds)
    assert nb > 2.5 * sim.particles.n  # ~3 bonds per disk: the hexagonal lattice's 6 / 2
    h = compress(sim)
    force, broken = h[:, 0], h[:, 1]
    k = int(np.argmax(force))
    assert 0 < k < len(force) - 1
    assert force[-1] < 0.8 * force[k]  # softening after the peak
    assert 0 < broken[k] < broken[-1]  # cracks start before the peak and grow after it
    log = sim.breaks
    assert len(log["step"]) == broken[-1]
    assert set(log["mode"]) <= {"tension", "shear", "moment", "mixed"}  # never compression
    assert np.all(np.diff(log["step"]) >= 0)
    e = sim.energy()
    assert e["released_bond_breaks"] > 0


def state(sim):
    p = sim.particles
    return np.concatenate([p.x.ravel(), p.v.ravel(), p.omega, sim.bonds.state.ravel(),
                           sim.walls[1].force])


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 cores")
def test_bonded_run_is_bitwise_independent_of_threads():
    a, b = glued_sample(threads=1), glued_sample(threads=2)
    a.run(3000)
    b.run(3000)
    assert np.sum(~a.bonds.intact) > 0
    assert np.array_equal(state(a), state(b))


def test_bonded_split_run_is_bitwise_identical():
    a, b = glued_sample(), glued_sample()
    a.run(3000)
    b.run(1234)
    b.run(1766)
    assert np.array_equal(state(a), state(b))
    np.testing.assert_array_equal(a.breaks["step"], b.breaks["step"])
