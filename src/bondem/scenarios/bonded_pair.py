"""The bonded-pair test of the experiments (seed, section 3, Figs. 4-5): load one bond along
displacement paths, record its force-displacement curves and failure points, and compare them
with the analytic failure surface κ = 0 in the (f_n, f_t, M) space.

This is how the seed's paraboloid was fitted (tension, compression, shear and torque tests on
pairs of glued cylinders), and what a user runs to verify a criterion or to calibrate one.

Set-up of one path
------------------
Two disks bonded at exact contact: particle 2 (id 1) fixed at the origin, particle 1 (id 0)
at (d0, 0), d0 = R1 + R2 (+ ``gap`` for a bond across an interposed binder); the bond point P
is on the line of centres at a1 = R1 + gap/2 from C1 and a2 = R2 + gap/2 from C2. A path is a
direction d = (d_n, d_t, d_θ) in the space of the bond's own displacements (eqs. 4-6); the
load parameter λ grows linearly in time and the target is (δn, δt, θ) = λ d.

Prescribed motion (the lever arm)
---------------------------------
Turning particle 1 about its own centre moves its material point I1 by a1 θ along t: a
"pure rotation" that way is rotation plus shear. The driver inverts the bond kinematics
exactly instead. With particle 2 fixed, C1 = ρ (cos β, sin β) and particle 1 turned by φ:

    δn = ρ - d0,    θ = φ,    δt = a1 sin(φ - β) - a2 sin β,

so the pose that realises (δn, δt, θ) is ρ = d0 + δn, φ = θ and

    β = ψ - arcsin(δt / R_c),   ψ = atan2(A, B),   R_c = sqrt(A² + B²),
    A = a1 sin θ,   B = a1 cos θ + a2.

Pure shear is then an orbit of C1 about C2 at constant distance without spin (no second-order
stretch: δn = 0 exactly); pure rotation is particle 1 *rolling without slip* over particle 2
(C1 orbits by β ≈ a1 θ / (a1 + a2), half of θ for equal radii), which keeps I1 on I2 (δt = 0).
Particle 1 is fully kinematic: every ``every`` steps the callback of ``Simulation.run`` sets its
velocity and spin so that it lands exactly on the pose of the next record (a feedback on the
position: no drift); within a chunk it moves along the chord of its target curve, a
second-order deviation (ρ Δβ²/8 along n, |Δρ Δβ|/4 along t, Δρ and Δβ the changes of one
chunk: 1e-9 to 1e-7 of the failure load with the defaults) that the tests bound.

Both particles being kinematic, inertia plays no role: the test is exactly quasi-static at any
rate. The rate only sets the resolution: λ grows by λ*/(``steps`` + 1/2) per step, λ* the
analytic failure load of the path, so that the surface falls in the middle of step
``steps`` + 1 (no floating-point tie on κ = 0) and the first step with κ >= 0, where the bond
breaks (forces logged by ``sim.breaks``), overshoots it by half an increment: the measured
failure load exceeds the analytic one by 0.5/(``steps`` + 1/2) relative (at most one
increment, 1/``steps``, whatever the criterion). Bond dashpots (``damping_ratio`` > 0) add
c δ̇ to the recorded forces (``curves``), a share c / (k ``steps`` dt) = 2ζ / (ω dt ``steps``)
of the failure force (5ζ/``steps`` to 10ζ/``steps`` at the default time step); the criterion,
and so the failure point, uses the elastic forces only.

A path that does not fail (compression of a paraboloid, shear of a tension-only bond, a
threshold that is infinite) is driven until its force reaches ``max_load`` times the reference
strengths and reported as "no failure up to ..." (or stops at a geometric cap: displacements
of a quarter radius, a rotation of 0.5 rad).

Normalisation: the reference strengths are the criterion's thresholds (f_n^c for tension,
f_c^c for compression, f_t^c, M^c), an infinite one replaced by a finite one (f_n^c, then f_t^c,
f_c^c; M^c by that force times the lever arm min(a1, a2)). Default paths are unit vectors in
these normalised force coordinates, so their λ is the load in units of the strengths.

Conventions as ``sim.bonds`` reports them (the README's table): f_n tension-positive, f_t and
M the work conjugates of δt and θ (f_t = k_t δt, M = k_r θ): the default paths load with
positive f_t and M (the rotation path turns particle 1 counter-clockwise, θ > 0).
"""

from __future__ import annotations

import argparse
import copy
import csv
import io
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path as _FsPath

import numpy as np

from .. import contact as _contact
from ..bonds import BondModel, Elliptic, LinearElastic, Paraboloid, TensionOnly, Thresholds
from ..bonds.criteria import ELLIPTIC, PARABOLOID, TENSION, THRESHOLDS, Criterion
from ..io import atomic_write, json_safe, write_png
from ..simulation import Simulation
from ..validation import BondemInputError, positive

CRITERIA = {"tension": TensionOnly, "thresholds": Thresholds, "elliptic": Elliptic,
            "paraboloid": Paraboloid}
MODE_COLORS = {"tension": "tab:red", "compression": "tab:blue", "shear": "tab:green",
               "moment": "tab:purple", "mixed": "tab:orange", "none": "0.5"}
GEOMETRIC_CAP = (0.25, 0.25, 0.5)  # |δn|, |δt| in radii (the smaller), |θ| in rad
CURVE_FIELDS = ("step", "lam", "dn", "dt", "theta", "fn", "ft", "M", "kappa", "x1", "y1",
                "phi1", "intact")


