"""The 3D bonded-pair envelope (``bondem envelope --dimension 3``, issue 33): the kinematic
inversion realises its targets to round-off, each criterion's paths fail within one increment
of the failure load written here from the criterion's formula, and the command line writes
its files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bondem.cli import main as bondem_main
from bondem.scenarios import bonded_pair as bp
from bondem.scenarios.bonded_pair.geometry3d import components
from bondem.spheres.bonds.geometry import measures, reference
from bondem.validation import BondemInputError

R = 1e-3  # radius [m]
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def _ref(g):
    return reference([g.d0, 0.0, 0.0], [0.0, 0.0, 0.0], IDENTITY, IDENTITY, g.r1, g.r2)


@pytest.mark.parametrize("r2, gap", [(R, 0.0), (0.55 * R, 0.2 * R)])
def test_the_inversion_realises_random_targets_to_round_off(r2, gap):
    """Random targets up to |δn| = 0.1 R, |δt| = 0.14 R and rotations of 0.5 rad in every
    component: the bond's own measures (``geometry.measures``) at the pose, read in the
    bond-local frame at the measured u, equal the target to 1e-14 R and 1e-14 rad (some tens
    of operations on quantities of size R and 1 at 1.1e-16 each; the fixed point stops at
    1e-15). The frame is orthonormal and ⟂ u, and the pose of a zero target is the
    reference."""
    g = bp.pair3(bp.make_model3("paraboloid"), (R, r2), gap)
    ref = _ref(g)
    rng = np.random.default_rng(33)
    scale = np.array([R, R, R, 1.0, 1.0, 1.0])
    for _ in range(40):
        c = rng.uniform(-1, 1, 6) * np.array([0.1 * R, 0.1 * R, 0.1 * R, 0.3, 0.3, 0.3])
        x1, q1, _ = g.pose(c)
        m = measures(x1, [0.0, 0.0, 0.0], q1, IDENTITY, ref)
        got = components(-m["u"], m["dn"], m["dt"], m["phi"])
        np.testing.assert_allclose((got - c) / scale, 0.0, atol=1e-14)
        e1, e2 = bp.frame(-m["u"])
        basis = np.array([e1, e2, -m["u"]])
        np.testing.assert_allclose(basis @ basis.T, np.eye(3), atol=1e-15)
    x1, q1, _ = g.pose(np.zeros(6))
    np.testing.assert_allclose(x1, [g.d0, 0.0, 0.0], rtol=0, atol=1e-18)
    np.testing.assert_allclose(q1, IDENTITY, atol=0)


def test_a_planar_target_is_the_2d_pose():
    """(δn, δt1, 0, 0, θ, 0) is the 2D problem in the plane z = 0 (bending about e2 = e_z):
    with C1 = ρ (cos β, sin β), particle 1 turned by θ about z, I2 - I1 has the component
    a1 sin(θ - β) - a2 sin β along t = (-sin β, cos β) (a_i the lever lengths), so the pose is
    ρ = d0 + δn, β = ψ - arcsin(δt/R_c), ψ = atan2(a1 sin θ, a1 cos θ + a2),
    R_c = |(a1 sin θ, a1 cos θ + a2)| (the 2D driver's closed form, derived here again)."""
    g = bp.pair3(bp.make_model3("paraboloid"), (R, 0.7 * R), 0.1 * R)
    a1, a2 = g.l1, g.l2
    for dn, dt, th in ((2e-6, 3e-5, 0.2), (-1e-5, -1e-4, -0.4), (0.0, 2e-4, 0.0)):
        A, B = a1 * math.sin(th), a1 * math.cos(th) + a2
        beta = math.atan2(A, B) - math.asin(dt / math.hypot(A, B))
        rho = g.d0 + dn
        x1, q1, _ = g.pose((dn, dt, 0.0, 0.0, th, 0.0))
        np.testing.assert_allclose(x1, [rho * math.cos(beta), rho * math.sin(beta), 0.0],
                                   rtol=0, atol=1e-15 * R)
        want = Rotation.from_rotvec([0.0, 0.0, th]).as_quat()[[3, 0, 1, 2]]
        np.testing.assert_allclose(q1, want, atol=1e-15)


def test_a_path_of_large_rotations_is_followed_through_the_simulation():
    """A path in all six measures up to |φ| = 0.5 rad (the geometric cap; strengths too large
    to fail first), unequal radii, a bond across a gap: the measures ``sim.bonds`` reports at
    every record are λ d to 1e-12 of the normalised load (round-off; over λ from the first
    record on)."""
    model = bp.make_model3("paraboloid", kn=2e6, kt=1e6, kr=0.6, ktw=0.5, m_c=1e3, mt_c=1e3,
                           fn_c=1e6, ft_c=1e6)
    d = (1e-6, 2e-6, -1e-6, 0.2, -0.1, 0.3)
    res = bp.envelope3(model, radius=(R, 0.8 * R), paths=[("big", d)], steps=50,
                       gap=0.1 * R)
    p = res.paths[0]
    assert not p.failed and p.stop == "geometry"
    phi = np.hypot.reduce([p.curves[k] for k in ("phib1", "phib2", "phit")])
    assert phi[-1] == pytest.approx(0.5, rel=1e-9)
    assert p.path_deviation < 1e-12


# ---------------------------------------------------------------------- criteria
S = {"fn": 2.0, "fc": 5.0, "ft": 1.0, "mb": 4e-4, "mt": 6e-4}


def kappa(name, crit, N, T, Mb, Mt):
    """κ of each criterion written from its formula (issue 33), on N, |T|, |M_b|, M_t."""
    if name == "tension":
        return N / S["fn"] - 1
    if name == "thresholds":
        tn = N / S["fn"] if N >= 0 else -N / S["fc"]
        return max(tn, T / S["ft"], Mb / S["mb"], abs(Mt) / S["mt"]) - 1
    if name == "elliptic":
        c = S["fn"] if N >= 0 else S["fc"]
        return (N / c) ** 2 + (T / S["ft"]) ** 2 + (Mb / S["mb"]) ** 2 + (Mt / S["mt"]) ** 2 - 1
    if name == "paraboloid":
        return (T / S["ft"]) ** 2 + (Mb / S["mb"]) ** 2 + (Mt / S["mt"]) ** 2 + N / S["fn"] - 1
    if name == "linear_sum":
        return max(N, 0) / S["fn"] + T / S["ft"] + Mb / S["mb"] + abs(Mt) / S["mt"] - 1
    # beam (PFC): σ = N/A + β|M_b| r/I, τ = |T|/A + β|M_t| r/J against c - (N/A) tan φ
    rb = crit.radius_ratio * R
    area, inertia = math.pi * rb**2, math.pi * rb**4 / 4
    sigma = N / area + crit.moment_factor * Mb * rb / inertia
    tau = T / area + crit.moment_factor * abs(Mt) * rb / (2 * inertia)
    shear_strength = crit.cohesion - N / area * math.tan(math.radians(crit.friction_angle))
    return max(sigma / crit.tensile_strength, tau / shear_strength) - 1


def lam_star(name, crit, f):
    """The first λ with κ(λ f) = 0, by bisection on ``kappa`` (κ(0) = -1; every criterion
    here crosses 0 once along a ray); inf if κ < 0 up to λ = 1e3."""
    def k(lam):
        v = lam * np.asarray(f)
        return kappa(name, crit, v[0], math.hypot(v[1], v[2]), math.hypot(v[3], v[4]), v[5])

    hi = 1e-3
    while k(hi) < 0:
        hi *= 2
        if hi > 1e3:
            return math.inf
    lo = 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if k(mid) < 0 else (lo, mid)
    return hi


MODELS = {
    "tension": dict(fn_c=S["fn"]),
    "thresholds": dict(fn_c=S["fn"], fc_c=S["fc"], ft_c=S["ft"], m_c=S["mb"], mt_c=S["mt"]),
    "elliptic": dict(fn_c=S["fn"], fc_c=S["fc"], ft_c=S["ft"], m_c=S["mb"], mt_c=S["mt"]),
    "paraboloid": dict(fn_c=S["fn"], ft_c=S["ft"], m_c=S["mb"], mt_c=S["mt"]),
    "linear_sum": dict(fn_c=S["fn"], ft_c=S["ft"], m_c=S["mb"], mt_c=S["mt"]),
    "beam": dict(sigma_c=8e5, cohesion=4e5, friction_angle=25.0, moment_factor=0.8,
                 radius_ratio=0.6),
}
PATHS = ("tension", "twist-", "N-T@120", "N-Mb@60", "all+", "all-")
STEPS = 40


@pytest.mark.parametrize("name", list(MODELS))
def test_each_criterion_fails_within_one_increment_of_its_formula(name):
    """Along each path the bond breaks at the first step past λ* (the root of κ written
    above): λ_failure/λ* - 1 = 0.5/(steps + 1/2) (the increment is λ*/(steps + 1/2)), to
    1e-9 (λ* by bisection to round-off; the loads are exact to ~1e-12 of the strengths, a
    shift of κ's root far below 1e-9); the break log's loads are λ_failure times the path's
    unit loads to 1e-9 of the strengths. A path with no root (compression of the
    paraboloid, the linear sum, the beam; everything but tension of the tension-only bond)
    does not fail and stops at max_load."""
    model = bp.make_model3(name, **MODELS[name])
    crit = model.criterion
    paths = [p for p in bp.default_paths3(model) if p.name in PATHS + ("compression",)]
    res = bp.envelope3(model, paths=paths, steps=STEPS, max_load=3.0)
    for p in res.paths:
        f = p.force_direction
        want = lam_star(name, crit, f)
        if not math.isfinite(want):
            assert not p.failed and p.stop == "max_load", (name, p.name)
            assert not math.isfinite(p.lam_star)
            continue
        assert p.failed, (name, p.name, want)
        assert p.lam_star == pytest.approx(want, rel=1e-9)
        assert p.rel_error == pytest.approx(0.5 / (STEPS + 0.5), rel=1e-9), (name, p.name)
        assert 0.0 < p.rel_error <= 1.0 / STEPS
        lam = p.failure["lam"]
        got = np.array([p.failure[k] for k in ("fn", "ft", "mb", "mt")])
        exp = lam * np.array([f[0], math.hypot(f[1], f[2]), math.hypot(f[3], f[4]), f[5]])
        sc = np.array(res.pair.scales)[[0, 2, 3, 4]]
        np.testing.assert_allclose(got / sc, exp / sc, rtol=0, atol=1e-9)
        assert p.path_deviation < 1e-9
        assert p.failure["step"] == STEPS + 1  # sim.breaks: the first step past λ*


def test_a_pure_mode_breaks_in_its_mode():
    """Thresholds: pure tension, shear, bending and twist paths break in the mode named by
    the one term that reaches 1."""
    model = bp.make_model3("thresholds", **MODELS["thresholds"])
    names = {"tension": "tension", "shear-2": "shear", "bending-1": "bending",
             "twist+": "twist"}
    paths = [p for p in bp.default_paths3(model) if p.name in names]
    res = bp.envelope3(model, paths=paths, steps=10)
    assert {p.name: p.mode for p in res.paths} == names


def test_the_command_line_writes_its_files(tmp_path, capsys):
    """``bondem envelope --dimension 3`` end to end: one line per default path, the files,
    strict JSON, the CSV's headers with units; 2D-only runs refuse the 3D options."""
    out = tmp_path / "env3"
    rc = bondem_main(["envelope", "--dimension", "3", "--criterion", "linear_sum",
                      "--steps", "20", "--fc-c", "3", "--out", str(out)])
    assert rc == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads((out / "envelope.json").read_text())
    assert len(lines) == summary["n_paths"] + 2  # paths, the ignored fc_c, the files
    assert summary["ignored_options"] == ["fc_c"] and summary["dimension"] == 3
    assert summary["max_path_rel_error"] <= 1 / 20
    assert summary["n_failed"] == summary["n_paths"] - 1  # compression never fails
    for name in summary["files"]:
        assert (out / name).stat().st_size > 0
    header = (out / "envelope.csv").read_text().splitlines()[0].split(",")
    assert "fn_N" in header and "mb_Nm" in header and "phit_rad" in header
    fields = {r["path"]: r["schema"]["fields"]
              for r in json.loads((out / "columns.json").read_text())["resources"]}
    for name in ("envelope.csv", "curves.csv"):  # columns.json describes each column
        head = (out / name).read_text().splitlines()[0].split(",")
        assert head == [x["name"] for x in fields[name]]
        assert all(x["unit"] and x["description"] for x in fields[name])
    with pytest.raises(BondemInputError, match="3D options"):
        bp.cli_envelope(out=tmp_path / "x", mt_c=1.0)
