"""The quasi-static verdict (issue 27, point 2): a test loaded so fast that inertia carries
load is flagged in its summary, on the console and by ``bondem check``; a slow one passes.

The verdict reads the loading branch from 10 % of the peak to the peak: the largest
inertial number I = ε̇ d sqrt(ρ/P) must be <= 1e-3 and the median unbalanced-force ratio
<= 0.05 (``bondem.scenarios.summary``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bondem.cli import main as cli
from bondem.scenarios import estimate, schema, summary

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
SMALL = ["sample.width=0.012", "sample.height=0.024", "output.every=250",
         "output.vtk_every=0", "output.plots=false", "loading.max_strain=0.004",
         "loading.control_every=25"]


def series(stress, ufr, inertial):
    n = len(stress)
    return {"step": np.arange(n, dtype=float), "axial_stress": np.asarray(stress, float),
            "unbalanced_force_ratio": np.asarray(ufr, float),
            "inertial_number": np.asarray(inertial, float)}


def test_the_verdict_reads_the_loading_branch_only():
    stress = [0.0, 5.0, 20.0, 60.0, 100.0, 80.0]  # peak 100 at index 4
    peak = {"step": 4.0, "stress": 100.0}
    # before the sample carries 10 % of its peak (indices 0, 1) and after the peak (5), the
    # ratio and I may be anything: the settling of the platens, the post-peak collapse
    c = series(stress, [0.9, 0.9, 0.01, 0.02, 0.03, 0.9], [5e-3, 5e-3, 9e-4, 5e-4, 2e-4, 5e-3])
    v = summary.quasi_static(c, peak)
    assert v["pass"] and v["max_inertial_number"] == 9e-4
    assert v["median_unbalanced_force_ratio"] == 0.02  # of 0.01, 0.02, 0.03
    # one branch point above the inertial bound fails it
    c["inertial_number"][3] = 1.1e-3
    assert not summary.quasi_static(c, peak)["pass"]
    # a median above 0.05 fails it; a single large ratio does not
    c = series(stress, [0.0, 0.0, 0.06, 0.07, 0.01, 0.0], [0.0] * 6)
    assert not summary.quasi_static(c, peak)["pass"]
    c = series(stress, [0.0, 0.0, 0.5, 0.01, 0.01, 0.0], [0.0] * 6)
    assert summary.quasi_static(c, peak)["pass"]
    assert summary.quasi_static(series([0.0, 0.0], [0, 0], [0, 0]),
                                {"step": 1.0, "stress": 0.0})["pass"]


@pytest.mark.parametrize("rate,passes", [(0.25, True), (25.0, False)])
def test_a_dynamic_uniaxial_test_fails_its_verdict_and_says_so(tmp_path, capsys, rate,
                                                               passes):
    out = tmp_path / "run"
    sets = SMALL + [f"loading.strain_rate={rate}"]
    args = ["run", str(SCENARIOS / "uniaxial.toml"), "--out", str(out), "--no-progress"]
    assert cli(args + sum((["--set", s] for s in sets), [])) == 0
    s = json.loads((out / "summary.json").read_text())
    qs = s["quasi_static"]
    assert qs["pass"] is passes, qs
    err = capsys.readouterr().err
    assert ("not quasi-static" in err) is not passes
    # bondem check sees it coming from the scenario alone
    assert (estimate.inertial_warning(schema.load(SCENARIOS / "uniaxial.toml", sets))
            is None) is passes
    if not passes:
        # I = ε̇ d sqrt(ρ/P) with ε̇ = 25 /s, d ~ 1.6 mm, ρ = 2700 kg/m³: above 1e-3 for any
        # P below (25 x 1.6e-3 / 1e-3)² x 2700 = 4.3 MPa, far above this sample's strength
        assert qs["max_inertial_number"] > 1e-3


def test_check_warns_before_a_too_fast_run(capsys):
    path = SCENARIOS / "uniaxial.toml"
    assert cli(["check", str(path), "--no-estimate", "--set", "loading.strain_rate=25"]) == 0
    err = capsys.readouterr().err
    assert "not be quasi-static" in err and "loading.strain_rate" in err
    assert cli(["check", str(path), "--no-estimate"]) == 0
    assert "quasi-static" not in capsys.readouterr().err


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENARIOS.glob("*.toml")))
def test_every_shipped_scenario_is_estimated_quasi_static(name):
    assert estimate.inertial_warning(schema.load(SCENARIOS / f"{name}.toml")) is None