# ---------------------------------------------------------------------- analytic surface
def kappa(criterion: Criterion, fn, ft, m) -> np.ndarray:
    """κ(f_n, f_t, M) of ``criterion`` (f_n tension-positive), vectorised; written from the
    criteria's definitions independently of the compiled kernel it verifies."""
    c = criterion
    N, T, W = (np.asarray(a, float) for a in np.broadcast_arrays(fn, ft, m))
    with np.errstate(divide="ignore", invalid="ignore"):
        rn = N / c.fn_c  # x / inf = 0: an infinite threshold never contributes
        rc = -N / c.fc_c
        rt = np.abs(T) / c.ft_c
        rm = np.abs(W) / c.m_c
    if c.kind == TENSION:
        return rn - 1.0
    if c.kind == THRESHOLDS:
        return np.maximum.reduce([np.where(N >= 0, rn, rc), rt, rm]) - 1.0
    if c.kind == ELLIPTIC:
        return np.where(N >= 0, rn, rc) ** 2 + rt**2 + rm**2 - 1.0
    if c.kind == PARABOLOID:
        return rn + rt**2 + rm**2 - 1.0
    raise BondemInputError(f"criterion={criterion!r}: unknown kind {c.kind}")


def ray_failure(criterion: Criterion, fn, ft, m) -> np.ndarray:
    """The factor s >= 0 for which s (f_n, f_t, M) lies on κ = 0 (inf: the ray never fails),
    vectorised, in closed form for each criterion."""
    c = criterion
    N, T, W = (np.asarray(a, float) for a in np.broadcast_arrays(fn, ft, m))
    with np.errstate(divide="ignore", invalid="ignore"):
        rn = np.where(N > 0, N / c.fn_c, 0.0)  # tension and compression ratios per unit s
        rc = np.where(N < 0, -N / c.fc_c, 0.0)
        rt = np.abs(T) / c.ft_c
        rm = np.abs(W) / c.m_c
        if c.kind == TENSION:
            return np.where(rn > 0, 1.0 / rn, np.inf)
        if c.kind == THRESHOLDS:
            r = np.maximum.reduce([rn, rc, rt, rm])
            return np.where(r > 0, 1.0 / r, np.inf)
        if c.kind == ELLIPTIC:
            q = rn**2 + rc**2 + rt**2 + rm**2
            return np.where(q > 0, 1.0 / np.sqrt(q), np.inf)
        if c.kind == PARABOLOID:  # q s² + p s - 1 = 0, the positive root without cancellation
            p = N / c.fn_c
            q = rt**2 + rm**2
            root = np.sqrt(p * p + 4.0 * q)
            s_pos = 2.0 / (p + root)  # p >= 0
            s_neg = np.where(q > 0, (root - p) / (2.0 * q), np.inf)  # p < 0
            return np.where(p >= 0, np.where(p + root > 0, s_pos, np.inf), s_neg)
    raise BondemInputError(f"criterion={criterion!r}: unknown kind {c.kind}")


def reference_strengths(criterion: Criterion, lever: float) -> tuple[float, float, float, float]:
    """(F_n, F_c, F_t, M_ref): the strengths that normalise forces (see the module doc)."""
    c = criterion
    finite = [v for v in (c.fn_c, c.ft_c, c.fc_c) if math.isfinite(v)]
    if finite:
        f_any = finite[0]
    elif math.isfinite(c.m_c):
        f_any = c.m_c / lever
    else:
        f_any = 1.0
    fn = c.fn_c if math.isfinite(c.fn_c) else f_any
    fc = c.fc_c if math.isfinite(c.fc_c) else fn
    ft = c.ft_c if math.isfinite(c.ft_c) else f_any
    mr = c.m_c if math.isfinite(c.m_c) else f_any * lever
    return fn, fc, ft, mr


def normalised_load(scales, fn, ft, m) -> np.ndarray:
    """|(f_n, f_t, M)| in units of the reference strengths (compression by F_c)."""
    Fn, Fc, Ft, Mr = scales
    fn = np.asarray(fn, float)
    return np.sqrt((fn / np.where(fn >= 0, Fn, Fc)) ** 2 + (np.asarray(ft) / Ft) ** 2
                   + (np.asarray(m) / Mr) ** 2)


# ---------------------------------------------------------------------- paths
@dataclass
class Path:
    """A loading path: ``direction`` (d_n [m], d_t [m], d_θ [rad]) of the bond displacements
    (δn, δt, θ) = λ d (any scale: it is renormalised to a unit normalised load)."""

    name: str
    direction: tuple[float, float, float]


@dataclass
class _Geometry:
    r1: float
    r2: float
    gap: float
    kn: float
    kt: float
    kr: float
    scales: tuple[float, float, float, float]

    @property
    def d0(self) -> float:
        return self.r1 + self.r2 + self.gap

    @property
    def a1(self) -> float:
        return self.r1 + 0.5 * self.gap

    @property
    def a2(self) -> float:
        return self.r2 + 0.5 * self.gap

    def force_of(self, d) -> np.ndarray:
        """Elastic (tension-positive f_n, f_t, M) of displacements (δn, δt, θ)."""
        d = np.asarray(d, float)
        return np.array([self.kn * d[0], self.kt * d[1], self.kr * d[2]]) + 0.0  # no -0

    def pose(self, dn: float, dt: float, th: float) -> tuple[float, float, float]:
        """(x, y, φ) of particle 1 realising (δn, δt, θ) exactly (module doc)."""
        A = self.a1 * math.sin(th)
        B = self.a1 * math.cos(th) + self.a2
        rc = math.hypot(A, B)
        if abs(dt) >= rc:
            raise BondemInputError(f"δt={dt!r} m: no pose realises it (|δt| < {rc:.6g} m)")
        beta = math.atan2(A, B) - math.asin(dt / rc)
        rho = self.d0 + dn
        return rho * math.cos(beta), rho * math.sin(beta), th


def _geometry(model: BondModel, radius, gap: float) -> _Geometry:
    if not isinstance(model, BondModel):
        raise BondemInputError(f"model={model!r}: expected bondem.bonds.BondModel")
    r = np.broadcast_to(np.asarray(radius, float), (2,))
    r1, r2 = positive("radius[0]", r[0]), positive("radius[1]", r[1])
    gap = positive("gap", gap, allow_zero=True)
    kn, kt, kr = (float(k[0]) for k in model.law.stiffness(np.array([r1]), np.array([r2])))
    g = _Geometry(r1, r2, gap, kn, kt, kr, (1.0, 1.0, 1.0, 1.0))
    g.scales = reference_strengths(model.criterion, min(g.a1, g.a2))
    return g


