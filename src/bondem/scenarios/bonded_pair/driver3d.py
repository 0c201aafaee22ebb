"""The bonded-pair envelope in 3D (issue 33; ``bondem envelope --dimension 3``): load one
bond between two spheres along paths in its measures (δn, δt, φ_b, φ_t), record its loads and
failure point, and compare them with the analytic criterion κ(N, |T|, |M_b|, M_t) = 0.

Set-up of one path
------------------
Particle 2 (id 1, radius R2) fixed at the origin with the identity orientation; particle 1
(id 0, radius R1) at d0 n0, n0 = e_x, identity orientation, d0 = R1 + R2 (+ ``gap``); the
bond made there (its reference: u0 = -n0, lever lengths l_i = R_i + gap/2, q_i⁰ = 1;
``bondem.spheres.bonds.geometry``). A path is a direction d of the measures in the
**bond-local frame** (n, e1, e2): n = -u (from particle 2 to 1), and (e1, e2) the reference
(e_y, e_z) carried by the smallest rotation that takes n0 to n (``geometry3d.frame``; well
defined and continuous along any path that does not turn the bond over). Its coordinates are
(δn, δt1, δt2, φb1, φb2, φt) with δt = δt1 e1 + δt2 e2, φ_b = φb1 e1 + φb2 e2 and
φ_t = φ·u as ``sim.bonds`` reports it; the target at λ is λ d. The 2D envelope is the
subspace (δn, δt1, φb2): shear along e_y, bending about e_z (2D's θ, counter-clockwise).

The kinematic inversion
-----------------------
With particle 2 fixed, ΔQ2 = 1 and φ = log(ΔQ1): the orientation is q1 = exp(φ) with
φ = φb1 e1 + φb2 e2 + φt u, and the centre x1 = (d0 + δn) w, u = -w. Then I2 - I1 =
v - (d0 + δn) w with v = l2 n0 + l1 exp([φ]×) n0, and δt = (1 - w wᵀ) v must equal
δt1 e1 + δt2 e2: v = δt + (w·v) w, so w = (v - δt)/|v - δt| (the branch w·v > 0 that holds at
the reference). e1, e2 and φ depend on w: the direction is the fixed point of that map
(``geometry3d.Pair3.pose``), a contraction of factor about (l1 |φ| + |δt|)/|v| (~ |φ|/2),
iterated from the previous step's w to 1e-15; the tests check with
``bondem.spheres.bonds.geometry.measures`` that the pose realises the target to round-off.

The drive
---------
Both particles are held (velocity and spin 0): at each step the driver sets particle 1's
pose for λ_k = k Δλ and runs one step, which evaluates the bond at that pose and commits a
failure (the break log ``sim.breaks``). The path is exact at every step (no chord, no drift)
and, no particle moving, inertia and the bond dashpots play no role: the test is exactly
quasi-static. Δλ = λ*/(``steps`` + 1/2), λ* the analytic failure factor of the path (the
criterion's terms ``criteria.kappa_terms4`` at its unit loads and the ray's closed form
``criteria.load_factor4``), so that κ = 0 falls in the middle of step ``steps`` + 1 (no
floating-point tie) and the first step with κ >= 0, where the bond breaks, overshoots λ* by
0.5/(``steps`` + 1/2) relative (at most one increment, 1/``steps``, whatever the criterion).

A path that does not fail (compression of a paraboloid, of a linear sum or of a beam, shear of
a tension-only bond, an infinite threshold) is driven until its load reaches ``max_load``
times the reference strengths and reported as "no failure up to ..." (or stops at the
geometric cap: |δn|, |δt| of a quarter of the smaller radius, |φ| of 0.5 rad).

Normalisation: the reference strengths are the criterion's own (N^c in tension, N_c in
compression, T^c, M_b^c, M_t^c; the beam's per-bond F_σ, F_τ, M_σ, M_τ), an infinite one
replaced by a finite one (``geometry3d.reference_strengths3``). Default paths are unit vectors
of the normalised loads (N, T1, T2, Mb1, Mb2, Mt), so their λ is the load in units of the
strengths. Loads are those of ``sim.bonds``: N = k_n δn tension-positive, T = k_t δt,
M_b = k_b φ_b, M_t = k_tw φ_t.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ...bonds import BondModel
from ...io import json_safe
from ...validation import BondemInputError
from .driver import drive_arguments, drive_end
from .geometry3d import (
    COMPONENTS,
    GEOMETRIC_CAP3,
    Pair3,
    Path3,
    as_paths3,
    components,
    default_paths3,
    frame,
    pair3,
)

CURVE_FIELDS3 = ("step", "lam", *COMPONENTS, "fn", "ft1", "ft2", "mb1", "mb2", "mt",
                 "kappa", "intact")
_FAIL_KEYS = ("step", "lam", "fn", "ft", "mb", "mt", "kappa_n", "kappa_t", "kappa_b",
              "kappa_tw", *COMPONENTS)


@dataclass
class PathResult3:
    """One 3D path: its unit-load ``direction`` (``COMPONENTS``) and loads per unit λ
    ``force_direction`` (N, T1, T2, Mb1, Mb2, Mt), whether it ``failed`` and in which
    ``mode``, the ``failure`` point (``_FAIL_KEYS``: the break log's loads fn, ft = |T|,
    mb = |M_b|, mt and κ terms, the measures at failure; NaN when intact), the analytic
    ``lam_star`` of the path and ``rel_error`` = λ_failure/λ* - 1, the analytic point along
    the measured loads ``predicted`` (fn, ft, mb, mt, rel_error = measured load factor - 1),
    ``curves`` (CURVE_FIELDS3 arrays), ``path_deviation`` (largest normalised deviation of
    the measures from λ d, over λ), the normalised load ``reached``, the loads of the intact
    record of largest load ``largest``, why it stopped (``stop``), ``steps`` run, ``dlam``."""

    name: str
    direction: np.ndarray
    force_direction: np.ndarray
    failed: bool
    mode: str
    failure: dict
    lam_star: float
    rel_error: float
    predicted: dict
    curves: dict
    path_deviation: float
    reached: float
    largest: dict
    stop: str
    steps: int
    dlam: float

    @property
    def status(self) -> str:
        if self.failed:
            f = self.failure
            return (f"failed ({self.mode}) at fn={f['fn']:.6g} N, |ft|={f['ft']:.6g} N, "
                    f"|mb|={f['mb']:.6g} N m, mt={f['mt']:.6g} N m")
        g = self.largest
        return (f"no failure up to fn={g['fn']:.6g} N, |ft|={g['ft']:.6g} N, "
                f"|mb|={g['mb']:.6g} N m, mt={g['mt']:.6g} N m ({self.reached:.4g} x the "
                f"reference strengths; stop: {self.stop})")


@dataclass
class EnvelopeResult3:
    """All paths of an ``envelope3`` run, with the model and the pair."""

    model: BondModel
    pair: Pair3
    density: float
    steps: int
    every: int
    max_load: float
    paths: list[PathResult3] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def criterion(self):
        return self.model.criterion

    def __getitem__(self, name: str) -> PathResult3:
        for p in self.paths:
            if p.name == name:
                return p
        raise KeyError(name)

    def table(self) -> list[dict]:
        """One row per path (the columns of envelope.csv)."""
        rows = []
        for p in self.paths:
            row = {"path": p.name}
            row.update({f"dir_{k}": float(v) for k, v in zip(COMPONENTS, p.direction,
                                                              strict=True)})
            row.update({f"dir_{k}": float(v) for k, v in zip(
                ("fn", "ft1", "ft2", "mb1", "mb2", "mt"), p.force_direction, strict=True)})
            row.update({"failed": int(p.failed), "mode": p.mode})
            row.update({k: p.failure[k] for k in _FAIL_KEYS})
            row.update({f"pred_{k}": p.predicted[k] for k in ("fn", "ft", "mb", "mt")})
            row.update({"rel_error": p.predicted["rel_error"], "path_lam": p.lam_star,
                        "path_rel_error": p.rel_error, "path_deviation": p.path_deviation,
                        "reached_load": p.reached, "stop": p.stop, "status": p.status})
            rows.append(row)
        return rows

    def summary(self) -> dict:
        """Settings and accuracy figures (JSON-safe: non-finite numbers become None)."""
        from .geometry3d import CRITERIA3

        c, g = self.criterion, self.pair
        failed = [p for p in self.paths if p.failed]

        def worst(vals):
            vals = [abs(v) for v in vals if math.isfinite(v)]
            return max(vals) if vals else None

        name = next((n for n, cls in CRITERIA3.items() if type(c) is cls), type(c).__name__)
        st = dict(zip(("fn", "fc", "ft", "mb", "mt", "tanphi"), g.strengths, strict=True))
        return json_safe({
            "dimension": 3, "criterion": {"name": name, "repr": repr(c), **st},
            "law": dict(zip(("kn", "kt", "kb", "ktw"), g.k, strict=True)),
            "inelastic": ("damage" if self.model.damage else
                          "plasticity" if self.model.plasticity else "brittle"),
            "radius": [g.r1, g.r2], "gap": g.gap, "density": self.density,
            "frame": "n = -u; e1, e2 = (e_y, e_z) carried by the smallest rotation e_x -> n",
            "steps_to_failure": self.steps, "record_every": self.every,
            "max_load": self.max_load,
            "reference_strengths": dict(zip(("fn", "fc", "ft", "mb", "mt"), g.scales,
                                            strict=True)),
            "resolution_rel": 1.0 / self.steps, "n_paths": len(self.paths),
            "n_failed": len(failed),
            "max_rel_error": worst(p.predicted["rel_error"] for p in failed),
            "max_path_rel_error": worst(p.rel_error for p in failed),
            "max_path_deviation": worst(p.path_deviation for p in self.paths),
            "wall_time": self.wall_time,
            "paths": [{"name": p.name, "failed": p.failed, "mode": p.mode,
                       **{k: p.failure[k] for k in ("fn", "ft", "mb", "mt")},
                       "lam_star": p.lam_star, "rel_error": p.predicted["rel_error"],
                       "path_rel_error": p.rel_error, "reached_load": p.reached,
                       "status": p.status} for p in self.paths]})


# ---------------------------------------------------------------------- the driver
def envelope3(model: BondModel, radius=(1e-3, 1e-3), density: float = 2500.0, paths=None,
              steps: int = 1000, every: int | None = None, max_load: float = 10.0,
              overshoot: float = 1.5, gap: float = 0.0, contact=None) -> EnvelopeResult3:
    """Load a bonded pair of spheres along each path; record its loads and failure point.

    Parameters
    ----------
    model : BondModel
        The bond under test (run without re-bonding: each path ends at its first break).
    radius : float or (float, float)
        R1, R2 [m].
    density : float
        [kg/m³] (masses only: the pair is driven kinematically).
    paths : list, optional
        ``Path3``, (name, direction) or bare 6-vectors (``COMPONENTS``); None: the default
        set (``geometry3d.default_paths3``).
    steps : int
        Steps to the analytic failure load of each path (the resolution, 1/steps relative).
    every : int, optional
        Steps between records of the curves (default steps // 100).
    max_load : float
        Paths that do not fail stop at this load in units of the reference strengths [-].
    overshoot : float
        A failing path stops without failure at this multiple of its λ* [-] (> 1).
    gap : float
        Bond across an interposed binder [m].
    contact : ContactModel, optional
        The contact law after the break (default linear, k_n of the bond, friction 0.5).

    Returns
    -------
    EnvelopeResult3
    """
    from ... import contact as _contact

    t0 = time.perf_counter()
    g = pair3(model, radius, gap)
    density, every, max_load, overshoot = drive_arguments(density, steps, every, max_load,
                                                          overshoot)
    contact = contact or _contact.Linear(kn=g.k[0], friction=0.5, damping_ratio=0.0)
    plist = (default_paths3(model, (g.r1, g.r2), gap) if paths is None
             else as_paths3(paths))
    res = EnvelopeResult3(model=model, pair=g, density=density, steps=int(steps),
                          every=every, max_load=max_load)
    for p in plist:
        res.paths.append(_drive3(model, g, p, density, int(steps), every, max_load,
                                 overshoot, contact))
    res.wall_time = time.perf_counter() - t0
    return res


def _nan_failure() -> dict:
    return dict.fromkeys(_FAIL_KEYS, math.nan) | {"step": -1}


def _drive3(model, g: Pair3, path: Path3, density, steps, every, max_load, overshoot,
            contact) -> PathResult3:
    from ...spheres import Simulation

    d = np.asarray(path.direction, float)
    f = g.loads(d)
    norm = float(g.normalised(f))
    if not norm > 0.0:
        raise BondemInputError(f"path {path.name!r}: direction {tuple(d)} loads no stiff DOF "
                               f"(k_n, k_t, k_b, k_tw = {g.k})")
    d, f = d / norm, f / norm  # λ is now the load in units of the reference strengths
    lam_star = g.lam_star(f)
    rmin = min(g.r1, g.r2)
    caps = [(GEOMETRIC_CAP3[0] * rmin, abs(d[0])),
            (GEOMETRIC_CAP3[1] * rmin, math.hypot(d[1], d[2])),
            (GEOMETRIC_CAP3[2], math.sqrt(float(d[3:] @ d[3:])))]
    lam_geom = min((c / a for c, a in caps if a > 0), default=math.inf)
    lam_end, stop, dlam = drive_end(model, lam_star, lam_geom, overshoot, max_load, steps)
    if stop != "overshoot":  # the path ends before λ*: resolve it with ``steps`` steps
        dlam = min(dlam, lam_end / steps)
    n_total = max(1, math.floor(lam_end / dlam + 1e-9))

    sim = Simulation(contact)
    x0, _, w = g.pose(np.zeros(6))
    sim.add_particles([x0, [0.0, 0.0, 0.0]], [g.r1, g.r2], density=density)
    first_failure = copy.copy(model)  # the failure point is the first break: no re-bonding
    first_failure.rebond = False
    sim.bond([[0, 1]], first_failure)
    sim.fix([0, 1])
    rows: list[tuple] = []

    def measured(s):
        b = s.bonds
        return components(-b.u[0], b.dn[0], b.dt[0], b.phi[0])

    def record(s, k):
        b = s.bonds
        e1, e2 = frame(-b.u[0])
        rows.append((k, k * dlam, *measured(s), b.fn[0], b.ft[0] @ e1, b.ft[0] @ e2,
                     b.mb[0] @ e1, b.mb[0] @ e2, b.mt[0], b.kappa[0], 1.0))

    sim.compute_forces()
    record(sim, 0)
    p = sim.particles
    failed = False
    for k in range(1, n_total + 1):
        x1, q1, w = g.pose(k * dlam * d, w)
        p.x[0] = x1
        p.q[0] = q1
        sim.run(1)
        if not sim.bonds.intact[0]:
            failed = True
            break
        if k % every == 0 or k == n_total:
            record(sim, k)
    failure, mode, pred = _nan_failure(), "none", dict.fromkeys(
        ("fn", "ft", "mb", "mt", "rel_error"), math.nan)
    rel_error = math.nan
    if failed:
        log = sim.breaks
        step = int(log["step"][0])
        failure = {"step": step, "lam": k * dlam, **{
            key: float(log[key][0]) for key in _FAIL_KEYS[2:10]}}
        failure.update(zip(COMPONENTS, (float(v) for v in measured(sim)), strict=True))
        mode = str(log["mode"][0])
        c = np.array([failure[key] for key in COMPONENTS])
        lo = g.loads(c)  # the elastic loads of the measures kept at the failure step
        rows.append((step, k * dlam, *c, *lo, g.kappa(lo), 0.0))
        fm = np.array([failure["fn"], failure["ft"], 0.0, failure["mb"], 0.0, failure["mt"]])
        s_m = g.lam_star(fm)  # the measured loads times s_m lie on κ = 0
        if math.isfinite(s_m) and s_m > 0:
            pred = {"fn": s_m * fm[0], "ft": s_m * fm[1], "mb": s_m * fm[3],
                    "mt": s_m * fm[5], "rel_error": 1.0 / s_m - 1.0}
        rel_error = failure["lam"] / lam_star - 1.0
        stop = "failure"
    curves = {key: np.array(col) for key, col in zip(CURVE_FIELDS3, zip(*rows, strict=True),
                                                     strict=True)}
    curves["step"] = curves["step"].astype(np.int64)
    curves["intact"] = curves["intact"].astype(bool)
    lam = curves["lam"]
    meas = np.stack([curves[key] for key in COMPONENTS])
    ok = lam > 0
    err = g.normalised(g.loads((meas - lam * d[:, None]).T).T)
    dev = err[ok] / lam[ok] if ok.any() else np.zeros(1)
    loads = np.stack([curves[key] for key in ("fn", "ft1", "ft2", "mb1", "mb2", "mt")])
    load = np.where(curves["intact"], g.normalised(loads), -1.0)
    top = int(np.argmax(load))
    largest = {"fn": float(loads[0, top]), "ft": float(math.hypot(*loads[1:3, top])),
               "mb": float(math.hypot(*loads[3:5, top])), "mt": float(loads[5, top])}
    return PathResult3(
        name=path.name, direction=d, force_direction=f, failed=failed, mode=mode,
        failure=failure, lam_star=lam_star, rel_error=rel_error, predicted=pred,
        curves=curves, path_deviation=float(np.max(dev)), reached=float(load[top]),
        largest=largest, stop=stop, steps=int(sim.step), dlam=dlam)

