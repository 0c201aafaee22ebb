"""The bonded-pair envelope driver (bondem.scenarios.bonded_pair): failure loads of pure and
proportional paths against the analytic surface κ = 0 of every criterion, the prescribed
kinematics (the path followed, the lever arm), dashpots, and the written outputs.

Accuracy. The pair is driven kinematically, so the forces are the bond law evaluated on the
prescribed displacements: there is no inertia and no dynamic error. Two things limit the
measured failure point:
* the load increment per step: the load parameter grows by λ*/(STEPS + 1/2) per step (λ* the
  analytic failure load of the path), so the surface lies mid-way through step STEPS + 1 and
  the bond must break exactly there; its measured failure load exceeds λ* by half an
  increment, 0.5/(STEPS + 1/2) relative, and by at most one increment, 1/STEPS (the bound
  asserted: it holds for any criterion evaluated correctly);
* the chord: within a chunk of ``every`` steps particle 1 moves along the chord of its orbit,
  a second-order error, the sagitta ρ Δβ²/8 (Δβ: orbit angle of one chunk), bounded by
  ``chord_bound`` below (about 1e-8 of the failure load here).
Bond dashpots do not enter the criterion (elastic forces only); they add c δ̇ to the
recorded forces, checked to rounding.
"""

from __future__ import annotations

import argparse
import csv
import functools
import json
import math

import numpy as np
import pytest
from helpers import KN, KR, KT, RHO, R

import bondem
from bondem.bonds import BondModel, Elliptic, LinearElastic, Paraboloid, TensionOnly, Thresholds
from bondem.scenarios import bonded_pair as bp

FN, FC, FT, MC = 2.0, 20.0, 1.0, 4e-4
STEPS = 400  # steps to each analytic failure load: resolution 1/STEPS of the failure load
MAX_LOAD = 10.0  # paths that cannot fail are driven to 10x the reference strengths
ROUND = 1e-12  # rounding of forces and κ relative to the strengths (double precision)
CRITERIA = {"tension": TensionOnly(FN), "thresholds": Thresholds(FN, FC, FT, MC),
            "elliptic": Elliptic(FN, FC, FT, MC), "paraboloid": Paraboloid(FN, FT, MC)}
PURE = {"tension": ("tension", 0, FN), "shear": ("shear", 1, FT), "rotation": ("moment", 2, MC)}


def model(crit, zeta=0.0):
    return BondModel(law=LinearElastic(kn=KN, kt=KT, kr=KR, damping_ratio=zeta),
                     criterion=crit)


@functools.cache
def default_run(name):
    """The default 15 paths for one criterion (shared by the tests below)."""
    return bp.envelope(model(CRITERIA[name]), radius=(R, R), density=RHO, steps=STEPS,
                       max_load=MAX_LOAD)


def forces(p):
    return np.array([p.failure["fn"], p.failure["ft"], p.failure["M"]])


def chord_error(p):
    """Bound [m] on the error of δn and δt that moving along chords allows. Over one chunk the
    target centre C1 = ρ e(β) moves with ρ and β nearly linear in time; the chord leaves that
    curve by |C1''| Δt²/8 at most: ρ Δβ²/8 along n (the sagitta) and 2 |Δρ Δβ|/8 along t, Δρ
    and Δβ the changes of one chunk. θ is exactly linear, but the material point I1 turns
    with it on a circle of radius R about C1, whose chord in a chunk is R Δθ²/8 off the arc
    (the bound that matters when the orbit of C1 nearly stops: δt and θ of the same sign
    cancel in β). Doubled for margin. That position error moves δn and δt by as much."""
    c = p.curves
    beta, rho = np.arctan2(c["y1"], c["x1"]), np.hypot(c["x1"], c["y1"])
    dbeta, drho = np.abs(np.diff(beta)).max(), np.abs(np.diff(rho)).max()
    dtheta = np.abs(np.diff(c["theta"])).max()
    return 2.0 * (rho.max() * dbeta**2 / 8 + drho * dbeta / 4 + R * dtheta**2 / 8) + 1e-18