def _plane_paths(g: _Geometry):
    """Pure paths, then proportional ones: angles in the normalised (f_n, f_t), (f_n, M) and
    (f_t, M) planes, measured from the first axis towards the second (beyond 90°: the first
    force is compressive)."""
    yield "tension", (1.0, 0.0, 0.0)
    yield "compression", (-1.0, 0.0, 0.0)
    yield "shear", (0.0, 1.0, 0.0)
    yield "rotation", (0.0, 0.0, 1.0)
    for a in (30, 60, 120, 150):
        c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
        yield f"fn-ft@{a}", (c, s, 0.0)
    for a in (30, 60, 120, 150):
        c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
        yield f"fn-M@{a}", (c, 0.0, s)
    for a in (30, 45, 60):
        c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
        yield f"ft-M@{a}", (0.0, c, s)


def default_paths(model: BondModel, radius=(1e-3, 1e-3), gap: float = 0.0) -> list[Path]:
    """The default set: pure tension, compression, shear and rotation, and 11 proportional
    paths in the (f_n, f_t), (f_n, M) and (f_t, M) planes (unit vectors of the normalised
    force space, turned into displacement directions with the bond stiffnesses). Paths that
    load a DOF of zero stiffness are left out."""
    g = _geometry(model, radius, gap)
    Fn, Fc, Ft, Mr = g.scales
    out = []
    for name, (gn, gt, gm) in _plane_paths(g):
        if (gt and g.kt == 0.0) or (gm and g.kr == 0.0):
            continue
        f = (gn * (Fn if gn >= 0 else Fc), gt * Ft, gm * Mr)
        out.append(Path(name, (f[0] / g.kn, f[1] / g.kt if gt else 0.0,
                               f[2] / g.kr if gm else 0.0)))
    return out


def _as_paths(paths) -> list[Path]:
    out = []
    for k, p in enumerate(paths):
        if isinstance(p, Path):
            out.append(p)
        elif isinstance(p, dict):
            out.append(Path(str(p.get("name", f"path{k}")), tuple(p["direction"])))
        elif len(p) == 2 and isinstance(p[0], str):
            out.append(Path(p[0], tuple(p[1])))
        else:
            out.append(Path(f"path{k}", tuple(p)))
        d = np.asarray(out[-1].direction, float)
        if d.shape != (3,) or not np.isfinite(d).all():
            raise BondemInputError(f"paths[{k}]: direction {out[-1].direction!r}: expected 3 "
                                   "finite numbers (d_n [m], d_t [m], d_theta [rad])")
    if not out:
        raise BondemInputError("paths: empty")
    return out


# ---------------------------------------------------------------------- results
@dataclass
class PathResult:
    """One path: its unit-load displacement ``direction`` and elastic ``force_direction``
    (tension-positive f_n, f_t, M per unit λ), whether it ``failed`` and in which ``mode``,
    the ``failure`` point (dict: step, lam, fn, ft, M, dn, dt, theta, kappa, kappa_n, kappa_t,
    kappa_m; NaN when intact), the analytic failure point ``predicted`` along the measured force
    direction (fn, ft, M, rel_error = load factor - 1), the analytic failure point of the
    prescribed path ``path_predicted`` (lam, fn, ft, M, rel_error), ``curves`` (arrays of
    CURVE_FIELDS: every record and the failure step), the largest normalised deviation of the
    measured displacements from λ d (``path_deviation``), the normalised load ``reached`` and
    the forces of the intact record of largest load (``largest``: fn, ft, M; the peak of the
    curve, i.e. the strength, of a damaged or plastic bond) and why the
    drive stopped (``stop``: "failure", "max_load", "geometry" or "overshoot"); ``steps`` run,
    the load increment ``dlam`` per step and the displacement ``rates``."""

    name: str
    direction: np.ndarray
    force_direction: np.ndarray
    failed: bool
    mode: str
    failure: dict
    predicted: dict
    path_predicted: dict
    curves: dict
    path_deviation: float
    reached: float
    largest: dict
    stop: str
    steps: int
    dlam: float
    rates: np.ndarray  # (δn, δt, θ) per second [m/s, m/s, rad/s]

    @property
    def status(self) -> str:
        if self.failed:
            return (f"failed ({self.mode}) at fn={self.failure['fn']:.6g} N, "
                    f"ft={self.failure['ft']:.6g} N, M={self.failure['M']:.6g} N m")
        g = self.largest
        return (f"no failure up to fn={g['fn']:.6g} N, ft={g['ft']:.6g} N, M={g['M']:.6g} N m "
                f"({self.reached:.4g} x the reference strengths; stop: {self.stop})")


