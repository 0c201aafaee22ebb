"""``bondem calibrate`` with Mohr–Coulomb (c, φ) targets (issue 19): the fit of a point's
cases against a known envelope, the calibration file's syntax and refusals, the cases each
point generates, the loop on an analytic stand-in, and one real tiny point (two simple-shear
runs, in-process) read as ``bondem strength`` reads it."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from bondem.campaign import calibrate as CAL
from bondem.campaign import calibrate_cli as CC
from bondem.campaign import calibrate_targets as T
from bondem.campaign import strength
from bondem.campaign import strength_campaign as S
from bondem.validation import BondemInputError

ROOT = Path(__file__).resolve().parents[1]
CONF = [5e4, 1e5, 2e5]  # [Pa]


def _target(key="c_Pa", state="peak", plane="s1s3", conf=CONF):
    return CAL.Target("x", 1.0, 1.0, "periodic_biaxial", key, tuple(conf), state, plane)


def _rows(c, phi, sigma3, seeds, state="peak", scatter=0.0):
    """Finished summaries on the envelope (c, φ): σ1 = envelope(σ3) (1 ± scatter), the sign
    alternating with the seed."""
    key = T.STATES[state]
    rows = []
    for seed in seeds:
        for conf, s3 in zip(CONF, sigma3(seed), strict=True):
            s1 = float(strength.envelope(c, phi, s3)) * (1 + scatter * (-1) ** seed)
            rows.append((conf, seed, {"status": "finished", key: [s1, s3]}))
    return rows


def test_c_and_phi_of_a_point_recover_a_known_envelope():
    c, phi = 7.3e4, 23.7
    # σ3 at the peak is not the nominal confinement (simple shear): each seed its own
    rows = _rows(c, phi, lambda s: [0.8 * p * (1 + 0.03 * s) for p in CONF], [1, 2, 3])
    for plane in T.PLANES:
        vc, sc = T.fitted_value(_target("c_Pa", plane=plane), rows)
        vp, sp = T.fitted_value(_target("phi_deg", plane=plane), rows)
        # collinear points, a closed-form least-squares line: exact but for round-off
        # (~1e-12 relative); 1e-9 leaves room without admitting any fitting error
        assert vc == pytest.approx(c, rel=1e-9) and vp == pytest.approx(phi, rel=1e-9)
        assert sc < 1e-9 * c and sp < 1e-9 * phi  # every seed's own fit is the same
    res = _rows(c, phi, lambda s: CONF, [1], state="residual")
    v, sd = T.fitted_value(_target("c_Pa", state="residual"), res)
    assert v == pytest.approx(c, rel=1e-9) and math.isnan(sd)  # one seed: no scatter
    assert T.fitted_value(_target("c_Pa"), res) is None  # no peak stresses in these rows
    # σ1 ± 1 % alternating with the seed at the same σ3: the pooled line is the envelope
    # (a balanced design: the least squares line of the means), each seed's is not
    two = _rows(c, phi, lambda s: CONF, [1, 2], scatter=0.01)
    v, sd = T.fitted_value(_target("c_Pa"), two)
    per = [strength.fit(*np.array([r[2][T.STATES["peak"]] for r in two if r[1] == k]).T)
           ["s1s3"]["c_Pa"] for k in (1, 2)]
    assert v == pytest.approx(c, rel=1e-9)
    assert sd == pytest.approx(np.std(per, ddof=1), rel=1e-9) and sd > 0.005 * c
    # only the target's confinements count; a missing or null result is left out; fewer
    # than two σ3 give nothing
    assert T.fitted_value(_target("c_Pa", conf=CONF[:2]), rows)[0] == pytest.approx(c,
                                                                                  rel=1e-9)
    holed = [(p, s, {**d, "principal_stresses_at_peak_Pa": None} if p == CONF[0] else d)
             for p, s, d in rows]
    assert T.fitted_value(_target("c_Pa"), holed)[0] == pytest.approx(c, rel=1e-9)
    assert T.fitted_value(_target("c_Pa", conf=CONF[:2]), holed) is None


def _cal(targets, **kw):
    data = {"seeds": 2, "parameters": {"bond.fn_c": {"bounds": [50.0, 800.0], "log": True}},
            "targets": targets}
    data.update(kw)
    return CC.Calibration(data)


def test_the_toml_syntax_of_c_and_phi_targets_and_its_refusals():
    cal = _cal({"c": {"test": "simple_shear", "confining_stress": [2e5, 5e4],
                      "value": 7e4, "spread": 5e3},
                "phi": {"test": "simple_shear", "confining_stress": [5e4, 1e5],
                        "value": 22.0, "spread": 1.0, "state": "residual", "plane": "st"},
                "UCS": {"value": 2e5, "spread": 2e4}})
    c, phi, ucs = cal.targets
    assert (c.key, c.confining_stress, c.state, c.plane) == ("c_Pa", (5e4, 2e5), "peak",
                                                             "s1s3")
    assert (phi.key, phi.state, phi.plane) == ("phi_deg", "residual", "st")
    assert not ucs.fitted and c.fitted and "at confining_stress = 5e+04, 2e+05 Pa" in c.where
    # per point and seed: the union of the confinements (c and φ share their runs) and
    # one uniaxial run: 2 seeds x (3 + 1) runs
    assert T.runs(cal.targets) == [("simple_shear", 5e4), ("simple_shear", 1e5),
                                   ("simple_shear", 2e5), ("uniaxial", None)]
    assert cal.runs_per_point == 8 and cal.budget == 24 * 8
    assert T.record(phi)["confining_stress_Pa"] == [5e4, 1e5]
    # a summary-key target on the same test runs at the base's confinement (1e5 Pa by
    # default): that run is one of the confined ones, and counts once
    tau = _cal({"c": {"test": "simple_shear", "confining_stress": [1e5, 2e5], "value": 7e4,
                      "spread": 5e3},
                "tau": {"test": "simple_shear", "key": "peak_shear_strength_Pa",
                        "value": 1e5, "spread": 1e4}})
    assert len(T.runs(tau.targets)) == 3 and tau.runs_per_point == 2 * 2

    def refused(match, **t):
        base = {"test": "simple_shear", "confining_stress": CONF, "value": 7e4,
                "spread": 5e3}
        base.update(t)
        with pytest.raises(BondemInputError, match=match):
            _cal({"c": {k: v for k, v in base.items() if v is not None}})

    refused(r"targets.c.test='uniaxial': a c_Pa target needs a confined test: expected "
            "one of simple_shear, periodic_biaxial, biaxial", test="uniaxial")
    refused(r"targets.c.test=None", test=None)
    refused(r"targets.c: missing 'confining_stress'", confining_stress=None)
    for bad in ([1e5], [1e5, 1e5], [-1.0, 1e5], "1e5", [True, 2e5], [1e5, math.inf]):
        refused(rf"targets.c.confining_stress={re.escape(repr(bad))}: expected a list of "
                r"at least 2 different stresses > 0 \[Pa\]", confining_stress=bad)
    refused(r"targets.c.key='cohesion': .* expected c_Pa \(cohesion\) or phi_deg",
            key="cohesion")
    refused(r"targets.c.state='max': expected one of peak, residual", state="max")
    refused(r"targets.c.plane='tau': expected one of s1s3, st", plane="tau")
    refused(r"targets.c: unknown key 'confinement'; allowed here: value, spread, test, "
            "key, confining_stress, state, plane", confinement=1.0)
    with pytest.raises(BondemInputError, match=r"targets.UCS.state='peak': only for a "
                                               "Mohr–Coulomb target"):
        _cal({"UCS": {"value": 2e5, "spread": 2e4, "state": "peak"}})
    with pytest.raises(BondemInputError, match=r"targets.phi.value='22': expected a finite"):
        _cal({"phi": {"test": "biaxial", "confining_stress": CONF, "value": "22",
                      "spread": 1.0}})
    for params in ({"loading.confining_stress": {"bounds": [1e4, 1e5]}},
                   {"bond.fn_c": {"bounds": [50.0, 800.0],
                                  "tied": {"loading.confining_stress": 100.0}}}):
        with pytest.raises(BondemInputError, match="sets loading.confining_stress, which "
                                                   "the Mohr–Coulomb target 'c'"):
            _cal({"c": {"test": "biaxial", "confining_stress": CONF, "value": 7e4,
                        "spread": 5e3}}, parameters=params)


def test_each_point_runs_the_strength_campaign_of_its_parameters():
    sets = {"sample": {"width": 0.016, "height": 0.016}, "output": {"plots": False}}
    cal = _cal({"c": {"test": "periodic_biaxial", "confining_stress": CONF, "value": 7e4,
                      "spread": 5e3},
                "E": {"value": 6e7, "spread": 6e6}},
               set=sets, tests={"periodic_biaxial": {"loading": {"max_strain": 0.01}}},
               parameters={"bond.fn_c": {"bounds": [50.0, 800.0], "log": True,
                                         "tied": {"bond.ft_c": 1.0}}})
    points = [{"bond.fn_c": 120.0}, {"bond.fn_c": 300.0}]
    camp = cal.campaign(points)
    assert len(camp.cases) == 2 * cal.runs_per_point == 2 * 2 * (3 + 1)
    confined = [c.scenario for c in camp.cases if c.scenario["test"] == "periodic_biaxial"]
    assert sorted((s["bond"]["fn_c"], s["loading"]["confining_stress"], s["seed"])
                  for s in confined) == sorted((f, p, k) for f in (120.0, 300.0)
                                               for p in CONF for k in cal.seeds)
    assert all(s["loading"]["max_strain"] == 0.01 and s["bond"]["ft_c"] == s["bond"]["fn_c"]
               for s in confined)
    uni = [c.scenario for c in camp.cases if c.scenario["test"] == "uniaxial"]
    assert len(uni) == 4 and all(s["loading"]["max_strain"] != 0.01 for s in uni)
    # a point's confined cases are those of `bondem strength` with its parameters: the
    # same resolved scenarios, the same keys (one cache serves both)
    strong = S.expand({"confining_stress": CONF, "seeds": cal.seeds, "tests":
                       {"periodic_biaxial": {"loading": {"max_strain": 0.01}}},
                       "set": {**sets, "bond": {"fn_c": 300.0, "ft_c": 300.0}}})
    assert {c.key for c in strong.cases} <= {c.key for c in camp.cases}


TRUTH = {"bond.fn_c": 310.0, "contact.friction": 0.45}


def _envelope(fn_c, mu):
    """The stand-in's peak envelope: c ∝ fn_c, slightly raised by friction; φ by friction."""
    return 350.0 * fn_c * (1.0 + 0.3 * mu), 10.0 + 30.0 * mu


