"""``bondem calibrate`` (issue 19): the surrogate, the loop on an analytic stand-in, and one
real tiny calibration on a 2-worker LocalCluster, killed and re-run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from bondem.campaign import calibrate as CAL
from bondem.campaign import calibrate_cli as CC
from bondem.campaign.surrogate import Surrogate
from bondem.validation import BondemInputError

ROOT = Path(__file__).resolve().parents[1]


def test_the_surrogate_reproduces_an_analytic_function_of_two_parameters():
    def f(X):
        return np.sin(3 * X[:, 0]) + X[:, 1] ** 2 + 0.5 * X[:, 0] * X[:, 1]

    X = CAL.unit_points("sobol", 2, 32, 0)
    s = Surrogate().fit(X, f(X)[:, None])
    test = CAL.unit_points("sobol", 2, 256, 1)
    mu, sd = s.predict(test)
    err = np.abs(mu[:, 0] - f(test))
    rng = np.ptp(f(test))
    # 32 Sobol points of a smooth function: a Matérn 5/2 GP interpolates it to ~1e-3 of its
    # range; 2 % is a loose bound that a broken fit (constant, wrong scaling) cannot meet
    assert err.max() < 0.02 * rng
    assert np.all(sd >= 0) and np.all(np.isfinite(sd))
    # positive outputs are modelled in ln: a power law is reproduced to the same accuracy
    g = 1e7 * (1 + X[:, 0]) ** 2 * (1 + X[:, 1])
    mu2, _ = Surrogate().fit(X, g[:, None]).predict(test)
    exact = 1e7 * (1 + test[:, 0]) ** 2 * (1 + test[:, 1])
    assert np.max(np.abs(mu2[:, 0] / exact - 1)) < 0.01  # relative: ln-space fit, smooth


TRUTH = {"bond.kn": 1.3e8, "bond.fn_c": 310.0}
SPREAD = 0.03  # relative spread of both targets


def _stand_in(p):
    # E ∝ kn^0.9, UCS ∝ fn_c kn^0.1: coupled, two targets for two parameters (identifiable)
    return {"E": 0.6 * p["bond.kn"] ** 0.9 * 1e8 ** 0.1,
            "UCS": 1.4e3 * p["bond.fn_c"] * (p["bond.kn"] / 1e8) ** 0.1}


def test_the_loop_recovers_the_parameters_of_an_analytic_stand_in():
    params = [CAL.Parameter("bond.kn", 1e7, 1e9, log=True),
              CAL.Parameter("bond.fn_c", 20.0, 2000.0, log=True)]
    truth = _stand_in(TRUTH)
    targets = [CAL.Target(k, v, SPREAD * v) for k, v in truth.items()]
    calls = []

    def evaluate(batch):
        calls.append(len(batch))
        return [_stand_in(p) for p in batch]

    budget = 20  # points: the stated run budget
    res = CAL.run(params, targets, evaluate, CAL.Settings(budget=budget, batch=3,
                                                          candidates=1024, dense=4096),
                  echo=lambda s: None)
    assert res.met and sum(calls) <= budget
    best = res.best_values
    # met targets bound the parameters: |dE/E| <= 3 % -> |dkn/kn| <= 1.03^(1/0.9) - 1;
    # then |dUCS/UCS| <= 3 % -> |dfn/fn| <= 3 % + 0.1 |dkn/kn| (to first order, + margin)
    tol_kn = 1.03 ** (1 / 0.9) - 1
    assert abs(best["bond.kn"] / TRUTH["bond.kn"] - 1) <= tol_kn
    assert abs(best["bond.fn_c"] / TRUTH["bond.fn_c"] - 1) <= 0.03 + 0.1 * tol_kn + 1e-3
    for k, v in TRUTH.items():  # the compatible range holds the truth and is narrow
        r = res.compatible[k]
        assert r["low"] <= v <= r["high"]
        assert r["high"] / r["low"] < 1.2
    # the first batch's power-law fit finds the stand-in's exponents (exact power laws:
    # the least squares in ln are exact to round-off)
    n0 = int(np.sum(res.iteration == 0))
    fit = CAL.power_law_fit(res.values[:n0], res.mean[:n0], targets)
    assert fit["E"]["exponents"]["bond.kn"] == pytest.approx(0.9, abs=1e-3)
    assert fit["UCS"]["exponents"]["bond.fn_c"] == pytest.approx(1.0, abs=1e-3)
    assert fit["UCS"]["exponents"]["bond.kn"] == pytest.approx(0.1, abs=1e-3)


def test_misfit_and_default_bounds_from_the_relations():
    t = [CAL.Target("E", 10.0, 1.0), CAL.Target("UCS", 5.0, 0.5)]
    m, met = CAL.misfit(np.array([[11.0, 5.5], [12.0, 5.0], [np.nan, 5.0]]), t)
    assert m[0] == pytest.approx(1.0) and met[0]  # |z| = 1 on both: met, misfit 1
    assert m[1] == pytest.approx(math.sqrt(2.0)) and not met[1]
    assert m[2] == math.inf and not met[2]
    e = [CAL.Target("E", 6e7, 6e6, "uniaxial", "young_modulus_Pa"),
         CAL.Target("UCS", 2e5, 2e4, "uniaxial", "peak_stress_Pa")]
    lo, hi = CAL.suggest_bounds("bond.kn", e, 1.6e-3, 1.0)
    # the flagship's bond.kn = 1e8 gives E ~ 6e7: the default decade either side holds it
    assert lo < 1e8 < hi and hi / lo == pytest.approx(100.0)
    lo, hi = CAL.suggest_bounds("bond.fn_c", e, 1.6e-3, 1.0)
    assert lo < 200.0 < hi  # the flagship's fn_c = 200 N gives UCS ~ 2e5 Pa
    assert CAL.suggest_bounds("contact.friction", e, 1.6e-3, 1.0) is None


def test_calibration_file_errors_name_the_key():
    def cal(**kw):
        data = {"parameters": {"bond.kn": {"bounds": [1e7, 1e9], "log": True}},
                "targets": {"E": {"value": 6e7, "spread": 6e6}}}
        data.update(kw)
        return CC.Calibration(data)

    assert cal().parameters[0].key == "bond.kn"
    with pytest.raises(BondemInputError, match="unknown key 'budgett'"):
        cal(budgett=3)
    with pytest.raises(BondemInputError, match=r"targets.E: value=6.*spread=-1.0"):
        cal(targets={"E": {"value": 6e7, "spread": -1.0}})
    with pytest.raises(BondemInputError, match="targets.X.test"):
        cal(targets={"X": {"value": 1.0, "spread": 0.1}})
    with pytest.raises(BondemInputError, match="unknown scenario key 'bond.knn'"):
        cal(parameters={"bond.knn": {"bounds": [1.0, 2.0]}})
    with pytest.raises(BondemInputError, match="parameters.contact.friction: no bounds"):
        cal(parameters={"contact.friction": {}})
    with pytest.raises(BondemInputError, match=r"bounds \[2.0, 1.0\]"):
        cal(parameters={"contact.friction": {"bounds": [2.0, 1.0]}})
    with pytest.raises(BondemInputError, match="budget=1"):
        cal(budget=1)
    with pytest.raises(BondemInputError, match=r"\[tests.brazilian\]"):
        cal(tests={"brazilian": {}})
    with pytest.raises(BondemInputError, match="free and tied"):
        cal(parameters={"bond.kn": {"bounds": [1e7, 1e9], "tied": {"bond.kt": 0.4}},
                        "bond.kt": {"bounds": [1e7, 1e9]}})
    c = cal(parameters={"bond.fn_c": {"log": True, "tied": {"bond.ft_c": 1.0}}},
            targets={"UCS": {"value": 2e5, "spread": 2e4}})
    assert c.parameters[0].log and c.parameters[0].low < 200.0 < c.parameters[0].high
    assert c.cases([{"bond.fn_c": 150.0}])[0] == {"test": "uniaxial", "bond.fn_c": 150.0,
                                                  "bond.ft_c": 150.0, "seed": 1}


def test_the_example_calibration_file_is_valid(capsys):
    from bondem.cli import main as cli

    f = ROOT / "examples" / "campaigns" / "calibrate.toml"
    assert cli(["calibrate", str(f), "--out", "unused", "--dry-run"]) == 0
    assert "valid; 3 free parameter(s), 3 target(s)" in capsys.readouterr().out


TINY = """
name = "tiny_calibration"
scenario = "{base}"
seeds = 1
budget = 10