@dataclass
class EnvelopeResult:
    """All paths of an ``envelope`` run, with the model, geometry and time step."""

    model: BondModel
    radius: tuple[float, float]
    gap: float
    density: float
    dt: float
    steps: int
    every: int
    max_load: float
    scales: tuple[float, float, float, float]
    stiffness: tuple[float, float, float]
    paths: list[PathResult] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def criterion(self) -> Criterion:
        return self.model.criterion

    def __getitem__(self, name: str) -> PathResult:
        for p in self.paths:
            if p.name == name:
                return p
        raise KeyError(name)

    def table(self) -> list[dict]:
        """One row per path (the columns of envelope.csv)."""
        rows = []
        for p in self.paths:
            f, pr, pp = p.failure, p.predicted, p.path_predicted
            rows.append({
                "path": p.name,
                "dir_dn": p.direction[0], "dir_dt": p.direction[1], "dir_theta": p.direction[2],
                "dir_fn": p.force_direction[0], "dir_ft": p.force_direction[1],
                "dir_M": p.force_direction[2],
                "failed": int(p.failed), "mode": p.mode, "step": f["step"], "lam": f["lam"],
                "fn": f["fn"], "ft": f["ft"], "M": f["M"],
                "dn": f["dn"], "dt": f["dt"], "theta": f["theta"],
                "kappa": f["kappa"], "kappa_n": f["kappa_n"], "kappa_t": f["kappa_t"],
                "kappa_m": f["kappa_m"],
                "pred_fn": pr["fn"], "pred_ft": pr["ft"], "pred_M": pr["M"],
                "rel_error": pr["rel_error"],
                "path_lam": pp["lam"], "path_pred_fn": pp["fn"], "path_pred_ft": pp["ft"],
                "path_pred_M": pp["M"], "path_rel_error": pp["rel_error"],
                "path_deviation": p.path_deviation, "reached_load": p.reached, "stop": p.stop,
                "status": p.status})
        return rows

    def summary(self) -> dict:
        """Settings and accuracy figures (JSON-safe: non-finite numbers become None)."""
        c, law = self.criterion, self.model.law
        failed = [p for p in self.paths if p.failed]

        def worst(vals):
            vals = [abs(v) for v in vals if math.isfinite(v)]
            return max(vals) if vals else None

        s = {
            "criterion": {"name": _criterion_name(c), "fn_c": c.fn_c, "fc_c": c.fc_c,
                          "ft_c": c.ft_c, "m_c": c.m_c},
            "law": {"kn": self.stiffness[0], "kt": self.stiffness[1], "kr": self.stiffness[2],
                    "damping_ratio": law.damping_ratio},
            "inelastic": ("damage" if self.model.damage else
                          "plasticity" if self.model.plasticity else "brittle"),
            "radius": list(self.radius), "gap": self.gap, "density": self.density,
            "dt": self.dt, "steps_to_failure": self.steps, "record_every": self.every,
            "max_load": self.max_load,
            "reference_strengths": dict(zip(("fn", "fc", "ft", "M"), self.scales, strict=True)),
            "resolution_rel": 1.0 / self.steps,
            "n_paths": len(self.paths), "n_failed": len(failed),
            "max_rel_error": worst(p.predicted["rel_error"] for p in failed),
            "max_path_rel_error": worst(p.path_predicted["rel_error"] for p in failed),
            "max_kappa_at_failure": worst(p.failure["kappa"] for p in failed),
            "max_path_deviation": worst(p.path_deviation for p in self.paths),
            "paths": [{"name": p.name, "failed": p.failed, "mode": p.mode,
                       "fn": p.failure["fn"], "ft": p.failure["ft"], "M": p.failure["M"],
                       "rel_error": p.predicted["rel_error"],
                       "path_rel_error": p.path_predicted["rel_error"],
                       "reached_load": p.reached, "status": p.status} for p in self.paths],
        }
        return json_safe(s)


def _criterion_name(c: Criterion) -> str:
    for name, cls in CRITERIA.items():
        if type(c) is cls or c.kind == cls.kind:
            return name
    return type(c).__name__



class _StopPathError(Exception):
    """Raised by the run callback to end a path (failure or end of the drive)."""


_NAN_FAILURE = {"step": -1, "lam": math.nan, "fn": math.nan, "ft": math.nan, "M": math.nan,
                "dn": math.nan, "dt": math.nan, "theta": math.nan, "kappa": math.nan,
                "kappa_n": math.nan, "kappa_t": math.nan, "kappa_m": math.nan}


