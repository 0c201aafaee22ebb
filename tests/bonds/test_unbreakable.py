"""``bonds.Unbreakable()`` (and ``criterion=None``): a bond that never fails."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import KN, KR, KT, bonded_pair

import bondem
from bondem.bonds import BondModel, Damage, LinearElastic, Plasticity, Thresholds, Unbreakable
from bondem.bonds.criteria import THRESHOLDS

# the strengths of test_failure.py, for scale
FN, FT, MC = 2.0, 1.0, 4e-4


def test_unbreakable_is_all_infinite_and_says_so():
    c = Unbreakable()
    assert (c.fn_c, c.fc_c, c.ft_c, c.m_c) == (math.inf,) * 4
    assert c.kind == THRESHOLDS
    assert repr(c) == "Unbreakable()"
    law = LinearElastic(kn=KN, kt=KT, kr=KR)
    assert repr(BondModel(law, criterion=None).criterion) == "Unbreakable()"
    with pytest.raises(TypeError):  # no default: a forgotten criterion is not unbreakable
        BondModel(law)
    assert isinstance(BondModel(law, Unbreakable()).criterion, bondem.bonds.Unbreakable)
    assert repr(Thresholds()) == "Thresholds(fn_c=inf, fc_c=inf, ft_c=inf, m_c=inf)"
    with pytest.raises(bondem.BondemInputError, match=r"criterion='x': expected .*Unbreakable"):
        BondModel(law, criterion="x")


@pytest.mark.parametrize("criterion, inelastic", [
    (Unbreakable(), {}), (None, {}), (Thresholds(), {}),
    (Unbreakable(), dict(damage=Damage(2.0))),
    (Unbreakable(), dict(plasticity=Plasticity(0.5, 1.0))),
], ids=["Unbreakable", "None", "Thresholds()", "Unbreakable+damage", "Unbreakable+plasticity"])
def test_unbreakable_bond_survives_any_load(criterion, inelastic):
    sim = bonded_pair(criterion, **inelastic)
    dt = sim.dt
    steps = 2000
    # open by 0.1 R, shear by 0.1 R and twist by 0.2 rad over the run: N, T, M end 50, 50 and
    # 100 times the strengths of test_failure.py
    v = 1e-4 / (steps * dt)
    sim.prescribe([0], velocity=(0.0, 0.0), omega=0.0)
    sim.prescribe([1], velocity=(v, v), omega=0.2 / (steps * dt))
    seen = []

    def check(s):
        b = s.bonds
        seen.append((bool(b.intact[0]), b.kappa[0], b.kappa_n[0], b.kappa_t[0], b.kappa_m[0],
                     b.damage[0]))

    sim.run(steps, callback=check, every=50)
    seen = np.array(seen)
    assert seen[:, 0].all()  # intact at every check
    # κ of all-infinite strengths: inverse strengths 0, every term 0, κ = 0 - 1 exactly
    np.testing.assert_array_equal(seen[:, 1], -1.0)
    np.testing.assert_array_equal(seen[:, 2:], 0.0)  # terms and damage
    b = sim.bonds
    assert len(sim.breaks["step"]) == 0 and list(b.mode) == ["none"]
    # the bond really is loaded far beyond any strength (elastic: ζ = 0 and no yield)
    assert abs(b.fn[0]) > 40 * FN and abs(b.ft[0]) > 40 * FT and abs(b.moment[0]) > 80 * MC
    # the loads are the elastic law's, k δ on the reported displacements (no dashpot, no
    # damage, no yield): one product each, 1e-14 relative
    assert abs(b.fn[0]) == pytest.approx(KN * abs(b.dn[0]), rel=1e-14)
    assert abs(b.ft[0]) == pytest.approx(KT * abs(b.dt[0]), rel=1e-14)
    assert abs(b.moment[0]) == pytest.approx(KR * abs(b.theta[0]), rel=1e-14)
    assert b.dn[0] > 0.9e-4  # opened (tension)
    np.testing.assert_array_equal(b.plastic, 0.0)