def chord_bound(res, p):
    """``chord_error`` as a normalised force relative to the load reached (the measure of
    ``path_deviation``): weighted by the stiffest DOF over the weakest reference strength."""
    fn, fc, ft, _ = res.scales
    k_over_f = max(KN / min(fn, fc), KT / ft)
    return k_over_f * chord_error(p) / p.curves["lam"][-1] + 1e-12


# ---------------------------------------------------------------------- pure paths
@pytest.mark.parametrize("name", list(CRITERIA))
def test_pure_paths_fail_at_the_thresholds(name):
    res = default_run(name)
    for path, (mode, k, threshold) in PURE.items():
        p = res[path]
        if name == "tension" and path != "tension":
            continue  # tension-only: see the next test
        assert p.failed and p.mode == mode, (path, p.status)
        f = forces(p)
        # the failure load is the threshold, overshot by half a step's increment (module doc):
        # between the threshold and one increment above it
        assert threshold * (1 - ROUND) <= abs(f[k]) <= threshold * (1 + 1 / STEPS)
        assert abs(f[k]) == pytest.approx(threshold * (1 + 0.5 / (STEPS + 0.5)), rel=1e-9)
        # the path is pure: the other two forces are zero up to the chord error (shear and
        # rotation orbit particle 1 about particle 2: kn x sagitta ~ 1e-8 N here)
        others = np.delete(f / np.array([FN, FT, MC]), k)
        assert np.abs(others).max() <= chord_bound(res, p)
        assert p.failure["step"] == STEPS + 1  # the first step past the surface, exactly


def test_tension_only_never_breaks_in_shear_or_torsion():
    res = default_run("tension")
    for path in ("shear", "rotation", "ft-M@45"):
        p = res[path]
        assert not p.failed and p.mode == "none" and p.stop == "max_load"
        assert p.status.startswith("no failure up to")
        # driven to MAX_LOAD x the reference strengths (f_n^c for the shear, f_n^c a1 for the
        # moment): 20 N of shear and 0.02 N m, 20x and 50x the strengths of the other criteria
        assert p.reached == pytest.approx(MAX_LOAD, rel=1e-9)
    assert res["shear"].largest["ft"] == pytest.approx(MAX_LOAD * FN, rel=1e-9)
    assert res["rotation"].largest["M"] == pytest.approx(MAX_LOAD * FN * R, rel=1e-9)
    assert np.isnan(forces(res["shear"])).all()


@pytest.mark.parametrize("name", ["thresholds", "elliptic"])
def test_compression_breaks_at_a_finite_crushing_strength(name):
    p = default_run(name)["compression"]
    assert p.failed and p.mode == "compression"
    assert FC * (1 - ROUND) <= -p.failure["fn"] <= FC * (1 + 1 / STEPS)


def test_compression_never_breaks_the_paraboloid():
    p = default_run("paraboloid")["compression"]
    assert not p.failed and p.stop == "max_load"
    # the drive ends exactly at λ = MAX_LOAD (a whole number of chunks): f_n = -10 f_n^c
    assert p.largest["fn"] == pytest.approx(-MAX_LOAD * FN, rel=1e-9)
    assert p.curves["kappa"][-1] == pytest.approx(-1.0 - MAX_LOAD, rel=1e-9)  # κ = N/f_n^c - 1
    assert "no failure up to fn=-20 N" in p.status


# ---------------------------------------------------------------------- proportional paths
@pytest.mark.parametrize("name", list(CRITERIA))
def test_proportional_paths_fail_on_the_surface(name):
    res = default_run(name)
    crit = CRITERIA[name]
    failed = [p for p in res.paths if p.failed]
    assert len(failed) == {"tension": 5, "paraboloid": 14}.get(name, 15)
    for p in failed:
        f = forces(p)
        fp = np.array([p.path_predicted[k] for k in ("fn", "ft", "M")])
        assert np.isfinite(fp).all()
        # κ at failure: >= 0 (it broke) and below κ one increment past the analytic point;
        # κ is convex along a ray for the four criteria, so that bounds it
        k_meas = float(bp.kappa(crit, *f))
        k_max = float(bp.kappa(crit, *(fp * (1 + 1 / STEPS))))
        assert -ROUND <= k_meas <= k_max + ROUND, (p.name, k_meas, k_max)
        # the kernel's κ (bond state at the failure step) is the analytic one, to rounding
        assert p.failure["kappa"] == pytest.approx(k_meas, abs=ROUND * max(1.0, abs(k_meas)))
        # along the measured force direction the surface is a load factor 1/(1+err) away:
        # the increment bound again
        assert -ROUND <= p.predicted["rel_error"] <= 1 / STEPS
        # and the failure point is the analytic intersection of the prescribed ray with
        # κ = 0, overshot by half an increment, plus the chord error
        assert p.path_predicted["rel_error"] == pytest.approx(0.5 / (STEPS + 0.5),
                                                              abs=chord_bound(res, p))
        assert p.failure["step"] == STEPS + 1, p.name