# ---------------------------------------------------------------------- the driver
def envelope(model: BondModel, radius=(1e-3, 1e-3), density: float = 2500.0, paths=None,
             steps: int = 1000, every: int | None = None, max_load: float = 10.0,
             overshoot: float = 1.5, gap: float = 0.0, contact=None,
             thickness: float = 1.0) -> EnvelopeResult:
    """Load a bonded pair along each path and record its curves and failure point.

    model: the bond model under test; radius (R1, R2) [m] (or one radius); density [kg/m³]
    (masses only set the time step: the pair is driven kinematically); paths: None (the
    default set, ``default_paths``) or a list of ``Path``, (name, (d_n, d_t, d_θ)) or bare
    directions; steps: steps to the analytic failure load of each path (the resolution of the
    failure point, 1/steps relative); every: steps between records (default steps // 100);
    max_load: paths that do not fail are driven up to this load in units of the reference
    strengths; overshoot: a failing path stops without failure at this multiple of its
    analytic failure load (a damaged bond: at least 1.2 s_f times); gap [m]: bond across an
    interposed binder; contact: the contact law after the break (default linear, the bond's
    k_n, friction 0.5, undamped); thickness [m] of the disks. A model with ``rebond=True`` is
    run without re-bonding: each path ends at its first break.
    """
    t0 = time.perf_counter()
    g = _geometry(model, radius, gap)
    density = positive("density", density)
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
        raise BondemInputError(f"steps={steps!r}: must be an integer >= 1")
    every = max(1, int(steps) // 100) if every is None else int(every)
    if every < 1:
        raise BondemInputError(f"every={every!r}: must be >= 1")
    max_load = positive("max_load", max_load)
    overshoot = positive("overshoot", overshoot)
    if overshoot <= 1.0:
        raise BondemInputError(f"overshoot={overshoot!r}: must be > 1")
    contact = contact or _contact.Linear(kn=g.kn, friction=0.5, damping_ratio=0.0)
    plist = default_paths(model, (g.r1, g.r2), gap) if paths is None else _as_paths(paths)
    res = EnvelopeResult(model=model, radius=(g.r1, g.r2), gap=gap, density=density,
                         dt=math.nan, steps=int(steps), every=every, max_load=max_load,
                         scales=g.scales, stiffness=(g.kn, g.kt, g.kr))
    for p in plist:
        pr, dt = _drive(model, g, p, density, int(steps), every, max_load, overshoot, contact,
                        thickness)
        res.paths.append(pr)
        res.dt = dt
    res.wall_time = time.perf_counter() - t0
    return res


def _drive(model, g: _Geometry, path: Path, density, steps, every, max_load, overshoot,
           contact, thickness):
    crit = model.criterion
    d = np.asarray(path.direction, float)
    f = g.force_of(d)
    norm = float(normalised_load(g.scales, *f))
    if not norm > 0.0:
        raise BondemInputError(f"path {path.name!r}: direction {tuple(d)} loads no stiff DOF "
                               f"(k_n, k_t, k_r = {g.kn}, {g.kt}, {g.kr})")
    d, f = d / norm, f / norm  # λ is now the load in units of the reference strengths
    lam_star = float(ray_failure(crit, *f))
    # end of the drive: past the analytic failure, or the load / geometric cap
    cap = np.array(GEOMETRIC_CAP) * np.array([min(g.r1, g.r2), min(g.r1, g.r2), 1.0])
    with np.errstate(divide="ignore"):
        lam_geom = float(np.min(np.where(d != 0, cap / np.abs(d), np.inf)))
    if math.isfinite(lam_star):
        factor = overshoot
        if model.damage is not None:
            factor = max(factor, 1.2 * model.damage.softening_ratio)
        if model.plasticity is not None:
            factor = max_load / lam_star  # ductile: its failure is not on κ = 0
        lam_end, stop = factor * lam_star, "overshoot"
        dlam = lam_star / (steps + 0.5)  # κ = 0 mid-step: no floating-point tie
    else:
        lam_end, stop = max_load, "max_load"
        dlam = max_load / steps
    if max_load < lam_end:
        lam_end, stop = max_load, "max_load"
    if lam_geom < lam_end:
        lam_end, stop = lam_geom, "geometry"
    n_chunks = max(1, math.ceil(lam_end / (dlam * every) - 1e-9))
    n_total = n_chunks * every

    sim = Simulation(contact=contact, thickness=thickness, threads=1)
    sim.add_particles(x=[[g.d0, 0.0], [0.0, 0.0]], radius=[g.r1, g.r2], density=density)
    first_failure = copy.copy(model)  # the failure point is the first break: no re-bonding
    first_failure.rebond = False
    sim.bond([[0, 1]], first_failure)
    sim.fix([1])
    dt = sim.dt
    chunk_time = every * dt
    rows: list[tuple] = []

    def record(s):
        b, p = s.bonds, s.particles
        rows.append((s.step, s.step * dlam, b.dn[0], b.dt[0], b.theta[0], b.fn[0], b.ft[0],
                     b.moment[0] + 0.0, b.kappa[0], p.x[0, 0], p.x[0, 1], p.theta[0], 1.0))

    def aim(s):  # velocity and spin that land particle 1 on the pose of the next record
        x, y, phi = g.pose(*((s.step + every) * dlam * d))
        p = s.particles
        s.prescribe([0], velocity=((x - p.x[0, 0]) / chunk_time, (y - p.x[0, 1]) / chunk_time),
                    omega=(phi - p.theta[0]) / chunk_time)

    def callback(s):
        if not s.bonds.intact[0]:
            raise _StopPathError
        record(s)
        if s.step >= n_total:
            raise _StopPathError
        aim(s)

    sim.compute_forces()
    record(sim)
    aim(sim)
    try:
        sim.run(n_total, callback=callback, every=every)
    except _StopPathError:
        pass
    failed = not bool(sim.bonds.intact[0])
    failure, mode = dict(_NAN_FAILURE), "none"
    if failed:
        log = sim.breaks
        step = int(log["step"][0])
        b = sim.bonds  # δ of the failure step are kept in the bond state
        failure = {"step": step, "lam": step * dlam, "fn": float(log["fn"][0]),
                   "ft": float(log["ft"][0]), "M": float(log["moment"][0]) + 0.0,
                   "dn": float(b.dn[0]), "dt": float(b.dt[0]), "theta": float(b.theta[0]),
                   "kappa": float(b.kappa[0]), "kappa_n": float(log["kappa_n"][0]),
                   "kappa_t": float(log["kappa_t"][0]), "kappa_m": float(log["kappa_m"][0])}
        mode = str(log["mode"][0])
        p = sim.particles  # back from the end of the chunk to the failure step (chord)
        back = (sim.step - step) * dt
        rows.append((step, step * dlam, failure["dn"], failure["dt"], failure["theta"],
                     failure["fn"], failure["ft"], failure["M"], failure["kappa"],
                     p.x[0, 0] - back * p.v[0, 0], p.x[0, 1] - back * p.v[0, 1],
                     p.theta[0] - back * p.omega[0], 0.0))
    curves = {k: np.array(col) for k, col in zip(CURVE_FIELDS, zip(*rows, strict=True),
                                                  strict=True)}
    curves["step"] = curves["step"].astype(np.int64)
    curves["intact"] = curves["intact"].astype(bool)
    # the measured displacements against the prescribed λ d (in force units, normalised)
    lam = curves["lam"]
    meas = np.stack([curves["dn"], curves["dt"], curves["theta"]])
    err = g.force_of(meas - lam * d[:, None])
    ok = lam > 0
    dev = normalised_load(g.scales, *err)[ok] / lam[ok] if ok.any() else np.zeros(1)
    fm = np.array([failure["fn"], failure["ft"], failure["M"]])
    s_m = float(ray_failure(crit, *fm)) if failed else math.nan
    if math.isfinite(s_m):
        predicted = {"fn": s_m * fm[0], "ft": s_m * fm[1], "M": s_m * fm[2],
                     "rel_error": 1.0 / s_m - 1.0}
    else:  # intact, or a damaged bond that broke carrying (almost) nothing
        predicted = {"fn": math.nan, "ft": math.nan, "M": math.nan, "rel_error": math.nan}
    fp = lam_star * f if math.isfinite(lam_star) else np.full(3, math.nan)
    path_err = (float(normalised_load(g.scales, *(fm - fp)) / normalised_load(g.scales, *fp))
                if failed and math.isfinite(lam_star) else math.nan)
    path_predicted = {"lam": lam_star, "fn": fp[0], "ft": fp[1], "M": fp[2],
                      "rel_error": path_err}
    load = np.where(curves["intact"], normalised_load(g.scales, curves["fn"], curves["ft"],
                                                       curves["M"]), -1.0)
    top = int(np.argmax(load))
    reached = float(load[top])
    largest = {k: float(curves[k][top]) for k in ("fn", "ft", "M")}
    if failed:
        stop = "failure"
    return PathResult(
        name=path.name, direction=d, force_direction=f, failed=failed, mode=mode,
        failure=failure, predicted=predicted, path_predicted=path_predicted, curves=curves,
        path_deviation=float(np.max(dev)), reached=reached, largest=largest, stop=stop,
        steps=int(sim.step), dlam=dlam, rates=d * dlam / dt), dt


# ---------------------------------------------------------------------- figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path_png) -> None:
    write_png(path_png, fig, dpi=110, bbox_inches="tight")


def _surface_points(criterion, scales, e0, e1, e2):
    """Points s (e0, e1, e2) of κ = 0 for unit vectors (e0, e1, e2) of the normalised force
    space, in physical units (f_n, f_t, M)."""
    Fn, Fc, Ft, Mr = scales
    fn = e0 * np.where(e0 >= 0, Fn, Fc)
    ft, m = e1 * Ft, e2 * Mr
    s = ray_failure(criterion, fn, ft, m)
    with np.errstate(invalid="ignore"):  # inf x 0 off the axes of an open surface
        return s, s * fn, s * ft, s * m


def section(criterion: Criterion, scales, plane: str, s_max: float, n: int = 721):
    """The section of κ = 0 in ``plane`` ("fn-ft" at M = 0, "fn-M" at f_t = 0, "ft-M" at
    f_n = 0) as two arrays of physical coordinates, NaN where the surface lies beyond the
    normalised load ``s_max`` (open surfaces)."""
    a = np.linspace(0.0, 2.0 * np.pi, n)
    c, s_ = np.cos(a), np.sin(a)
    z = np.zeros_like(a)
    e = {"fn-ft": (c, s_, z), "fn-M": (c, z, s_), "ft-M": (z, c, s_)}[plane]
    s, fn, ft, m = _surface_points(criterion, scales, *e)
    out = {"fn": fn, "ft": ft, "M": m}
    x, y = (out[k].copy() for k in plane.split("-"))
    far = ~(s <= s_max)
    x[far] = np.nan
    y[far] = np.nan
    return x, y


_PLANES = (("fn-ft", 2, "M = 0"), ("fn-M", 1, "f_t = 0"), ("ft-M", 0, "f_n = 0"))
_LABEL = {"fn": "f_n [N] (tension > 0)", "ft": "f_t [N]", "M": "M [N m]"}


def plot_envelope(result: EnvelopeResult, criterion: Criterion | None = None,
                  path_png="envelope.png") -> None:
    """Measured failure points over the analytic surface κ = 0 (the picture of Fig. 5): the
    sections (f_n, f_t) at M = 0, (f_n, M) at f_t = 0, (f_t, M) at f_n = 0, and a 3D panel
    (wireframe of the surface, all points). Paths that did not fail are drawn as open
    triangles at the largest load they carried."""
    plt = _plt()
    crit = criterion or result.criterion
    sc = result.scales
    pts = [p for p in result.paths]
    loads = [p.reached for p in pts] + [normalised_load(sc, p.failure["fn"], p.failure["ft"],
                                                        p.failure["M"]) for p in pts if p.failed]
    s_max = 1.15 * max([1.5, *[float(v) for v in loads if math.isfinite(v)]])
    fig = plt.figure(figsize=(12, 10))
    for k, (plane, zero, title) in enumerate(_PLANES):
        ax = fig.add_subplot(2, 2, k + 1)
        x, y = section(crit, sc, plane, s_max)
        if np.isfinite(x).any():
            ax.plot(x, y, "k-", lw=1.2, label="κ = 0")
        else:
            ax.text(0.5, 0.5, "no failure in this plane", transform=ax.transAxes,
                    ha="center", color="0.4")
        kx, ky = plane.split("-")
        for p in pts:
            if p.force_direction[zero] != 0.0:
                continue
            if p.failed:
                ax.plot(p.failure[kx], p.failure[ky], "o", color=MODE_COLORS.get(p.mode, "k"),
                        ms=6)
            else:
                ax.plot(p.largest[kx], p.largest[ky], "^", mfc="none", color="0.4", ms=7)
        ax.axhline(0, color="0.8", lw=0.5, zorder=0)
        ax.axvline(0, color="0.8", lw=0.5, zorder=0)
        ax.set_xlabel(_LABEL[kx])
        ax.set_ylabel(_LABEL[ky])
        ax.set_title(f"section {title}")
    ax = fig.add_subplot(2, 2, 4, projection="3d")
    # the surface up to the failure points only (an open surface would dwarf them)
    s_max = 1.15 * max([1.5, *[float(v) for v in loads[len(pts):] if math.isfinite(v)]])
    el = np.linspace(0.0, np.pi, 181)
    for az in np.radians(np.arange(0, 360, 20)):
        s, fn, ft, m = _surface_points(crit, sc, np.cos(el), np.sin(el) * np.cos(az),
                                       np.sin(el) * np.sin(az))
        far = ~(s <= s_max)
        ax.plot(np.where(far, np.nan, fn), np.where(far, np.nan, ft), np.where(far, np.nan, m),
                color="0.6", lw=0.5)
    az = np.linspace(0.0, 2 * np.pi, 181)
    for e in np.radians(np.arange(15, 180, 15)):
        s, fn, ft, m = _surface_points(crit, sc, np.full_like(az, np.cos(e)),
                                       np.sin(e) * np.cos(az), np.sin(e) * np.sin(az))
        far = ~(s <= s_max)
        ax.plot(np.where(far, np.nan, fn), np.where(far, np.nan, ft), np.where(far, np.nan, m),
                color="0.6", lw=0.5)
    for mode in MODE_COLORS:
        sel = [p for p in pts if p.failed and p.mode == mode]
        if sel:
            ax.scatter([p.failure["fn"] for p in sel], [p.failure["ft"] for p in sel],
                       [p.failure["M"] for p in sel], color=MODE_COLORS[mode], s=25,
                       depthshade=False, label=mode)
    ax.scatter([0.0], [0.0], [0.0], marker="+", color="k", s=40)  # the unloaded bond
    ax.set_xlabel("f_n [N]")
    ax.set_ylabel("f_t [N]")
    ax.set_zlabel("M [N m]")
    ax.set_title("κ = 0 and the measured failure points")
    if any(p.failed for p in pts):
        ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(f"bonded pair: {crit!r}, {sum(p.failed for p in pts)}/{len(pts)} paths "
                 f"failed (open triangles: no failure up to the load shown)", fontsize=10)
    _save(fig, path_png)


def plot_curves(result: EnvelopeResult, path_png="curves.png") -> None:
    """Force-displacement curves of every path: f_n(δn), f_t(δt), M(θ), and κ against the
    normalised load λ (failure points marked x)."""
    plt = _plt()
    fig, axs = plt.subplots(2, 2, figsize=(12, 9))
    panels = (("dn", "fn", "δn [m]", "f_n [N] (tension > 0)"), ("dt", "ft", "δt [m]", "f_t [N]"),
              ("theta", "M", "θ [rad]", "M [N m]"), ("lam", "kappa", "λ (load / strengths)",
                                                     "κ"))
    cmap = plt.get_cmap("tab20")
    for k, (ax, (kx, ky, lx, ly)) in enumerate(zip(axs.flat, panels, strict=True)):
        for n, p in enumerate(result.paths):
            if k < 3 and p.direction[k] == 0.0:
                continue  # the path does not load this DOF
            c = p.curves
            ax.plot(c[kx], c[ky], "-", color=cmap(n % 20), lw=1.0, label=p.name)
            if p.failed:
                ax.plot(c[kx][-1], c[ky][-1], "x", color=cmap(n % 20), ms=7)
        ax.set_xlabel(lx)
        ax.set_ylabel(ly)
        ax.axhline(0, color="0.8", lw=0.5, zorder=0)
    axs[1, 1].axhline(0, color="k", lw=0.8, ls="--")
    kmin = min(float(np.min(p.curves["kappa"])) for p in result.paths)
    axs[1, 1].set_ylim(max(kmin, -3.0) - 0.1, 0.3)
    axs[1, 1].legend(fontsize=7, ncol=2, loc="lower right")
    fig.suptitle(f"bonded pair: force-displacement curves, {result.criterion!r}", fontsize=10)
    _save(fig, path_png)


# ---------------------------------------------------------------------- outputs
def _csv_bytes(rows: list[dict]) -> bytes:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(float(v)) if isinstance(v, float | np.floating) else v)
                    for k, v in r.items()})
    return buf.getvalue().encode()


