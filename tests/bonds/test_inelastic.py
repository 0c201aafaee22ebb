"""Damage and plasticity: force-displacement curves, dissipated energy, brittle limits."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import KN, KT, bonded_pair, drive

from bondem.bonds import Damage, Paraboloid, Plasticity, TensionOnly

FN = 2.0
DC = FN / KN  # onset opening [m]
V = 1e-3


def ramp(sim, to, back=None):
    """Open the bond to ``to`` [m] (then close it back to ``back``), quasi-statically."""
    n1 = int(round(to / (V * sim.dt)))
    rec = drive(sim, velocity=(V, 0.0), steps=n1)
    if back is not None:
        n2 = int(round((to - back) / (V * sim.dt)))
        rec = np.vstack([rec, drive(sim, velocity=(-V, 0.0), steps=n2)])
    return rec


def test_linear_softening_curve_and_energy():
    sf = 3.0
    sim = bonded_pair(TensionOnly(FN), damage=Damage(sf))
    rec = ramp(sim, 1.2 * sf * DC)
    dn, N, intact = rec[:, 1], rec[:, 4], rec[:, 8] == 1
    s = dn / DC
    pre, soft = intact & (s <= 1), intact & (s > 1)
    np.testing.assert_allclose(N[pre], KN * dn[pre], rtol=1e-9)
    # (1 - η) s = (s_f - s)/(s_f - 1): the force falls linearly to zero at s = s_f
    np.testing.assert_allclose(N[soft], FN * (sf - s[soft]) / (sf - 1), rtol=1e-6, atol=1e-9)
    k = int(np.argmax(~intact))
    assert s[k - 1] < sf <= s[k] + 1e-9  # breaks when η reaches 1
    e = sim.energy()
    # all the work went into damage: the area under the curve, ½ f_n^c s_f δ_c (the sum of
    # E0 Δη is a trapezoid rule: error ~ 1/steps² with ~400 softening steps)
    assert e["dissipated_bond_damage"] == pytest.approx(0.5 * FN * sf * DC, rel=1e-4)
    assert sim.breaks["mode"][0] == "tension"


def test_damaged_bond_unloads_along_the_secant():
    sf = 3.0
    sim = bonded_pair(TensionOnly(FN), damage=Damage(sf))
    rec = ramp(sim, 2 * DC, back=0.5 * DC)
    s_max = rec[:, 1].max() / DC
    assert s_max == pytest.approx(2.0, rel=1e-2)
    eta = sf * (s_max - 1) / (s_max * (sf - 1))  # η(s_max) = s_f (s - 1) / (s (s_f - 1))
    back = rec[-50:]
    np.testing.assert_allclose(back[:, 4], (1 - eta) * KN * back[:, 1], rtol=1e-9)
    np.testing.assert_allclose(back[:, 7], eta, rtol=1e-12)  # η stays: memory of s_max
    # energy balance of the bond: work in = stored + dissipated
    e = sim.energy()
    work = np.trapezoid(rec[:, 4], rec[:, 1])
    assert work == pytest.approx(e["elastic_bonds"] + e["dissipated_bond_damage"], rel=2e-3)


def test_exponential_softening():
    sf = 2.0
    sim = bonded_pair(TensionOnly(FN), damage=Damage(sf, law="exponential"))
    rec = ramp(sim, 12 * DC)
    s, N, intact = rec[:, 1] / DC, rec[:, 4], rec[:, 8] == 1
    soft = intact & (s > 1)
    np.testing.assert_allclose(N[soft], FN * np.exp(-(s[soft] - 1) / (sf - 1)), rtol=1e-6)
    assert not intact[-1]  # broken once η reached 0.999


@pytest.mark.parametrize("inelastic", [dict(damage=Damage(1.0)),
                                       dict(plasticity=Plasticity(0.5, ultimate=0.0))],
                         ids=["damage", "plastic"])
def test_limits_reduce_to_the_brittle_bond(inelastic):
    ref = bonded_pair(TensionOnly(FN))
    r0 = ramp(ref, 1.5 * DC)
    sim = bonded_pair(TensionOnly(FN), **inelastic)
    r1 = ramp(sim, 1.5 * DC)
    assert np.argmax(r0[:, 8] == 0) == np.argmax(r1[:, 8] == 0)  # same breaking step
    np.testing.assert_allclose(r1[:, 4], r0[:, 4], rtol=1e-12)


def test_plastic_hardening_curve_unloading_and_energy():
    h, pu = 0.5, 2.0
    sim = bonded_pair(TensionOnly(FN), plasticity=Plasticity(hardening=h, ultimate=pu))
    rec = ramp(sim, 2.5 * DC, back=1.5 * DC)
    dn, N = rec[:, 1], rec[:, 4]
    n_up = int(round(2.5 * DC / (V * sim.dt)))
    up = slice(0, n_up)
    flow = dn[up] > DC
    # N = (f_n^c + h k_n δ) / (1 + h) while flowing (linear hardening, see inelastic.py);
    # the hardening is explicit (q from the last step's p): it lags one step's increment
    lag = h * KN * V * sim.dt
    np.testing.assert_allclose(N[up][flow], (FN + h * KN * dn[up][flow]) / (1 + h),
                               atol=1.01 * lag)
    # unloading is elastic with the plastic opening kept
    dp = sim.bonds.plastic[0, 0]
    top = int(np.argmax(dn))
    assert dp == pytest.approx(dn[top] - N[top] / KN, rel=1e-9)
    assert N[top] == pytest.approx((FN + h * KN * dn[top]) / (1 + h), abs=1.01 * lag)
    np.testing.assert_allclose(N[n_up + 5:], KN * (dn[n_up + 5:] - dp), rtol=1e-9)
    # plastic work ∫ N dδ^p = f_n^c δp + ½ h k_n δp²
    e = sim.energy()
    assert e["dissipated_bond_plastic"] == pytest.approx(FN * dp + 0.5 * h * KN * dp**2,
                                                          rel=2e-3)
    # and it breaks at p = δp / δ_c = p_u
    ramp(sim, 5 * DC)
    assert not sim.bonds.intact[0]
    # p = δp / δ_c reaches p_u within one step's plastic increment (V dt / (1 + h) / δ_c)
    assert sim.bonds.plastic[0, 0] == pytest.approx(pu * DC, abs=1.01 * V * sim.dt)


def test_paraboloid_plastic_flow_stays_on_the_surface():
    ft_c, m_c = 1.0, 1e-3
    sim = bonded_pair(Paraboloid(FN, ft_c, m_c), plasticity=Plasticity(0.0))
    sim.prescribe([0], velocity=(0, 0), omega=0)
    sim.prescribe([1], velocity=(0.0, V), omega=0.0)
    rec = []
    sim.run(int(3 * ft_c / KT / (V * sim.dt)), every=20,
            callback=lambda s: rec.append((s.bonds.kappa[0], *s.bonds.plastic[0],
                                          s.bonds.fn[0], s.bonds.ft[0])))
    rec = np.array(rec)
    flowing = rec[:, 2] != 0
    assert flowing.sum() > 10
    # the state stays on κ = 0 (return mapping to 1e-12 relative)
    kap = (rec[:, 5] / ft_c) ** 2 + rec[:, 4] / FN - 1.0
    assert np.abs(kap[flowing]).max() < 1e-9
    # associated flow: Δδn^p / Δδt^p = (∂κ/∂N) / (∂κ/∂f_t) = (1/f_n^c) / (2 f_t / f_t^c²)
    d = np.diff(rec[flowing][:, 1:3], axis=0)
    ft = rec[flowing][1:, 5]
    ratio = d[:, 0] / d[:, 1]
    np.testing.assert_allclose(ratio, (1 / FN) / (2 * ft / ft_c**2), rtol=2e-2)


def test_bond_energy_balance_in_a_cycle():
    # brittle bond with dashpots on a loaded / unloaded cycle: the driver's work equals the
    # stored plus the dissipated energy
    sim = bonded_pair(TensionOnly(FN), zeta=0.2)
    sim.prescribe([1], velocity=(V, 0.0))
    b0 = sim.energy()["balance"]  # the kinetic energy the prescription gave particle 1
    ramp(sim, 0.8 * DC, back=0.2 * DC)
    e = sim.energy()
    # the driver's work is a trapezoid sum: O(dt²) per step, ~1e-6 of the work here
    assert e["balance"] - b0 == pytest.approx(0.0, abs=1e-4 * e["work_external"])
    assert e["dissipated_bond_damping"] > 0