def test_proportional_failure_points_of_the_paraboloid_in_closed_form():
    # the (f_n, f_t) section at 150°: q s² + p s - 1 = 0 with p = cos 150°, q = sin² 150°
    p = default_run("paraboloid")["fn-ft@150"]
    c, s = math.cos(math.radians(150)), math.sin(math.radians(150))
    lam = (-c + math.sqrt(c * c + 4 * s * s)) / (2 * s * s)
    over = 1 + 0.5 / (STEPS + 0.5)  # half an increment past the surface (module doc)
    assert p.failure["fn"] == pytest.approx(lam * c * FN * over, rel=1e-7)  # chord: 1e-8
    assert p.failure["ft"] == pytest.approx(lam * s * FT * over, rel=1e-7)
    assert p.failure["fn"] < -3 * FN  # compression strengthens: beyond f_t^c in shear
    assert p.failure["ft"] > 2 * FT


def test_ray_intersection_lies_on_the_surface():
    # bp.ray_failure (closed forms) against bp.kappa (definitions): random force directions
    rng = np.random.default_rng(3)
    f = rng.normal(size=(3, 500)) * np.array([[FN], [FT], [MC]])
    for crit in CRITERIA.values():
        s = bp.ray_failure(crit, *f)
        hit = np.isfinite(s)
        assert hit.sum() > 200
        assert np.abs(bp.kappa(crit, *(s[hit] * f[:, hit]))).max() < 1e-12
        # the rays that miss never fail: κ < 0 however far along them
        assert (bp.kappa(crit, *(1e6 * f[:, ~hit])) < 0).all()


# ---------------------------------------------------------------------- the prescribed motion
def test_path_follows_the_requested_direction():
    # an arbitrary direction in (δn, δt, θ), all three DOFs, unequal radii, a binder gap
    d = (1e-6, 0.5e-6, -2e-3)
    res = bp.envelope(model(Paraboloid(FN, FT, MC)), radius=(R, 1.5 * R), density=RHO,
                      gap=1e-4, paths=[("mixed", d)], steps=STEPS)
    p = res["mixed"]
    assert p.failed
    c = p.curves
    # every record and the failure point on the ray: δn, δt, θ = λ d to the chord error
    # (chord_error ~ 7e-14 m here, 2e-7 of δt), θ exactly (linear in time)
    err = chord_error(p)
    lam = c["lam"]
    assert c["dn"] == pytest.approx(lam * p.direction[0], rel=0, abs=err)
    assert c["dt"] == pytest.approx(lam * p.direction[1], rel=0, abs=err)
    assert c["theta"] == pytest.approx(lam * p.direction[2], rel=1e-12, abs=1e-18)
    # so the requested ratios δt/δn = 0.5 and θ/δn = -2000 rad/m hold to err/δ
    dn_f, dt_f = p.failure["dn"], p.failure["dt"]
    assert dt_f / dn_f == pytest.approx(0.5, rel=err / abs(dt_f) + err / abs(dn_f))
    assert p.failure["theta"] / dn_f == pytest.approx(-2e3, rel=err / abs(dn_f) + 1e-12)
    # turning particle 1 about its centre instead would add a1 θ to δt (here twice δt)
    assert err < 1e-6 * (R + 0.5e-4) * abs(p.failure["theta"])
    assert p.path_deviation <= chord_bound(res, p)