def test_the_loop_recovers_bond_strength_and_friction_from_c_and_phi(tmp_path):
    from bondem.campaign import case as C

    c0, phi0 = _envelope(*TRUTH.values())
    where = {"test": "periodic_biaxial", "confining_stress": CONF}
    cal = _cal({"c": {**where, "value": c0, "spread": 0.03 * c0},
                "phi": {**where, "value": phi0, "spread": 0.5}},
               budget=20 * 6, settings={"batch": 3},
               parameters={"bond.fn_c": {"bounds": [50.0, 800.0], "log": True},
                           "contact.friction": {"bounds": [0.1, 0.9]}})
    cal.settings.candidates, cal.settings.dense = 1024, 4096
    ran = []

    def evaluate(batch, points=[]):  # noqa: B006 - the points so far, as calibrate_cli's
        points.extend(batch)
        camp = cal.campaign(points)
        for case in camp.cases:  # the stand-in simulator: a summary per new case
            f = tmp_path / case.folder / "summary.json"
            if f.exists():
                continue
            s = case.scenario
            c, phi = _envelope(s["bond"]["fn_c"], s["contact"]["friction"])
            s3 = s["loading"]["confining_stress"]
            s1 = float(strength.envelope(c, phi, s3)) * (1 + 0.01 * (-1) ** s["seed"])
            f.parent.mkdir(parents=True)
            # a finished summary has the fields a campaign checks (case.SUMMARY_FIELDS)
            f.write_text(json.dumps({"status": "finished", "test": s["test"], "sample": {},
                                     "steps": 1, "n_particles": 1, "n_bonds": 0,
                                     "time_s": 0.0, "settings": s,
                                     "principal_stresses_at_peak_Pa": [s1, s3]}))
            C.write_record(f.parent, {"key": case.key, "values": case.values,
                                      "status": "finished"})
            ran.append(case.key)
        return T.achieved(cal, camp, tmp_path, batch)

    res = CAL.run(cal.parameters, cal.targets, evaluate, cal.settings, echo=lambda s: None)
    assert res.met and len(ran) == len(set(ran)) == 6 * len(res.X) <= cal.budget
    best = res.best_values
    # met: |Δφ| <= 0.5° -> |Δμ| <= 0.5/30; |Δc/c| <= 3 % -> |Δfn/fn| <= 3 % + 0.3 |Δμ| /
    # (1 + 0.3 μ) to first order (+ 1e-3 for the second order and the 6-digit points)
    tol_mu = 0.5 / 30.0
    assert abs(best["contact.friction"] - TRUTH["contact.friction"]) <= tol_mu
    tol_fn = 0.03 + 0.3 * tol_mu / (1 + 0.3 * TRUTH["contact.friction"]) + 1e-3
    assert abs(best["bond.fn_c"] / TRUTH["bond.fn_c"] - 1) <= tol_fn
    # the achieved scatter is the seeds' own fits: σ1 ± 1 % makes c differ by ~1 %
    j = [t.name for t in cal.targets].index("c")
    assert 0.005 < res.sd[res.best, j] / res.mean[res.best, j] < 0.05
    for k, v in TRUTH.items():
        r = res.compatible[k]
        assert r["low"] <= v <= r["high"]
    # the report: the targets with their confinements, calibrated.toml, the figures
    rep = CC.write_report(cal, res, tmp_path, {"executed": len(ran), "reused": 0,
                                               "sweeps": []}, 0.0)
    assert rep["targets"][0]["confining_stress_Pa"] == CONF
    assert rep["best"]["achieved"]["phi"]["within_spread"]
    from bondem.scenarios import schema

    sc = schema.load(tmp_path / "calibrated.toml")  # the best point, runnable
    assert (sc.test, sc.bond.fn_c) == ("periodic_biaxial", best["bond.fn_c"])
    for name in ("sensitivity", "misfit", "best_envelope"):
        assert (tmp_path / f"calibration_{name}.png").stat().st_size > 10_000


