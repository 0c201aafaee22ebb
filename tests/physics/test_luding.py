"""Luding's elasto-plastic adhesive contact (eq. 10 of the seed) against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem import BondemInputError
from conftest import pair_sim

R, RHO = 1e-3, 2500.0
M_EFF = RHO * math.pi * R**2 / 2
K1, K2, KC = 1e5, 5e5, 1e5


def luding_reference(ov, dmax, k1=K1, k2=K2, kc=KC):
    """Eq. 10 written out independently: (force, new δmax) at overlap ov."""
    d0 = (1 - k1 / k2) * dmax
    if k2 * (ov - d0) >= k1 * ov:
        return k1 * ov, ov
    if k2 * (ov - d0) > -kc * ov:
        return k2 * (ov - d0), dmax
    return -kc * ov, ov * (k2 + kc) / (k2 - k1)


def quasi_static(path, skin=None, **model):
    """Impose the overlap path (m) on a pair; returns the normal force at each point."""
    model = model or dict(k1=K1, k2=K2, kc=KC)
    sim = bondem.Simulation(contact=bondem.contact.Luding(**model), skin=skin)
    sim.add_particles(x=[[0.0, 0.0], [2 * R, 0.0]], radius=R, density=RHO)
    sim.fix([0, 1])
    out = []
    for ov in path:
        sim.particles.x[1, 0] = 2 * R - ov
        sim.run(1)  # one step at rest: the law is evaluated at exactly this overlap
        out.append(sim.particles.force[1, 0])
    return np.array(out), sim


def test_cycle_follows_eq10_with_memory():
    dmax1 = 4e-6
    up = np.linspace(0, dmax1, 41)[1:]
    down = np.linspace(dmax1, 0.2e-6, 40)[1:]
    reload = np.linspace(0.2e-6, 6e-6, 60)[1:]
    path = np.concatenate([up, down, reload])
    f, _ = quasi_static(path)
    ref, dmax = [], 0.0
    for ov in path:
        fr, dmax = luding_reference(ov, dmax)
        ref.append(fr)
    np.testing.assert_allclose(f, ref, rtol=1e-12, atol=1e-12)
    # landmarks of the closed form
    d0 = (1 - K1 / K2) * dmax1
    dmin = (K2 - K1) * dmax1 / (K2 + KC)
    fmin = -KC * dmin
    i0 = np.argmin(abs(down - d0))
    assert f[len(up) + i0] == pytest.approx(K2 * (down[i0] - d0), rel=1e-12)
    assert abs(K2 * (down[i0] - d0)) < K2 * abs(down[1] - down[0])  # force ~0 at δ0
    assert f[len(up):len(up) + len(down)].min() == pytest.approx(fmin, rel=2e-2)  # sampled
    # reloading from the adhesive branch follows slope k2 again, then k1 past the memory
    re = f[len(up) + len(down):]
    dre = reload
    assert np.all(np.diff(re) > 0)
    past = dre > 5e-6
    np.testing.assert_allclose(re[past], K1 * dre[past], rtol=1e-12)


def test_history_survives_rebuilds():
    path = np.concatenate([np.linspace(0, 4e-6, 30), np.linspace(4e-6, 1e-6, 30)])
    f_big, _ = quasi_static(path, skin=1e-4)
    f_tiny, sim = quasi_static(path, skin=1e-9)
    assert sim.n_rebuilds > 20
    np.testing.assert_array_equal(f_big, f_tiny)


def cycle_energy(k1, k2, kc, dmax):
    """Energy lost in loading 0 -> δmax along k1 and unloading to separation (closed form):
    ½ k1 δmax² - [½ k1²/k2 δmax² - ½ k2 (δmin - δ0)² - ½ kc δmin²]."""
    d0 = (1 - k1 / k2) * dmax
    dmin = (k2 - k1) * dmax / (k2 + kc)
    back = 0.5 * k1**2 / k2 * dmax**2 - 0.5 * k2 * (dmin - d0) ** 2 - 0.5 * kc * dmin**2
    return 0.5 * k1 * dmax**2 - back


def test_closed_cycle_dissipation_equals_enclosed_area():
    dmax = 4e-6
    sim = bondem.Simulation(contact=bondem.contact.Luding(k1=K1, k2=K2, kc=KC))
    sim.add_particles(x=[[0.0, 0.0], [2 * R, 0.0]], radius=R, density=RHO)
    v = dmax / (4000 * sim.dt)  # 4000 steps in, 4000+ out: quasi-static, fine quadrature
    sim.fix([0])
    sim.prescribe([1], velocity=(-v, 0.0), omega=0.0)
    sim.run(4000)
    sim.prescribe([1], velocity=(v, 0.0))
    b0 = sim.energy()["balance"]
    sim.run(4400)  # past separation
    e = sim.energy()
    assert e["elastic"] == 0.0  # separated: nothing stored
    area = cycle_energy(K1, K2, KC, dmax)
    # the driver's work is a trapezoid sum (O(dt²)); the law is exact piecewise-linear
    assert e["work_external"] == pytest.approx(area, rel=1e-3)
    assert e["dissipated_plastic_contacts"] == pytest.approx(area, rel=1e-3)
    assert abs(e["balance"] - b0) < 1e-3 * area


def restitution_closed_form(k1, k2, kc):
    """e² = [k1² (k2 + kc) - (k2 - k1)² kc] / (k1 k2 (k2 + kc)); e = 0 (sticking) if <= 0."""
    e2 = (k1**2 * (k2 + kc) - (k2 - k1) ** 2 * kc) / (k1 * k2 * (k2 + kc))
    return math.sqrt(e2) if e2 > 0 else 0.0


def collide(v, steps_per_contact=4000, **model):
    model = model or dict(k1=K1, k2=K2, kc=KC)
    tc = math.pi * math.sqrt(M_EFF / model["k1"])
    sim = pair_sim(bondem.contact.Luding(**model), dt=tc / steps_per_contact, gap=0.0, v=v)
    sim.run(6 * steps_per_contact)
    vr = sim.particles.v[0, 0] - sim.particles.v[1, 0]
    return -vr / v, sim


@pytest.mark.parametrize("kc", [0.0, 1e4, 2e4])
def test_restitution_constant_k2_is_velocity_independent(kc):
    es = [collide(v, k1=K1, k2=K2, kc=kc)[0] for v in (0.01, 0.3)]
    e_cf = restitution_closed_form(K1, K2, kc)
    if kc == 0.0:
        assert e_cf == pytest.approx(math.sqrt(K1 / K2), rel=1e-14)
    # branch switches are resolved to one step (of 4000 per contact): error ~ 1e-3
    assert es[0] == pytest.approx(e_cf, abs=2e-3)
    assert es[0] == pytest.approx(es[1], abs=1e-9)  # a linear law has no velocity scale


def test_sticking_regime_agglomerates():
    kc = 4e5  # (k2-k1)² kc >= k1² (k2+kc): e² <= 0
    assert restitution_closed_form(K1, K2, kc) == 0.0
    _, sim = collide(0.1, k1=K1, k2=K2, kc=kc)
    # the pair stays together: it oscillates inside the adhesive well and never separates
    for _ in range(5):
        sim.run(5000)
        assert len(sim.contacts()["i"]) == 1
    # just outside the regime it separates
    kc_free = 0.9 * (K1**2 * K2) / ((K2 - K1) ** 2 - K1**2)  # e² > 0 below this kc
    assert restitution_closed_form(K1, K2, kc_free) > 0
    _, sim = collide(0.1, k1=K1, k2=K2, kc=kc_free)
    assert len(sim.contacts()["i"]) == 0


def independent_collision(v, k1, k2max, kc, phi_f, r_eff, n=200_000):
    """Fine-step leapfrog of the Luding collision with its own implementation of the law."""
    tc = math.pi * math.sqrt(M_EFF / k1)
    dt = 3 * tc / n
    dstar = k2max / (k2max - k1) * phi_f * 2 * r_eff
    x, u, dmax = 0.0, v, 0.0  # overlap and its rate
    for _ in range(n):
        x += dt * u
        k2 = k2max if dmax >= dstar else k1 + (k2max - k1) * dmax / dstar
        d0 = (1 - k1 / k2) * dmax
        if k2 * (x - d0) >= k1 * x:
            f, dmax = k1 * x, x
        elif k2 * (x - d0) > -kc * x:
            f = k2 * (x - d0)
        else:
            f = -kc * x
            dmax = x * (k2 + kc) / (k2 - k1)
        if x <= 0:
            return -u / v
        u -= dt * f / M_EFF
    raise AssertionError("no separation")


def test_k2_of_dmax_makes_restitution_velocity_dependent():
    phi_f = 0.05  # δ* = k2/(k2-k1) φ_f 2R* = 62 µm: the impacts below reach 10-160 µm
    es, refs = [], []
    for v in (0.05, 0.2, 0.8):
        e, _ = collide(v, k1=K1, k2=K2, kc=0.0, phi_f=phi_f)
        es.append(e)
        refs.append(independent_collision(v, K1, K2, 0.0, phi_f, R / 2))
    assert es[0] > es[1] > es[2]  # softer unloading at small impacts: more elastic
    np.testing.assert_allclose(es, refs, atol=3e-3)  # one-step branch resolution, see above


def test_reduces_to_linear_contact():
    x = np.array([[0.0, 0.0], [1.9e-3, 0.5e-3]])
    v = np.array([[0.1, 0.02], [-0.05, 0.03]])
    finals = []
    for model in (bondem.contact.Luding(k1=K1, k2=K1, kc=0.0, friction=0.3,
                                        damping_ratio=0.2),
                  bondem.contact.Linear(kn=K1, friction=0.3, damping_ratio=0.2)):
        sim = bondem.Simulation(contact=model, dt=2e-7)
        sim.add_particles(x=x, radius=[1e-3, 0.95e-3], density=RHO, v=v, omega=[20.0, -5.0])
        sim.run(3000)
        finals.append(np.column_stack([sim.particles.x, sim.particles.v, sim.particles.omega]))
    np.testing.assert_allclose(finals[0], finals[1], rtol=1e-12, atol=1e-18)


def test_bad_parameters():
    with pytest.raises(BondemInputError, match="k1=.*> k2"):
        bondem.contact.Luding(k1=2.0, k2=1.0)
    with pytest.raises(BondemInputError, match="kc=-1"):
        bondem.contact.Luding(k1=1.0, k2=2.0, kc=-1.0)
    with pytest.raises(BondemInputError, match="phi_f=0"):
        bondem.contact.Luding(k1=1.0, k2=2.0, phi_f=0.0)
