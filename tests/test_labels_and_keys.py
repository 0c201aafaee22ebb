"""The small things of issue 27 (point 5): failure labelled by what was seen, ``bondem keys``
with sub-tables and did-you-mean, the strength fit printed to sensible digits with a
warning below 3 seeds, the summary's settings with the values the run resolved."""

from __future__ import annotations

import numpy as np
import pytest

from bondem import BondemInputError
from bondem.campaign import strength
from bondem.cli import main as cli
from bondem.scenarios import failure, keys, lab, schema


def _failure(peak: float, drop: float) -> dict:
    return {"failure": {"step": 10, "strain": drop, "load": 0.7, "strength": 1.0,
                        "strain_at_strength": peak, "step_at_strength": 8, "broken": 5}}


@pytest.mark.parametrize("test", ["uniaxial", "biaxial", "periodic_biaxial", "simple_shear"])
def test_brittle_only_for_a_drop_close_to_the_peak(test):
    """Seen: a biaxial run said "brittle failure" for a drop at 1.8 % strain after a peak at
    0.59 %. Brittle needs the drop within BRITTLE_STRAIN × the strain at the peak."""
    sc = schema.load(None, [f"test={test!r}".replace("'", '"')])
    log = {"step": np.array([5]), "x": np.zeros(1), "y": np.zeros(1),
           "mode": np.array(["tension"], object)}
    slow = failure.describe(sc, {}, _failure(0.0059, 0.018), log, finished=True)
    assert slow["kind"].startswith("strain softening") and "brittle" not in slow["kind"][:20]
    assert slow["post_peak_strain"] == pytest.approx(0.0121)
    fast = failure.describe(sc, {}, _failure(0.0059, 0.0059 * (1 + failure.BRITTLE_STRAIN)),
                            log, finished=True)
    assert fast["kind"].startswith("brittle failure") and fast["valid"] is None
    assert "0.2 × the strain at the peak" in fast["brittle_rule"]


def test_keys_lists_sub_tables_and_suggests_the_closest(capsys):
    names = {r["key"] for r in keys.rows()}
    assert {"bond.damage.softening_ratio", "bond.damage.law", "bond.plasticity.hardening",
            "bond.plasticity.ultimate"} <= names
    assert "bond.damage" in keys.tables() and "bond.plasticity" in keys.tables()
    sub = keys.rows("bond.damage")
    assert [r["key"] for r in sub] == ["bond.damage.softening_ratio", "bond.damage.law"]
    assert sub[0]["default"] == "(required)"
    assert [r["key"] for r in keys.rows("bond.damage.law")] == ["bond.damage.law"]
    with pytest.raises(BondemInputError, match="did you mean 'bond.damage'"):
        keys.rows("bond.damag")
    with pytest.raises(BondemInputError, match="did you mean 'loading'"):
        keys.rows("lodaing")
    assert cli(["keys", "bond.damage"]) == 0
    out = capsys.readouterr().out
    assert "bond.damage.softening_ratio" in out and "bond.fn_c" not in out
    assert cli(["keys", "bond.damag"]) == 2
    assert "did you mean 'bond.damage'" in capsys.readouterr().err


def test_an_unknown_scenario_key_gets_a_did_you_mean():
    with pytest.raises(BondemInputError, match=r"'loading.strain_rat' \(did you mean "
                                               r"'strain_rate'\?\)"):
        schema.load(None, ["loading.strain_rat=1"])
    with pytest.raises(BondemInputError, match=r"did you mean 'softening_ratio'"):
        schema.load(None, ["bond.damage.softening_rato=2"])
    with pytest.raises(BondemInputError) as e:  # nothing close: no suggestion
        schema.load(None, ["loading.zzz=1"])
    assert "did you mean" not in str(e.value)


def test_strength_fit_is_printed_to_sensible_digits_with_a_seed_warning():
    s3 = np.array([1e5, 2e5, 4e5] * 2)
    s1 = strength.envelope(1e5, 30.0, s3) * (1 + 0.05 * np.array([1, -1, 0.5, -0.3, 0.2, -1]))
    two = strength.format_fit("biaxial", "peak", strength.fit(s1, s3, seeds=[1, 1, 1, 2, 2, 2]))
    first, warning = two.splitlines()
    assert first.startswith("biaxial peak: c = 105 kPa (95 %: -14 to 224 kPa), φ = 29.3° "
                            "(95 %: 11.3° to 47.2°), R² = 0.988, 2 seeds")
    assert warning.startswith("warning: biaxial peak: only 2 seed(s)")
    s3 = np.array([1e5, 2e5, 4e5] * 5)
    s1 = strength.envelope(1e5, 30.0, s3) * (1 + 0.03 * np.sin(np.arange(15)))
    five = strength.format_fit("biaxial", "peak", strength.fit(s1, s3,
                                                               seeds=np.repeat(range(5), 3)))
    assert five == ("biaxial peak: c = 98.5 kPa (95 %: 87.3 to 109.6 kPa), φ = 30.3° "
                    "(95 %: 28.5° to 32.1°), R² = 0.995, 5 seeds")
    s1 = strength.envelope(2.5e6, 30.0, 10 * s3) * (1 + 1e-3 * np.sin(np.arange(15)))
    mpa = strength.format_fit("uniaxial", "residual",
                              strength.fit(s1, 10 * s3, seeds=np.repeat(range(5), 3)))
    assert mpa.startswith("uniaxial residual: c = 2.499 MPa (95 %: 2.491 to 2.507 MPa)")


def test_settings_hold_the_resolved_values():
    sc = schema.load(None)
    s = keys.resolved_settings(sc)
    assert sc.contact.damping_ratio is None and s["contact"]["damping_ratio"] == 0.1
    assert s["contact"]["kt"] == 0.5 * sc.contact.kn
    again = schema.validate(s)  # the settings, read back, are the same run
    assert vars(lab.contact_model(again)) == vars(lab.contact_model(sc))
    hertz = schema.load(None, ['contact.law="hertz"', "contact.young=1e9",
                               "contact.poisson=0.2"])
    assert keys.resolved_settings(hertz)["contact"]["damping_ratio"] == 0.0
    assert keys.resolved_settings(hertz)["contact"]["kt"] is None  # Mindlin: not constant
    given = schema.load(None, ["contact.restitution=0.5"])
    assert keys.resolved_settings(given)["contact"]["damping_ratio"] is None
    binder = schema.load(None, ["bond.binder_young=1e9"])
    assert keys.resolved_settings(binder)["bond"]["kn"] is None
    ind = schema.load(None, ['test="indentation"'])
    s = keys.resolved_settings(ind, {"indenter_size": 0.012, "max_depth": 3.2e-3})
    assert s["indenter"] == {**s["indenter"], "size": 0.012, "depth": 3.2e-3}