def test_pure_rotation_rolls_particle_1_without_slip():
    # turning particle 1 about its centre would shear the bond by δt = a1 sin θ; the driver
    # rolls it over particle 2 instead: for equal radii the centre orbits by exactly θ/2
    # (tan β = sin θ / (1 + cos θ)) and the material points stay together (δt = 0)
    res = default_run("paraboloid")
    c = res["rotation"].curves
    ends = slice(1, -1)  # the records at chunk ends, where the pose is exact (no chord)
    th, beta = c["theta"][ends], np.arctan2(c["y1"], c["x1"])[ends]
    assert beta == pytest.approx(0.5 * th, rel=1e-9)  # up to rounding
    naive = R * np.abs(np.sin(th))
    assert np.abs(c["dt"][ends]).max() <= 1e-9 * naive.max()
    assert np.abs(c["dn"][ends]).max() <= 1e-9 * R * np.abs(th).max()
    # pure shear: an orbit about particle 2 at constant distance and without spin
    c = res["shear"].curves
    assert np.abs(c["phi1"]).max() == 0.0
    r = np.hypot(c["x1"], c["y1"])[:-1]  # chunk ends
    assert r == pytest.approx(np.full(len(r), 2 * R), rel=1e-12)


def test_unequal_radii_pure_paths():
    crit = Elliptic(FN, FC, FT, MC)
    res = bp.envelope(model(crit), radius=(R, 2 * R), density=RHO, steps=STEPS,
                      paths=[p for p in bp.default_paths(model(crit), (R, 2 * R))
                             if p.name in PURE])
    for path, (mode, k, threshold) in PURE.items():
        p = res[path]
        assert p.mode == mode
        assert threshold * (1 - ROUND) <= abs(forces(p)[k]) <= threshold * (1 + 1 / STEPS)
        others = np.delete(forces(p) / np.array([FN, FT, MC]), k)
        assert np.abs(others).max() <= chord_bound(res, p)


def test_bond_dashpots_change_the_curves_not_the_failure_point():
    paths = [p for p in bp.default_paths(model(CRITERIA["paraboloid"]), (R, R))
             if p.name in ("tension", "shear", "rotation", "fn-ft@60")]
    kw = dict(radius=(R, R), density=RHO, steps=STEPS, paths=paths)
    damped = bp.envelope(model(CRITERIA["paraboloid"], zeta=0.5), **kw)
    plain = bp.envelope(model(CRITERIA["paraboloid"]), **kw)
    for p, q in zip(damped.paths, plain.paths, strict=True):
        # the criterion sees the elastic forces, which depend on positions only; the time
        # step differs (dashpots lower it), λ per step does not: same step, same forces
        assert p.failure["step"] == q.failure["step"]
        assert forces(p) == pytest.approx(forces(q), rel=1e-9, abs=1e-9 * MC)
    # the recorded normal force is elastic + dashpot: k_n δn + c_n δ̇n on the tension path
    p = damped["tension"]
    m_red = 0.5 * RHO * math.pi * R**2
    cn = 2 * 0.5 * math.sqrt(m_red * KN)
    c = p.curves
    mid = slice(1, -1)
    assert c["fn"][mid] == pytest.approx(KN * c["dn"][mid] + cn * p.rates[0], rel=1e-9)
    # its share of the failure force, c_n / (k_n dt) per step of load: 2ζ/(ω_n dt) / STEPS,
    # below 10 ζ / STEPS at the default time step (ω_n dt > 0.2 with ζ = 0.5)
    share = cn * p.rates[0] / p.failure["fn"]
    assert share == pytest.approx(cn / (KN * (STEPS + 1) * damped.dt), rel=1e-9)
    assert share < 10 * 0.5 / STEPS


def test_bad_paths_are_refused():
    m = model(CRITERIA["paraboloid"])
    with pytest.raises(bondem.BondemInputError, match="loads no stiff DOF"):
        bp.envelope(m, paths=[(0.0, 0.0, 0.0)])
    with pytest.raises(bondem.BondemInputError, match="3 finite numbers"):
        bp.envelope(m, paths=[(1.0, 0.0)])
    with pytest.raises(bondem.BondemInputError, match="steps"):
        bp.envelope(m, steps=0)


