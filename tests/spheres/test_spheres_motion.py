"""Free and prescribed motion of spheres: the exact orientation of a free sphere tumbling
many turns, a prescribed rotation turning the quaternion, gravity's free fall, the DOF
flags."""

from __future__ import annotations

import numpy as np
import pytest

import bondem
from bondem.spheres import Simulation

Rotation = pytest.importorskip("scipy.spatial.transform").Rotation


def _model():
    return bondem.contact.Linear(kn=1e4, friction=0.5)


def _canon(q):
    return q * np.where(q[..., :1] < 0, -1.0, 1.0)


def test_free_sphere_tumbling_keeps_the_exact_orientation():
    """A torque-free sphere (isotropic inertia: ω constant in the world frame) turns by
    exp(ω t) ⊗ q0 exactly; the drift q <- exp(ω dt) ⊗ q composes the same rotation each
    step, so only round-off accumulates: a few ulps per step over n = 20 000 steps, below
    n × 4 ε ≈ 2e-11 (the reference's own error, |ω| t ε ≈ 7e-14, is smaller)."""
    w = 2 * np.pi * 50.0 * np.array([0.48, -0.6, 0.64])  # |ω| = 50 turns/s
    q0 = Rotation.from_rotvec([0.3, -1.2, 2.0]).as_quat()[[3, 0, 1, 2]]
    sim = Simulation(_model(), dt=1e-4)
    sim.add_particles([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], 1e-2, density=1000.0,
                      v=[[0.1, 0.2, -0.3], [0.0, 0.0, 0.0]], omega=[w, -w], q=[q0, q0])
    n = 20_000
    sim.run(n // 2)
    sim.run(n // 2)  # split: the same steps
    t = n * 1e-4  # 100 turns
    p = sim.particles
    for k, s in ((0, 1.0), (1, -1.0)):
        want = (Rotation.from_rotvec(s * w * t) * Rotation.from_quat(q0[[1, 2, 3, 0]]))
        err = np.abs(_canon(p.q[k]) - _canon(want.as_quat()[[3, 0, 1, 2]])).max()
        assert err < n * 4 * np.finfo(float).eps, err
    assert np.array_equal(p.omega[0], w) and np.array_equal(p.omega[1], -w)
    # x = Σ dt v: one rounding of |x| per addition at most
    assert np.abs(p.x[0] - np.array([0.1, 0.2, -0.3]) * t).max() < n * np.finfo(float).eps * 0.6


def test_prescribed_rotation_turns_the_quaternion_and_holds_the_dofs():
    """A prescribed ω (world frame) is held against gravity and turns q; a held velocity
    component stays, the free ones fall; release frees them."""
    sim = Simulation(_model(), gravity=(0.0, 0.0, -9.81), dt=1e-4)
    ids = sim.add_particles([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], 1e-2, density=1000.0)
    sim.prescribe([0], velocity=(0.5, None, 0.0), omega=(0.0, 0.0, np.pi))
    sim.run(10_000)  # 1 s: half a turn about z
    p = sim.particles
    assert np.abs(_canon(p.q[0]) - [0.0, 0.0, 0.0, 1.0]).max() < 1e-12
    assert p.v[0].tolist() == [0.5, 0.0, 0.0] and p.omega[0].tolist() == [0.0, 0.0, np.pi]
    # the free sphere falls freely: z = -g t²/2 (velocity Verlet is exact for constant g)
    assert abs(p.x[1, 2] + 0.5 * 9.81) < 1e-9 and abs(p.v[1, 2] + 9.81) < 1e-9
    sim.release(ids[:1], dofs=["z"])
    sim.run(1000)
    assert p is sim.particles and sim.particles.v[0, 2] < 0.0
    assert sim.particles.v[0, 0] == 0.5


def test_driven_spin_on_a_floor_books_the_drivers_work():
    """A sphere spun at a prescribed ω = (0, w, 0) on a frictional floor slides until it
    rolls, v_x = w l (l = R - ov/2 the lever arm), up to the undamped oscillation of the
    tangential spring k_t on the sphere's mass, started by the friction force μ m g at the
    stick: amplitude μ g / sqrt(k_t / m) (1 % here). The floor's friction f accelerates it,
    m dv/dt = f, while the driver does ∫ f w l dt = m w l v_x of work (its reaction
    torque), and slip dissipates ½ m (w l)² until the stick, whatever f(t) did (the belt
    identity). Tolerances: the lever arm's change with the overlap (ov/R ~ 1e-5),
    the tangential spring's stored energy (~1e-4 of it) and the normal settling's
    second-order integration error."""
    from bondem.spheres import PlaneWall

    r, w = 1e-3, 20.0
    sim = Simulation(bondem.contact.Linear(kn=1e4, friction=0.5, damping_ratio=0.5),
                     gravity=(0.0, 0.0, -9.81))
    sim.add_particles([[0.0, 0.0, r]], r, density=2500.0)
    sim.add_wall(PlaneWall((0, 0, 0), (0, 0, 1)))
    sim.prescribe([0], omega=(0.0, w, 0.0))
    sim.run(6000)
    p, e = sim.particles, sim.energy()
    ov = r - p.x[0, 2]
    ve = w * (r - ov / 2)
    m = float(p.mass[0])
    assert abs(p.v[0, 0] - ve) < 1.05 * 0.5 * 9.81 / np.sqrt(5e3 / m)
    assert abs(p.v[0, 1]) < 1e-12
    assert abs(e["dissipated_friction"] - 0.5 * m * ve**2) < 1e-3 * 0.5 * m * ve**2
    assert abs(e["work_external"] - m * ve * p.v[0, 0]) < 1e-3 * m * ve**2
    assert abs(e["balance"] - 0.5 * float(p.inertia[0]) * w**2) < 1e-3 * m * ve**2


def test_external_loads_and_their_work():
    """Constant external force F and torque T on a free sphere: velocity Verlet is exact
    for constant loads (v = F t/m, x = F t²/2m, ω = T t/I), and their work F·Δx + T·Δθ
    is booked exactly with the half-step velocities: the balance is round-off."""
    sim = Simulation(_model(), dt=1e-4)
    sim.add_particles([[0.0, 0.0, 0.0]], 1e-2, density=1000.0)
    p = sim.particles
    p.ext_force[0] = [1e-3, -2e-3, 0.5e-3]
    p.ext_torque[0] = [0.0, 0.0, 1e-7]
    sim.run(1000)
    t, m, inertia = 0.1, float(p.mass[0]), float(p.inertia[0])
    f = np.array([1e-3, -2e-3, 0.5e-3])
    assert np.abs(p.v[0] - f * t / m).max() < 1e-12 * np.abs(f * t / m).max()
    assert np.abs(p.x[0] - f * t**2 / (2 * m)).max() < 1e-12 * np.abs(f * t**2 / m).max()
    assert abs(p.omega[0, 2] - 1e-7 * t / inertia) < 1e-12 * 1e-7 * t / inertia
    e = sim.energy()
    assert abs(e["balance"]) < 1e-12 * e["work_external"]
