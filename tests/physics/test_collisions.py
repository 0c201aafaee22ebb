"""Binary collisions against closed forms: linear spring-dashpot and Hertz."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem.contact.restitution import (
    hertz_collision_closed_form,
    hertz_damped_collision,
    linear_clipped_collision,
    linear_unclipped_restitution,
)
from conftest import pair_sim, record_collision

R, RHO, KN = 1e-3, 2500.0, 1e5
M = RHO * math.pi * R**2  # unit thickness
M_EFF = M / 2


def outgoing(sim):
    v = sim.particles.v
    return v[0, 0] - v[1, 0]


def linear_collision(zeta, steps_per_contact, **model):
    w0 = math.sqrt(KN / M_EFF)
    dt = (math.pi / w0) / steps_per_contact
    model = model or dict(damping_ratio=zeta)
    sim = pair_sim(bondem.contact.Linear(kn=KN, kt=0.0, **model), dt=dt, gap=0.0)
    f, _ = record_collision(sim, 2 * steps_per_contact)
    return -outgoing(sim), np.count_nonzero(f > 0) * dt, w0 * dt


@pytest.mark.parametrize("zeta", [0.05, 0.2, 0.5])
def test_linear_restitution_and_duration(zeta):
    e, duration, w0dt = linear_collision(zeta, 2000)
    e_cf, w0tc = linear_clipped_collision(zeta)
    # the dashpot sees the half-step velocity of velocity Verlet: a first-order error of
    # about ζ ω0 dt in e (measured 0.5-0.95 ζ ω0 dt), hence the tolerance 1.5 ζ ω0 dt
    assert e == pytest.approx(e_cf, rel=1.5 * zeta * w0dt)
    # the closed form is the clipped model's: the unclipped one differs by far more
    assert abs(e_cf - linear_unclipped_restitution(zeta)) > 20 * zeta * w0dt * e_cf
    w0 = math.sqrt(KN / M_EFF)
    assert duration == pytest.approx(w0tc / w0, abs=2 * w0dt / w0)  # sampled once per step


def test_linear_restitution_converges_first_order():
    e_cf, _ = linear_clipped_collision(0.2)
    err1 = linear_collision(0.2, 1000)[0] - e_cf
    err2 = linear_collision(0.2, 2000)[0] - e_cf
    assert err1 / err2 == pytest.approx(2.0, rel=0.05)  # halving dt halves the error


def test_linear_target_restitution_is_realised():
    e, _, w0dt = linear_collision(None, 2000, restitution=0.5)
    zeta = bondem.contact.restitution.linear_zeta_for_restitution(0.5)
    assert e == pytest.approx(0.5, rel=1.5 * zeta * w0dt)  # same first-order error as above


def test_linear_never_attracts():
    w0 = math.sqrt(KN / M_EFF)
    sim = pair_sim(bondem.contact.Linear(kn=KN, damping_ratio=0.9), dt=math.pi / w0 / 2000,
                   gap=0.0)
    f, ov = record_collision(sim, 4000)
    assert f.min() >= 0.0
    # with heavy damping the force vanishes while the disks still overlap
    assert ov[np.flatnonzero(f > 0)[-1] + 1] > 0.0


E_YOUNG, NU = 1e8, 0.3


def hertz_pair(v, restitution=None, steps_per_contact=4000):
    e_star = E_YOUNG / (2 * (1 - NU**2))
    r_eff = R / 2
    tc, dmax = hertz_collision_closed_form(M_EFF, r_eff, e_star, v)
    model = bondem.contact.Hertz(young=E_YOUNG, poisson=NU, restitution=restitution)
    sim = pair_sim(model, dt=tc / steps_per_contact, gap=0.0, v=v)
    return sim, tc, dmax


@pytest.mark.parametrize("v", [0.1, 1.0])
def test_hertz_duration_and_max_overlap(v):
    sim, tc, dmax = hertz_pair(v)
    f, ov = record_collision(sim, 8000)
    dt = sim.dt
    # 2.868 is the closed form's constant to 4 digits (1e-4); sampling adds 2 dt / t_c = 5e-4
    assert np.count_nonzero(f > 0) * dt == pytest.approx(tc, rel=1e-3)
    assert ov.max() == pytest.approx(dmax, rel=1e-4)  # peak sampled to (dt/tc)² ~ 1e-7
    assert -outgoing(sim) / v == pytest.approx(1.0, abs=1e-6)  # elastic: energy error ~(ω dt)²


def test_hertz_restitution_is_constant_and_matches_target():
    es = []
    for v in (0.05, 0.5, 2.0):
        sim, _, _ = hertz_pair(v, restitution=0.5)
        record_collision(sim, 8000)
        es.append(-outgoing(sim) / v)
    # the dashpot c ∝ ov^{1/4} makes e independent of v; the DEM and the calibration ODE
    # integrate the same scale-free equation with 4000 steps per contact (error ~1e-5)
    assert np.ptp(es) < 1e-4
    assert es[0] == pytest.approx(0.5, abs=2e-4)


def test_hertz_calibration_ode_against_scipy():
    from scipy.integrate import solve_ivp

    a = 0.7

    def rhs(t, y):
        x, v = y
        f = max(x, 0.0) ** 1.5 + a * max(x, 0.0) ** 0.25 * v
        return [v, -max(f, 0.0)]

    def released(t, y):  # clipped force vanishes while separating
        return max(y[0], 0) ** 1.5 + a * max(y[0], 0) ** 0.25 * y[1] if t > 0.1 else 1.0

    released.terminal = True
    sol = solve_ivp(rhs, (0, 10), [0.0, 1.0], events=released, rtol=1e-11, atol=1e-13,
                    max_step=1e-3)
    e_ref = -sol.y_events[0][0][1]
    e, _ = hertz_damped_collision(a)
    assert e == pytest.approx(e_ref, rel=1e-5)  # two independent integrators of the same ODE
