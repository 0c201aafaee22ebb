"""Walls and driven bodies: a sphere squeezed between a floor and a driven platen (a box,
or a spherical indenter) moving with a function of time; its static load in closed form,
the walls' work in the energy balance, a checkpoint of the moving wall resumed bitwise."""

from __future__ import annotations

import numpy as np
import pytest
from sphere_cases import state

import bondem
from bondem.spheres import DrivenBox, DrivenSphere, PlaneWall, Simulation

R = 1e-3
KN = 1e4
DT = 2e-6
N_MOVE = 500  # steps of the platen's motion
U = 0.01  # its speed [m/s]: δ = N_MOVE DT U = 1e-5 m (1 % of R)


def platen_velocity(t):
    """Down at U until N_MOVE steps, then at rest (a module-level function: checkpoints
    store it by name)."""
    return (0.0, 0.0, -U) if t < N_MOVE * DT else (0.0, 0.0, 0.0)


def squeeze(body: str) -> Simulation:
    sim = Simulation(bondem.contact.Linear(kn=KN, friction=0.3, damping_ratio=0.5), dt=DT)
    sim.add_particles([[0.0, 0.0, R]], R, density=2500.0)
    sim.add_wall(PlaneWall((0, 0, 0), (0, 0, 1)))
    if body == "box":
        sim.add_wall(DrivenBox((0, 0, 2 * R + 0.5 * R), (5 * R, 5 * R, 0.5 * R),
                               velocity=platen_velocity))
    else:
        sim.add_wall(DrivenSphere((0, 0, 4 * R), 2 * R, velocity=platen_velocity))
    return sim


@pytest.mark.parametrize("body", ["box", "sphere"])
def test_sphere_squeezed_by_a_driven_body(body):
    """Two equal linear springs in series: at rest the sphere sits midway, each contact
    overlaps δ/2 and carries k_n δ/2 (the body is pushed up, the floor down); the walls'
    work is what the springs store plus what the dashpots dissipated (balance to second
    order). The motion settles as exp(-√2 ζ ω t) (ω = sqrt(2 k_n / m)): after 10^4 steps
    beyond the move that is below 1e-30, so the load is exact to round-off: 1e-9."""
    sim = squeeze(body)
    z0 = sim.walls[1].point[2]
    sim.run(N_MOVE + 10_000)
    delta = z0 - sim.walls[1].point[2]
    assert abs(delta - N_MOVE * DT * U) < 1e-15
    f = KN * delta / 2
    assert abs(sim.walls[1].force[2] - f) < 1e-9 * f
    assert abs(sim.walls[0].force[2] + f) < 1e-9 * f
    assert abs(sim.particles.x[0, 2] - (R - delta / 2)) < 1e-9 * R
    e = sim.energy()
    assert abs(e["elastic"] - 2 * 0.5 * KN * (delta / 2) ** 2) < 1e-9 * e["elastic"]
    assert e["work_walls"] > e["elastic"]
    assert abs(e["balance"]) < 1e-3 * e["work_walls"]
    # a probe of the state at rest finds the same loads, and advances nothing
    sim.particles.force[:] = 0.0
    sim.compute_forces()
    assert abs(sim.particles.force[0, 2]) < 1e-9 * f
    assert abs(sim.walls[1].force[2] - f) < 1e-9 * f and sim.energy() == e


def test_moving_wall_checkpoint_resumes_bitwise(tmp_path):
    one = squeeze("box")
    one.run(400)
    two = squeeze("box")
    two.run(250)
    two.save_checkpoint(tmp_path / "ck.npz")
    back = Simulation.load_checkpoint(tmp_path / "ck.npz",
                                      functions={"platen_velocity": platen_velocity})
    back.run(150)
    assert np.array_equal(state(back), state(one))
    assert np.array_equal(back.walls[1].point, one.walls[1].point)


def test_hertz_contacts_of_a_plane_and_an_indenter():
    """Hertz between a floor (R* = R) and a driven spherical indenter of radius R_b
    (R* = R R_b/(R + R_b)): at rest both contacts carry the same force, each
    4/3 E* sqrt(R*) ov^{3/2} of its own overlap (E* = E/(2(1 - ν²)), two equal bodies), to
    round-off of the settled state (1e-9)."""
    young, nu, rb = 1e7, 0.3, 3 * R
    sim = Simulation(bondem.contact.Hertz(young=young, poisson=nu, damping_ratio=0.5),
                     dt=DT)
    sim.add_particles([[0.0, 0.0, R]], R, density=2500.0)
    sim.add_wall(PlaneWall((0, 0, 0), (0, 0, 1)))
    sim.add_wall(DrivenSphere((0, 0, 2 * R + rb), rb, velocity=platen_velocity))
    sim.run(N_MOVE + 20_000)
    z = sim.particles.x[0, 2]
    ov_floor = R - z
    ov_top = R + rb - (sim.walls[1].point[2] - z)
    e_star = young / (2 * (1 - nu**2))
    for ov, r_eff, f in ((ov_floor, R, -sim.walls[0].force[2]),
                         (ov_top, R * rb / (R + rb), sim.walls[1].force[2])):
        want = 4.0 / 3.0 * e_star * np.sqrt(r_eff) * ov**1.5
        assert abs(f - want) < 1e-9 * want, (f, want)
    assert ov_top > ov_floor  # the smaller R* carries the same force with more overlap
