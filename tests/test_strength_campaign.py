"""``bondem strength`` end to end on a tiny campaign (issue 18): simple shear at two
confinements × two seeds plus a uniaxial test per seed, on a 2-worker LocalCluster."""

from __future__ import annotations

import json

import pytest

from bondem.campaign import strength_campaign as S
from bondem.cli import main as cli
from bondem.validation import BondemInputError

pytest.importorskip("distributed")

TINY = """
name = "tiny_strength"
scenario = "{base}"
confining_stress = [2e4, 8e4]
seeds = 2

[set]
sample.width = 0.016
sample.height = 0.016
output.vtk_every = 0
output.plots = false

[tests.simple_shear]
loading.max_strain = 0.006

[unconfined.uniaxial]
sample.width = 0.012
sample.height = 0.024
loading.max_strain = 0.0015
"""


def test_a_tiny_strength_campaign_fits_c_and_phi_and_reruns_nothing(tmp_path, capsys):
    from pathlib import Path

    base = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "simple_shear.toml"
    f = tmp_path / "strength.toml"
    f.write_text(TINY.format(base=base.as_posix()))
    out = tmp_path / "out"
    args = ["strength", str(f), "--out", str(out), "--workers", "2", "--no-progress",
            "--dashboard", "none"]
    assert cli(args) == 0
    s = json.loads((out / "strength.json").read_text())
    assert s["campaign"] == {"name": "tiny_strength", "cases": 6, "finished": 6}
    peak = s["tests"]["simple_shear"]["peak"]
    assert len(peak["points"]) == 4
    for p in peak["points"]:  # principal stresses of the sheared state: σ1 > σ_n > σ3
        assert p["sigma1_Pa"] > p["confining_stress_Pa"] * 0.9 > 0
        assert p["sigma1_Pa"] > p["sigma3_Pa"]
        assert p["P_star"] > 0
    fit = peak["fit"]["s1s3"]
    # two confinements, two seeds: a line through scattered points in each plane (the two
    # least-squares lines differ off the envelope: their exactness is test_strength.py's)
    for plane in ("s1s3", "st"):
        assert 0.0 < peak["fit"][plane]["phi_deg"] < 90.0
    lo, hi = fit["c_interval_Pa"]
    assert lo <= fit["c_Pa"] <= hi
    assert s["unconfined"]["ucs"]["n"] == 2
    assert s["unconfined"]["envelope_simple_shear"]["ucs_Pa"] == pytest.approx(
        fit["intercept_Pa"])
    assert "horizontal_plane_stress_ratio_at_peak" in s["tests"]["simple_shear"]
    for name in ("mohr", "qp", "curves"):
        assert (out / f"strength_simple_shear_{name}.png").stat().st_size > 10_000
    capsys.readouterr()
    assert cli(args) == 0  # again: every case is done, nothing runs
    assert "0 to run" in capsys.readouterr().out


def test_strength_file_errors_name_the_key():
    with pytest.raises(BondemInputError, match="confining_stress"):
        S.expand({"confining_stress": [1e5], "tests": {"simple_shear": {}}})
    with pytest.raises(BondemInputError, match=r"\[tests.uniaxial\]"):
        S.expand({"confining_stress": [1e5, 2e5], "tests": {"uniaxial": {}}})
    with pytest.raises(BondemInputError, match="no \\[tests.NAME\\]"):
        S.expand({"confining_stress": [1e5, 2e5]})
    camp = S.expand({"confining_stress": [1e5, 2e5], "seeds": [3, 4],
                     "tests": {"periodic_biaxial": {"loading": {"max_strain": 0.01}}}})
    assert len(camp.cases) == 4
    assert {c.scenario["seed"] for c in camp.cases} == {3, 4}
    assert {c.scenario["loading"]["max_strain"] for c in camp.cases} == {0.01}