[set]
sample.width = 0.012
sample.height = 0.024
loading.max_strain = 0.012
loading.strain_rate = 1.0
output.vtk_every = 0
output.plots = false

[parameters]
"bond.kn" = {{ bounds = [4e7, 2.5e8], log = true }}

[parameters."bond.fn_c"]
bounds = [100.0, 400.0]
log = true
tied = {{ "bond.ft_c" = 1.0, "bond.m_c" = 5e-4 }}

[targets]
E = {{ value = 6.2e7, spread = 6e6 }}
UCS = {{ value = 2.3e5, spread = 2.3e4 }}

[settings]
initial = 4
batch = 2
"""


def test_a_tiny_real_calibration_meets_its_targets_and_a_killed_one_reuses_its_runs(
        tmp_path, monkeypatch, capsys):
    pytest.importorskip("distributed")
    from bondem.campaign import cluster as K
    from bondem.campaign import run as R
    from bondem.cli import main as cli

    f = tmp_path / "cal.toml"
    f.write_text(TINY.format(base=(ROOT / "examples/scenarios/uniaxial.toml").as_posix()))
    out = tmp_path / "out"
    # 1. killed after its first batch: the second sweep raises as a Ctrl-C would
    real, calls = R.sweep, []

    def killed(*a, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **kw)

    monkeypatch.setattr(R, "sweep", killed)
    with pytest.raises(KeyboardInterrupt):
        CC.run(CC.load(f), out, K.Options(workers=2, dashboard=None), progress=False,
               echo=lambda s: None)
    monkeypatch.setattr(R, "sweep", real)
    first = [c for c in (out / "cases").iterdir() if (c / "summary.json").exists()]
    assert len(first) == 4  # the first batch: 4 points x 1 seed x 1 test
    # 2. the same command again: the 4 finished runs are reused, the rest runs
    args = ["calibrate", str(f), "--out", str(out), "--workers", "2", "--no-progress",
            "--dashboard", "none"]
    assert cli(args) == 0  # 0: the targets are met
    rep = json.loads((out / "calibration.json").read_text())
    assert rep["runs"]["sweeps"][0] == {"cases": 4, "ran": 0, "skipped": 4}
    assert rep["runs"]["reused"] == 4
    assert rep["runs"]["executed"] == rep["runs"]["points"] - 4
    assert rep["runs"]["points"] <= 10  # the budget: 10 runs
    best = rep["best"]
    for name, t in zip(("E", "UCS"), rep["targets"], strict=True):
        a = best["achieved"][name]
        assert abs(a["mean"] - t["value"]) <= t["spread"] and a["within_spread"]
    assert best["values"]["bond.ft_c"] == best["values"]["bond.fn_c"]  # tied
    for k in ("bond.kn", "bond.fn_c"):
        r = rep["compatible_range"][k]
        assert r["low"] <= best["values"][k] <= r["high"]
    assert set(rep["relations_first_batch"]) == {"E", "UCS"}
    for name in ("sensitivity", "misfit", "best_curves"):
        assert (out / f"calibration_{name}.png").stat().st_size > 10_000
    # calibrated.toml is a valid scenario with the best values
    from bondem.scenarios import schema

    sc = schema.load(out / "calibrated.toml")
    assert sc.bond.kn == best["values"]["bond.kn"] and sc.test == "uniaxial"
    assert sc.bond.m_c == pytest.approx(5e-4 * best["values"]["bond.fn_c"], rel=1e-5)