# ---------------------------------------------------------------------- outputs and CLI
def test_write_envelope_outputs(tmp_path):
    out = tmp_path / "env"
    s = bp.write_envelope(out, model(CRITERIA["paraboloid"]), radius=(R, R), density=RHO,
                          steps=200)
    names = {"envelope.csv", "curves.csv", "columns.json", "envelope.png", "envelope.pdf",
             "curves.png", "curves.pdf", "envelope.json"}
    assert {f.name for f in out.iterdir()} == names  # atomic writes leave no temporary file
    rows = list(csv.DictReader((out / "envelope.csv").open()))
    assert len(rows) == 15 and s["n_paths"] == 15 and s["n_failed"] == 14
    by = {r["path"]: r for r in rows}
    assert by["compression"]["failed"] == "0" and by["compression"]["mode"] == "none"
    assert float(by["tension"]["fn_N"]) == pytest.approx(FN * (1 + 0.5 / 200.5), rel=1e-9)
    assert by["shear"]["mode"] == "shear" and by["rotation"]["mode"] == "moment"
    for r in rows:  # every number parses; rel_error within the increment bound
        assert all(math.isfinite(float(r[k])) or r[k] in ("nan", "inf")
                   for k in ("fn_N", "ft_N", "M_Nm", "kappa", "pred_fn_N", "path_lam",
                             "reached_load"))
        if r["failed"] == "1":
            assert 0.0 <= float(r["rel_error"]) <= 1 / 200
    curves = list(csv.DictReader((out / "curves.csv").open()))
    assert {r["path"] for r in curves} == set(by)
    assert len(curves) > 15 * 50
    # strict JSON (no NaN / Infinity), identical to the summary returned
    text = (out / "envelope.json").read_text()
    loaded = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert loaded == json.loads(json.dumps(s))
    assert loaded["max_rel_error"] <= 1 / 200 and loaded["criterion"]["name"] == "paraboloid"
    assert loaded["criterion"]["fc_c"] is None  # infinite: no compression strength
    for png in ("envelope.png", "curves.png"):
        data = (out / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_cli_helpers(tmp_path, capsys):
    # the subcommand's options, parsed, then run (tension: 5 of the 15 paths fail)
    ap = argparse.ArgumentParser()
    bp.add_arguments(ap)
    args = ap.parse_args(["--criterion", "tension", "--fn-c", "3", "--steps", "100",
                          "--out", str(tmp_path / "t")])
    s = bp.cli_envelope(args)
    assert s["criterion"] == {"name": "tension", "fn_c": 3.0, "fc_c": None, "ft_c": None,
                              "m_c": None}
    assert s["n_failed"] == 5 and s["ignored_options"] == []
    assert s["law"]["kn"] == pytest.approx(1e3 * 3.0 / 1e-3)  # failure at δn = 1e-3 R
    assert "no failure up to" in capsys.readouterr().out
    # keywords, all four strengths given as a parser's defaults would: the paraboloid
    # ignores f_c^c and says so (in the summary and in envelope.json)
    s = bp.cli_envelope(out=tmp_path / "p", criterion="paraboloid", fn_c=100.0, ft_c=80.0,
                        m_c=0.05, fc_c=300.0, steps=100, verbose=False)
    assert s["ignored_options"] == ["fc_c"] and s["n_failed"] == 14
    assert json.loads((tmp_path / "p" / "envelope.json").read_text())["ignored_options"] == [
        "fc_c"]
    assert s["max_rel_error"] <= 1 / 100
    # the plain-argument builder is strict
    with pytest.raises(bondem.BondemInputError, match="no strength"):
        bp.make_model("paraboloid", fc_c=10.0)
    with pytest.raises(bondem.BondemInputError, match="criterion"):
        bp.make_model("mohr-coulomb")
    with pytest.raises(TypeError, match="unknown option"):
        bp.cli_envelope(out=tmp_path / "x", strength=1.0)
    m = bp.make_model("elliptic", fc_c=20.0, kr=0.3)
    assert isinstance(m.criterion, Elliptic) and m.criterion.fc_c == 20.0 and m.law.kr == 0.3
    assert bp.main(["--radius", "-1", "--out", str(tmp_path / "bad")]) == 2  # input error
    assert "radius=-1.0: must be finite and > 0" in capsys.readouterr().err