def write_envelope(out_dir, model: BondModel, *, meta: dict | None = None, **kwargs) -> dict:
    """Run ``envelope(model, **kwargs)`` and write into ``out_dir``: envelope.csv (one row per
    path: direction, failure point, κ terms, mode, analytic predictions and relative errors),
    curves.csv (every record of every path), envelope.png, curves.png and envelope.json (the
    returned summary, plus the entries of ``meta``). All files are written atomically."""
    out = _FsPath(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = envelope(model, **kwargs)
    atomic_write(out / "envelope.csv", _csv_bytes(res.table()))
    rows = []
    for p in res.paths:
        c = p.curves
        for k in range(c["step"].shape[0]):
            row = {"path": p.name}
            for name in CURVE_FIELDS:
                v = c[name][k]
                row[name] = int(v) if name in ("step", "intact") else float(v)
            rows.append(row)
    atomic_write(out / "curves.csv", _csv_bytes(rows))
    plot_envelope(res, res.criterion, out / "envelope.png")
    plot_curves(res, out / "curves.png")
    summary = res.summary()
    summary["files"] = ["envelope.csv", "curves.csv", "envelope.png", "curves.png",
                        "envelope.json"]
    summary["out_dir"] = str(out)
    summary.update(json_safe(meta or {}))
    atomic_write(out / "envelope.json", json.dumps(summary, indent=2, allow_nan=False).encode())
    return summary


# ---------------------------------------------------------------------- command line
DEFAULT_STRENGTHS = {"fn_c": 2.0, "ft_c": 1.0, "m_c": 4e-4, "fc_c": math.inf}
_STRENGTHS_OF = {"tension": ("fn_c",), "paraboloid": ("fn_c", "ft_c", "m_c"),
                 "thresholds": ("fn_c", "fc_c", "ft_c", "m_c"),
                 "elliptic": ("fn_c", "fc_c", "ft_c", "m_c")}


def make_model(criterion: str = "paraboloid", fn_c: float | None = None,
               fc_c: float | None = None, ft_c: float | None = None, m_c: float | None = None,
               kn: float | None = None, kt: float | None = None, kr: float | None = None,
               damping_ratio: float = 0.0, radius: float = 1e-3) -> BondModel:
    """A brittle linear-elastic BondModel from plain arguments; criterion among "tension",
    "thresholds", "elliptic", "paraboloid". Strengths left None take DEFAULT_STRENGTHS
    (f_n^c = 2 N, f_t^c = 1 N, M^c = 4e-4 N m, f_c^c = inf); a strength the criterion does not
    have (f_c^c of the paraboloid, anything but f_n^c of tension) is refused. Stiffnesses
    left None follow from f_n^c and ``radius`` R [m] so that the bond fails in tension at
    δn = 1e-3 R (small strains): k_n = 1000 f_n^c / R, k_t = k_n / 2, k_r = k_n R² / 3 (a
    binder bridge of the disks' width)."""
    if criterion not in CRITERIA:
        raise BondemInputError(f"criterion={criterion!r}: allowed {sorted(CRITERIA)}")
    given = {k: v for k, v in (("fn_c", fn_c), ("fc_c", fc_c), ("ft_c", ft_c), ("m_c", m_c))
             if v is not None}
    extra = sorted(set(given) - set(_STRENGTHS_OF[criterion]))
    if extra:
        raise BondemInputError(f"criterion={criterion!r} has no strength {extra} (its "
                               f"strengths: {', '.join(_STRENGTHS_OF[criterion])})")
    st = DEFAULT_STRENGTHS | given
    radius = positive("radius", radius)
    kn = 1e3 * st["fn_c"] / radius if kn is None else kn
    kt = 0.5 * kn if kt is None else kt
    kr = kn * radius**2 / 3.0 if kr is None else kr
    if criterion == "tension":
        crit = TensionOnly(st["fn_c"])
    elif criterion == "paraboloid":
        crit = Paraboloid(st["fn_c"], st["ft_c"], st["m_c"])
    else:
        crit = CRITERIA[criterion](st["fn_c"], st["fc_c"], st["ft_c"], st["m_c"])
    return BondModel(law=LinearElastic(kn=kn, kt=kt, kr=kr, damping_ratio=damping_ratio),
                     criterion=crit)


def run_envelope(criterion: str = "paraboloid", fn_c: float | None = None,
                 fc_c: float | None = None, ft_c: float | None = None,
                 m_c: float | None = None, kn: float | None = None, kt: float | None = None,
                 kr: float | None = None, damping_ratio: float = 0.0, radius: float = 1e-3,
                 radius2: float | None = None, density: float = 2500.0, steps: int = 1000,
                 max_load: float = 10.0, out="results/envelope",
                 meta: dict | None = None) -> dict:
    """``bondem envelope`` with plain arguments: build the model (``make_model``, strict about
    strengths), run the default paths on a pair of radii (radius, radius2 or radius) and
    write the outputs into ``out``; returns the summary (as envelope.json)."""
    model = make_model(criterion, fn_c, fc_c, ft_c, m_c, kn, kt, kr, damping_ratio, radius)
    r2 = radius if radius2 is None else radius2
    return write_envelope(out, model, radius=(radius, r2), density=density, steps=steps,
                          max_load=max_load, meta=meta)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``bondem envelope`` (to add to a subcommand's parser); the parsed
    namespace goes to ``cli_envelope``."""
    a = parser.add_argument
    a("--criterion", choices=sorted(CRITERIA), default="paraboloid")
    a("--fn-c", type=float, default=None, help="tensile strength [N] (default 2)")
    a("--fc-c", type=float, default=None,
      help="compressive strength [N] (thresholds, elliptic; default inf)")
    a("--ft-c", type=float, default=None, help="shear strength [N] (default 1)")
    a("--m-c", type=float, default=None, help="moment strength [N m] (default 4e-4)")
    a("--kn", type=float, default=None, help="normal stiffness [N/m] (default 1000 fn_c/R)")
    a("--kt", type=float, default=None, help="tangential stiffness [N/m] (default kn/2)")
    a("--kr", type=float, default=None,
      help="rotational stiffness [N m/rad] (default kn R^2/3)")
    a("--damping-ratio", type=float, default=0.0, help="bond dashpots ζ")
    a("--radius", type=float, default=1e-3, help="radius R of particle 1 [m]")
    a("--radius2", type=float, default=None, help="radius of particle 2 [m] (default: R)")
    a("--density", type=float, default=2500.0, help="[kg/m^3]")
    a("--steps", type=int, default=1000,
      help="steps to the failure load of each path (resolution 1/steps)")
    a("--max-load", type=float, default=10.0,
      help="paths that do not fail stop at this load / reference strengths")
    a("--out", type=_FsPath, default=_FsPath("results/envelope"))


_RUN_KEYS = ("criterion", "fn_c", "fc_c", "ft_c", "m_c", "kn", "kt", "kr", "damping_ratio",
             "radius", "radius2", "density", "steps", "max_load", "out")


def cli_envelope(args: argparse.Namespace | None = None, /, verbose: bool = True,
                 **options) -> dict:
    """``bondem envelope``: ``args`` parsed from ``add_arguments`` and/or keyword ``options``
    of ``run_envelope`` (keywords win). Unlike ``run_envelope`` it ignores the strengths the
    chosen criterion does not have (a parser's defaults may give all four), and lists them
    under "ignored_options" of the summary. Prints one line per path unless ``verbose`` is
    False; returns the summary (as envelope.json)."""
    opts = {k: v for k, v in vars(args).items() if k in _RUN_KEYS} if args is not None else {}
    unknown = sorted(set(options) - set(_RUN_KEYS))
    if unknown:
        raise TypeError(f"cli_envelope: unknown option(s) {unknown}; allowed: {_RUN_KEYS}")
    opts.update(options)
    crit = opts.get("criterion", "paraboloid")
    if crit not in CRITERIA:
        raise BondemInputError(f"criterion={crit!r}: allowed {sorted(CRITERIA)}")
    ignored = sorted(k for k in ("fn_c", "fc_c", "ft_c", "m_c")
                     if opts.get(k) is not None and k not in _STRENGTHS_OF[crit])
    for k in ignored:
        opts[k] = None
    s = run_envelope(**opts, meta={"ignored_options": ignored})
    if verbose:
        for p in s["paths"]:
            err = p["rel_error"]
            tail = f"  (rel. error {err:.2e})" if err is not None else ""
            print(f"{p['name']:>14}: {p['status']}{tail}")
        if ignored:
            print(f"ignored (not strengths of the {crit} criterion): {', '.join(ignored)}")
        print(f"results written to {s['out_dir']}/ ({', '.join(s['files'])})")
    return s


def main(argv: list[str] | None = None) -> int:
    """``python -m bondem.scenarios.bonded_pair [options]``."""
    ap = argparse.ArgumentParser(prog="bondem envelope",
                                 description="bonded-pair failure envelope (seed Fig. 5)")
    add_arguments(ap)
    try:
        cli_envelope(ap.parse_args(argv))
    except BondemInputError as e:
        print(f"bondem envelope: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
