"""The analytic side of the bonded-pair envelope (``bonded_pair``): the failure function κ and
its ray failure factor for each criterion, the reference strengths that normalise loads, and
the loading paths with the pair's geometry (the pose that realises a bond displacement). The
set-up and the conventions are explained in ``driver``'s module doc."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...bonds import BondModel, Elliptic, Paraboloid, TensionOnly, Thresholds
from ...bonds.criteria import ELLIPTIC, PARABOLOID, TENSION, THRESHOLDS, Criterion
from ...validation import BondemInputError, positive

CRITERIA = {"tension": TensionOnly, "thresholds": Thresholds, "elliptic": Elliptic,
            "paraboloid": Paraboloid}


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
    """(F_n, F_c, F_t, M_ref): the strengths that normalise forces (see the doc of
    ``driver``)."""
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
        """(x, y, φ) of particle 1 realising (δn, δt, θ) exactly (``driver``'s doc)."""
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