def test_one_real_point_gives_the_c_and_phi_that_bondem_strength_reads(tmp_path):
    """Two tiny simple-shear runs (~110 disks, 2 confinements, 1 seed, 0.6 % shear strain),
    run in-process as a worker runs them (the Dask path is test_calibrate.py's)."""
    from bondem.campaign import case as C
    from bondem.campaign import run as R

    base = (ROOT / "examples" / "scenarios" / "simple_shear.toml").as_posix()
    sets = {"sample": {"width": 0.016, "height": 0.016}, "loading": {"max_strain": 0.006},
            "output": {"vtk_every": 0, "plots": False}}
    cal = CC.Calibration({"scenario": base, "seeds": 1, "set": sets,
                          "parameters": {"bond.fn_c": {"bounds": [100.0, 400.0]}},
                          "targets": {k: {"test": "simple_shear", "confining_stress":
                                          [2e4, 8e4], "value": v, "spread": 0.1 * v}
                                      for k, v in (("c", 5e4), ("phi", 20.0))}})
    p = {"bond.fn_c": 200.0}
    camp = cal.campaign([p])
    assert len(camp.cases) == cal.runs_per_point == 2  # c and φ share the two runs
    for c in camp.cases:
        assert C.run_case(R.task(c, tmp_path, None, False))["status"] == "finished"
    got = T.achieved(cal, camp, tmp_path, [p])[0]
    assert got["runs_without_result"] == 0 and len(got["folders"]) == 2
    # `bondem strength` on the same cases: the same fit of the same summaries
    strong = S.expand({"scenario": base, "confining_stress": [2e4, 8e4], "seeds": [1],
                       "tests": {"simple_shear": {}},
                       "set": {**sets, "bond": {"fn_c": 200.0}}})
    assert {c.key for c in strong.cases} == {c.key for c in camp.cases}
    fit = S.analyse(S.collect(strong, tmp_path), resamples=10)["tests"]["simple_shear"]
    fit = fit["peak"]["fit"]["s1s3"]
    # the same closed-form line of the same two points: equal but for round-off
    assert got["c"][0] == pytest.approx(fit["c_Pa"], rel=1e-12)
    assert got["phi"][0] == pytest.approx(fit["phi_deg"], rel=1e-12)
    assert math.isnan(got["c"][1])  # one seed: no scatter
    assert math.isfinite(got["c"][0]) and 0.0 < got["phi"][0] < 90.0


def test_the_example_c_phi_calibration_file_is_valid(capsys):
    from bondem.cli import main as cli

    f = ROOT / "examples" / "campaigns" / "calibrate_strength.toml"
    assert cli(["calibrate", str(f), "--out", "unused", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "2 free parameter(s), 2 target(s), tests periodic_biaxial, 6 run(s) per point, "\
           "budget 96 runs (16 points, first batch 8)" in out
    assert "target phi = 22.3 ± 1 (periodic_biaxial: phi_deg of the peak Mohr–Coulomb " \
           "fit (s1s3 plane) at confining_stress = 5e+04, 1e+05, 2e+05 Pa)" in out
