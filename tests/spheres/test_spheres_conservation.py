"""Momentum and angular momentum of colliding spheres to round-off; the energy balance of a
settling pile."""

from __future__ import annotations

import numpy as np
import pytest
from sphere_cases import cloud, pile

EPS = np.finfo(float).eps


def _momenta(sim):
    p = sim.particles
    mv = p.mass[:, None] * p.v
    L = np.cross(p.x, mv).sum(axis=0) + (p.inertia[:, None] * p.omega).sum(axis=0)
    # scales: the sums of the magnitudes whose cancellation leaves the totals
    sp = np.abs(mv).sum()
    sl = np.abs(np.cross(p.x, mv)).sum() + np.abs(p.inertia[:, None] * p.omega).sum()
    return mv.sum(axis=0), L, sp, sl


def test_momentum_and_angular_momentum_to_round_off():
    """Every pair applies f and -f and torques with lever arms l_i + l_j = d (the middle of
    the overlap): each kick changes Σ m v by Σ (f - f) h = 0 and L = Σ m x × v + I ω by
    Σ ((x_i - x_j) × f + τ_i + τ_j) h = 0, and the drift leaves L unchanged (x × v += dt
    v × v = 0); only round-off remains, a few ulps of the scale (Σ |m v|, Σ |m x × v| +
    |I ω|) per step: bounded by steps × 8 ε × scale."""
    sim = cloud()
    p0, l0, sp, sl = _momenta(sim)
    steps = 3000
    most = []
    sim.run(steps, callback=lambda s: most.append(len(s.contacts()["i"])), every=300)
    p1, l1, sp1, sl1 = _momenta(sim)
    assert max(most) > 20  # the cloud did collide
    e = sim.energy()
    assert e["dissipated_friction"] > 0 and e["dissipated_rolling"] > 0
    assert e["dissipated_twisting"] > 0
    assert np.abs(p1 - p0).max() < steps * 8 * EPS * max(sp, sp1)
    assert np.abs(l1 - l0).max() < steps * 8 * EPS * max(sl, sl1)


@pytest.mark.parametrize("alpha", [0.0, 0.1])
def test_energy_balance_of_a_settling_pile_closes_to_second_order(alpha):
    """A pile settling under gravity between plane walls: the balance kinetic + elastic +
    dissipated - work stays constant up to the integration error, second order in dt
    (velocity Verlet, every term booked with the trapezoid). Halving dt over the same
    time divides the drift by 4 or more (first order would give 2): the ratio is asserted
    above 3; at dt = 0.2 t_crit the drift is below 2 % of gravity's work. With Cundall's
    local damping α = 0.1 (its dissipation, α |f| |v| dt/2 per half kick, ~20 % of the
    work here) as without."""
    drift = []
    for f in (1, 2):
        sim = pile(local_damping=alpha)
        sim.dt = sim.dt / f
        sim.run(3000 * f)
        e = sim.energy()
        assert e["work_gravity"] > 0 and e["dissipated"] > 0.3 * e["work_gravity"]
        drift.append(e["balance"] / e["work"])
    assert abs(drift[0]) < 0.02, drift
    assert drift[0] / drift[1] > 3.0, drift
    if alpha:
        assert e["dissipated_local_damping"] > 0.1 * e["work"]
