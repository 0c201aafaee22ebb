"""Bad input to the 3D API: a BondemInputError naming the parameter, the value and what is
allowed; nothing changed by a refused call."""

from __future__ import annotations

import numpy as np
import pytest
from sphere_cases import model

import bondem
from bondem.spheres import DrivenBox, DrivenSphere, PlaneWall, Simulation
from bondem.validation import BondemInputError


def _sim(**kw):
    sim = Simulation(model(), **kw)
    sim.add_particles([[0.0, 0.0, 0.01], [0.0, 0.0, 0.013]], 1e-3, density=2500.0)
    return sim


@pytest.mark.parametrize("kw, words", [
    (dict(contact="linear"), ["contact=", "Linear"]),
    (dict(gravity=(0.0, -9.81)), ["gravity", "3"]),
    (dict(dt=-1.0), ["dt=-1.0"]),
    (dict(local_damping=1.5), ["local_damping=1.5", "[0, 1)"]),
    (dict(safety=2.0), ["safety=2.0", "(0, 1]"]),
    (dict(threads=0), ["threads"]),
])
def test_constructor(kw, words):
    args = dict(contact=model()) | kw
    with pytest.raises(BondemInputError) as e:
        Simulation(**args)
    for w in words:
        assert w in str(e.value)


def test_twisting_is_refused_in_2d_only():
    m = model()
    Simulation(m)  # 3D: fine
    sim2 = bondem.Simulation(contact=m)
    sim2.add_particles([[0.0, 0.0]], 1e-3, density=2500.0)
    with pytest.raises(BondemInputError, match="3D only"):
        sim2.run(1)


@pytest.mark.parametrize("call, words", [
    (lambda s: s.add_particles([[0, 0], [1, 1]], 1e-3, density=1.0), ["x", "3"]),
    (lambda s: s.add_particles([[0, 0, 0]], -1.0, density=1.0), ["radius[0]=-1.0", "> 0"]),
    (lambda s: s.add_particles([[0, 0, 0]], 1e-3), ["density=", "mass=", "material="]),
    (lambda s: s.add_particles([[0, 0, 0]], 1e-3, density=1.0, mass=1.0), ["not both"]),
    (lambda s: s.add_particles([[0, 0, 0]], 1e-3, density=1.0, q=[[0, 0, 0, 0]]),
     ["q[0]", "zero quaternion"]),
    (lambda s: s.add_particles([[np.nan, 0, 0]], 1e-3, density=1.0), ["x", "nan"]),
    (lambda s: s.add_particles([[2e6, 0, 0]], 1e-3, density=1.0), ["x[0, 0]=2000000.0",
                                                                   "1e+09"]),
    (lambda s: s.prescribe([5], velocity=(0, 0, 0)), ["particle 5", "0..1"]),
    (lambda s: s.prescribe([0], velocity=(0, 0)), ["velocity=", "(x, y, z)"]),
    (lambda s: s.prescribe([0.5], omega=(0, 0, 1)), ["ids=", "integer"]),
    (lambda s: s.release([0], dofs=["w"]), ["'w'", "rz"]),
    (lambda s: s.add_wall("floor"), ["wall=", "PlaneWall"]),
    (lambda s: s.run(-1), ["steps=-1"]),
    (lambda s: s.run(10, every=0), ["every=0"]),
    (lambda s: s.run(10, callback=3), ["callback=3"]),
])
def test_methods(call, words):
    sim = _sim()
    before = sim.particles.n
    with pytest.raises(BondemInputError) as e:
        call(sim)
    for w in words:
        assert w in str(e.value), str(e.value)
    assert sim.particles.n == before


@pytest.mark.parametrize("make, words", [
    (lambda: PlaneWall((0, 0, 0), (0, 0, 0)), ["PlaneWall.normal", "non-zero"]),
    (lambda: PlaneWall((0, 0), (0, 0, 1)), ["PlaneWall.point"]),
    (lambda: DrivenSphere((0, 0, 0), 0.0), ["DrivenSphere.radius=0.0"]),
    (lambda: DrivenBox((0, 0, 0), (1, 0, 1)), ["DrivenBox.half_size", "> 0"]),
    (lambda: PlaneWall(velocity=(1, 2)), ["PlaneWall.velocity"]),
])
def test_walls(make, words):
    with pytest.raises(BondemInputError) as e:
        make()
    for w in words:
        assert w in str(e.value), str(e.value)


def test_state_refused_at_the_run():
    sim = _sim(dt=1e-6)
    sim.add_wall(PlaneWall((0, 0, 0.012), (0, 0, 1)))  # particle 0 is behind it
    with pytest.raises(BondemInputError, match="particle 0 is on or behind wall 0"):
        sim.run(1)
    sim = _sim(dt=1e-6)
    sim.particles.x[1] = sim.particles.x[0]
    with pytest.raises(BondemInputError, match="coincident centres"):
        sim.run(1)
    sim = _sim(dt=1.0)
    with pytest.raises(BondemInputError, match="above the stable time step"):
        sim.run(1)
    sim = _sim()
    sim.particles.q[0] = [2.0, 0, 0, 0]
    with pytest.raises(BondemInputError, match="unit quaternions"):
        sim.run(1)

    def bad(t):
        raise RuntimeError("no")

    with pytest.raises(BondemInputError, match="PlaneWall.velocity: the velocity function"):
        _sim().add_wall(PlaneWall((0, 0, 0), (0, 0, 1), velocity=bad))
