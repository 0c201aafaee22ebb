"""Coulomb friction and rolling on walls, against Newton's laws in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem

R, RHO, G, MU, KN = 1e-3, 2500.0, 9.81, 0.3, 1e6
M = RHO * math.pi * R**2


def disk_on_floor(model, v0=(0.0, 0.0), omega0=0.0, slope_deg=0.0, **kw):
    """A disk resting (at its static overlap) on a line through the origin inclined by
    ``slope_deg``; returns the sim and the downhill unit vector."""
    a = math.radians(slope_deg)
    normal = np.array([-math.sin(a), math.cos(a)])
    downhill = np.array([-math.cos(a), -math.sin(a)])
    ov = M * G * math.cos(a) / KN
    sim = bondem.Simulation(contact=model, gravity=(0.0, -G), **kw)
    sim.add_particles(x=[normal * (R - ov)], radius=R, density=RHO, v=[v0], omega=[omega0])
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=normal))
    return sim, downhill


def test_sliding_block_decelerates_at_mu_g():
    model = bondem.contact.Linear(kn=KN, kt=KN / 2, friction=MU, damping_ratio=0.7)
    sim, _ = disk_on_floor(model, v0=(0.5, 0.0), safety=0.05)
    sim.prescribe([0], omega=0.0)  # no rotation: a block
    t_stop = 0.5 / (MU * G)
    sim.run(int(0.5 * t_stop / sim.dt))
    t = sim.time
    # after the spring's transient (a few steps, ~1e-6 s) v = v0 - μ g t
    assert sim.particles.v[0, 0] == pytest.approx(0.5 - MU * G * t, rel=1e-4)
    sim.run(int(0.6 * t_stop / sim.dt))
    # stuck: what is left is the undamped oscillation of the tangential spring, amplitude
    # (μ m g / k_t) ω_t with ω_t = sqrt(k_t / m)
    assert abs(sim.particles.v[0, 0]) <= MU * M * G / math.sqrt(KN / 2 * M)
    assert sim.particles.x[0, 0] == pytest.approx(0.5**2 / (2 * MU * G), rel=1e-3)
    e = sim.energy()
    # all the initial kinetic energy went into slip (spring energy is ~1e-9 of it)
    assert e["dissipated_friction"] == pytest.approx(0.5 * M * 0.5**2, rel=1e-3)


def test_disk_rolls_down_incline_without_slipping():
    model = bondem.contact.Linear(kn=KN, kt=KN / 2, friction=MU, damping_ratio=0.7)
    slope = 20.0  # tan(20°)/3 = 0.121 < μ: rolling without slip
    sim, down = disk_on_floor(model, slope_deg=slope, safety=0.05)
    x0 = sim.particles.x[0].copy()
    sim.run(20000)
    t = sim.time
    acc = 2.0 / 3.0 * G * math.sin(math.radians(slope))  # disk: I = m R²/2
    s = (sim.particles.x[0] - x0) @ down
    v = sim.particles.v[0] @ down
    # the contact spring adds a small elastic transient (period ~1e-4 s vs t = 0.1 s)
    assert s == pytest.approx(0.5 * acc * t**2, rel=2e-3)
    assert v == pytest.approx(acc * t, rel=2e-3)
    # no slip: no energy lost in slip, and ω R = v up to the undamped tangential spring
    # oscillation excited at release: amplitude (f_t / k_t) ω_t, ω_t = sqrt(3 k_t / m)
    assert sim.energy()["dissipated_friction"] < 1e-6 * 0.5 * M * v**2
    ft = M * G * math.sin(math.radians(slope)) / 3.0
    amp = ft / (KN / 2) * math.sqrt(3 * KN / 2 / M)
    assert sim.particles.omega[0] * R == pytest.approx(v, abs=1.2 * amp)


def test_disk_slides_then_rolls_at_two_thirds_speed():
    model = bondem.contact.Linear(kn=KN, kt=KN / 2, friction=MU, damping_ratio=0.7)
    sim, _ = disk_on_floor(model, v0=(0.3, 0.0), safety=0.05)
    t_slip = 0.3 / (3 * MU * G)  # a = -μg, α R = 2μg: v = ωR at t = v0 / (3 μ g)
    sim.run(int(1.5 * t_slip / sim.dt))
    assert sim.particles.v[0, 0] == pytest.approx(0.2, rel=1e-3)  # v0 / (1 + I/(m R²))
    assert -sim.particles.omega[0] * R == pytest.approx(0.2, rel=2e-3)


def test_rolling_resistance_stops_a_rolling_disk():
    kr, mur = 1e-3, 0.05
    model = bondem.contact.Linear(kn=KN, kt=KN / 2, friction=MU, damping_ratio=0.7,
                                  rolling_stiffness=kr, rolling_friction=mur)
    v0 = 0.05
    sim, _ = disk_on_floor(model, v0=(v0, 0.0), omega0=-v0 / R, safety=0.05)
    # a limiting moment μ_r R f_n with f_n = m g decelerates the rolling disk:
    # (m + I/R²) a = μ_r m g  ->  a = 2/3 μ_r g
    acc = 2.0 / 3.0 * mur * G
    sim.run(int(0.5 * v0 / acc / sim.dt))
    assert sim.particles.v[0, 0] == pytest.approx(v0 - acc * sim.time, rel=5e-3)
    sim.run(int(0.7 * v0 / acc / sim.dt))
    # stopped but for the undamped oscillation of the rolling spring: angle amplitude
    # μ_r R m g / k_r at frequency sqrt(k_r / (I + m R²))
    theta_amp = mur * R * M * G / kr
    v_amp = theta_amp * math.sqrt(kr / (1.5 * M * R**2)) * R
    assert abs(sim.particles.v[0, 0]) <= 1.05 * v_amp
    x1 = sim.particles.x[0, 0]
    sim.run(20000)
    assert abs(sim.particles.x[0, 0] - x1) <= 2.1 * theta_amp * R
