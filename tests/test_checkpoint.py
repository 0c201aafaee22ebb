"""Checkpoints: a run resumed from a checkpoint continues bitwise as if never stopped."""

from __future__ import annotations

import numpy as np
import pytest

import bondem
from bondem import BondemInputError
from conftest import random_packing


def luding_box(rng):
    x, r = random_packing(rng, n=150, box=0.03)
    model = bondem.contact.Luding(k1=2e4, k2=1e5, kc=1e4, friction=0.4, damping_ratio=0.2,
                                  rolling_stiffness=1e-5, rolling_friction=0.05)
    sim = bondem.Simulation(contact=model, gravity=(0.0, -9.81), local_damping=0.1)
    sim.add_particles(x=x, radius=r, density=1500.0)
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(1, 0)))
    sim.add_wall(bondem.walls.Line(point=(0.03, 0), normal=(-1, 0)))
    sim.add_wall(bondem.walls.Line(point=(0, 0.03), normal=(0, -1), velocity=(0.0, -0.05)))
    return sim


def snapshot(sim):
    p = sim.particles
    e = sim.energy()
    return np.concatenate([p.x.ravel(), p.v.ravel(), p.theta, p.omega, p.force.ravel(),
                           sim.bonds.state.ravel(), [e["balance"], sim.time],
                           *(w.force for w in sim.walls)])


def test_resume_is_bitwise_identical_with_luding_memory(rng, tmp_path):
    ref = luding_box(rng)
    rng2 = np.random.default_rng(12345)
    run = luding_box(rng2)
    ref.run(6000)
    run.run(2500)
    run.save_checkpoint(tmp_path / "ck.pkl")
    del run
    resumed = bondem.Simulation.load_checkpoint(tmp_path / "ck.pkl")
    assert resumed.contacts()["dmax"].max() > 0  # the plastic memory was saved
    resumed.run(3500)
    assert np.array_equal(snapshot(ref), snapshot(resumed))


def test_resume_is_bitwise_identical_with_bonds(tmp_path):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent / "bonds"))
    from test_sample import glued_sample

    ref, run = glued_sample(), glued_sample()
    ref.run(3000)
    run.run(1700)
    run.save_checkpoint(tmp_path / "ck.pkl")
    resumed = bondem.Simulation.load_checkpoint(tmp_path / "ck.pkl")
    resumed.run(1300)
    assert np.sum(~ref.bonds.intact) > 0
    assert np.array_equal(snapshot(ref), snapshot(resumed))
    np.testing.assert_array_equal(ref.breaks["step"], resumed.breaks["step"])


def test_checkpoint_is_written_atomically(tmp_path, rng):
    sim = luding_box(rng)
    sim.run(10)
    target = tmp_path / "ck.pkl"
    sim.save_checkpoint(target)
    sim.save_checkpoint(target)  # overwrite: never a partial file in between
    assert [p.name for p in tmp_path.iterdir()] == ["ck.pkl"]
    sim.walls[3].set_velocity(lambda t: (0.0, -0.05))
    with pytest.raises(BondemInputError, match="module-level"):
        sim.save_checkpoint(tmp_path / "bad.pkl")
    assert [p.name for p in tmp_path.iterdir()] == ["ck.pkl"]


def test_written_files_get_normal_permissions(tmp_path):
    import os

    from bondem.io import atomic_write

    atomic_write(tmp_path / "a.txt", b"x")
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~umask
