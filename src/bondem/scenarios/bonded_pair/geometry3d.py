"""The analytic side of the 3D bonded-pair envelope (``driver3d``): the bond-local frame, the
kinematic inversion (the pose of particle 1 that realises target bond measures), the
reference strengths, the analytic failure load λ* of a path, the default paths and the 3D
models and options of ``bondem envelope --dimension 3``. The set-up and the conventions are
explained in ``driver3d``'s module doc."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np

from ...bonds import (
    Beam,
    BondModel,
    Elliptic,
    LinearElastic,
    LinearSum,
    Paraboloid,
    TensionOnly,
    Thresholds,
)
from ...bonds.criteria import inverse_strength, kappa_terms4, load_factor4
from ...validation import BondemInputError, positive

CRITERIA3 = {"tension": TensionOnly, "thresholds": Thresholds, "elliptic": Elliptic,
             "paraboloid": Paraboloid, "linear_sum": LinearSum, "beam": Beam}
N0 = np.array([1.0, 0.0, 0.0])  # the reference normal n0 = -u0 (from particle 2 to 1)
E0 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # the reference e1, e2: (n0, e1, e2) = xyz
COMPONENTS = ("dn", "dt1", "dt2", "phib1", "phib2", "phit")  # a path's coordinates
GEOMETRIC_CAP3 = (0.25, 0.25, 0.5)  # |δn|, |δt| in radii (the smaller), |φ| in rad
_TOL, _MAX_IT = 1e-15, 200  # the fixed point on the direction w (``Pair3.pose``)


# ---------------------------------------------------------------------- the frame
def frame(n) -> tuple[np.ndarray, np.ndarray]:
    """The bond-local (e1, e2) [-] ⟂ the normal n = -u: the reference (e_y, e_z) carried by
    the smallest rotation that takes n0 = e_x to n (about n0 × n). Continuous, and defined
    everywhere but at n = -n0 (a bond turned over: never reached under the caps)."""
    n = np.asarray(n, float)
    c = float(n @ N0)
    if 1.0 + c < 1e-12:
        raise BondemInputError("frame: the bond normal is opposite to its reference")
    k = np.cross(N0, n)
    out = []
    for e in E0:
        ke = np.cross(k, e)
        out.append(e + ke + np.cross(k, ke) / (1.0 + c))
    return out[0], out[1]


def _rotation(phi) -> np.ndarray:
    """exp([φ]×) (Rodrigues) [-]."""
    th = math.sqrt(float(phi @ phi))
    K = np.array([[0.0, -phi[2], phi[1]], [phi[2], 0.0, -phi[0]], [-phi[1], phi[0], 0.0]])
    if th < 1e-8:  # sin θ/θ and (1 - cos θ)/θ² by their series (error < θ⁴/120 ~ 1e-34)
        return np.eye(3) + (1.0 - th * th / 6.0) * K + (0.5 - th * th / 24.0) * K @ K
    return np.eye(3) + math.sin(th) / th * K + (1.0 - math.cos(th)) / th**2 * K @ K


def _quaternion(phi) -> np.ndarray:
    """(w, x, y, z) of exp(φ) [-]."""
    th = math.sqrt(float(phi @ phi))
    k = 0.5 - th * th / 48.0 if th < 1e-8 else math.sin(0.5 * th) / th
    return np.array([math.cos(0.5 * th), k * phi[0], k * phi[1], k * phi[2]])


def components(n, dn, dt, phi) -> np.ndarray:
    """(δn, δt1, δt2, φb1, φb2, φt) of world-frame measures at the normal n = -u [m, rad]
    (φ_t = φ·u, as ``sim.bonds`` reports it)."""
    e1, e2 = frame(n)
    u = -np.asarray(n, float)
    return np.array([dn, dt @ e1, dt @ e2, phi @ e1, phi @ e2, phi @ u])


# ---------------------------------------------------------------------- the pair
@dataclass
class Pair3:
    """Two spheres bonded at exact contact (or across ``gap``): particle 2 (radius r2) at
    the origin, identity orientation, fixed; particle 1 (radius r1) at d0 n0 at bonding,
    identity orientation; the stiffnesses (k_n, k_t, k_b, k_tw) and strengths of the bond."""

    r1: float
    r2: float
    gap: float
    k: tuple[float, float, float, float]
    strengths: tuple[float, float, float, float, float, float]  # fn, fc, ft, mb, mt, tanφ
    kind: int
    scales: tuple[float, float, float, float, float]  # Fn, Fc, Ft, Mb, Mt (normalisation)

    d0 = property(lambda self: self.r1 + self.r2 + self.gap)
    l1 = property(lambda self: self.r1 + 0.5 * self.gap)
    l2 = property(lambda self: self.r2 + 0.5 * self.gap)

    def loads(self, c) -> np.ndarray:
        """(N, T1, T2, Mb1, Mb2, Mt) [N, N m] of the measures c (``COMPONENTS``)."""
        kn, kt, kb, ktw = self.k
        return np.asarray(c, float) * np.array([kn, kt, kt, kb, kb, ktw]) + 0.0  # no -0

    def pose(self, c, w=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x1 [m], q1, w) realising the measures c = (δn, δt1, δt2, φb1, φb2, φt).

        q1 = exp(φ), φ = φb1 e1 + φb2 e2 + φt u; x1 = (d0 + δn) w, u = -w, with w the fixed
        point of w = (v - δt)/|v - δt|, v = l2 n0 + l1 exp([φ]×) n0 (I2 - I1 + ρ w), δt =
        δt1 e1 + δt2 e2, e1, e2 and φ evaluated at w (the module doc of ``driver3d``).
        ``w``: the starting guess (the previous step's)."""
        dn, t1, t2, b1, b2, tw = (float(v) for v in c)
        w = N0.copy() if w is None else np.asarray(w, float)
        diff = math.inf
        for _ in range(_MAX_IT):
            e1, e2 = frame(w)
            phi = b1 * e1 + b2 * e2 - tw * w
            z = self.l2 * N0 + self.l1 * (_rotation(phi) @ N0) - (t1 * e1 + t2 * e2)
            w_new = z / math.sqrt(float(z @ z))
            diff = float(np.max(np.abs(w_new - w)))
            w = w_new
            if diff <= _TOL:
                break
        if not diff <= 1e3 * _TOL:
            raise BondemInputError(f"pose: no pose realises {tuple(c)} (the fixed point on "
                                   f"the bond direction stalls at {diff:.3g})")
        e1, e2 = frame(w)
        phi = b1 * e1 + b2 * e2 - tw * w
        return (self.d0 + dn) * w, _quaternion(phi), w

    def lam_star(self, f) -> float:
        """The analytic failure factor λ* of the ray λ f (f = (N, T1, T2, Mb1, Mb2, Mt)
        [N, N m]): the terms of κ at f (``criteria.kappa_terms4``, the criterion's formula
        on N, |T|, |M_b|, M_t), and the ray's closed form (``criteria.load_factor4``:
        s with f / s on κ = 0); inf when no multiple of f fails."""
        fn, fc, ft, mb, mt, tanphi = self.strengths
        N, T, Mb, Mt = f[0], math.hypot(f[1], f[2]), math.hypot(f[3], f[4]), f[5]
        _, tn, tt, tb, tw = kappa_terms4(self.kind, N, T, Mb, Mt, fn, fc, ft, mb, mt, tanphi)
        s = load_factor4(self.kind, N, tn, tt, tb, tw, inverse_strength(ft), tanphi)
        return 1.0 / s if s > 0.0 else math.inf

    def kappa(self, f) -> float:
        """κ at the loads f (``lam_star``'s order) (``criteria.kappa_terms4``)."""
        fn, fc, ft, mb, mt, tanphi = self.strengths
        return float(kappa_terms4(self.kind, f[0], math.hypot(f[1], f[2]),
                                  math.hypot(f[3], f[4]), f[5], fn, fc, ft, mb, mt,
                                  tanphi)[0])

    def normalised(self, f) -> np.ndarray:
        """|f| in units of the reference strengths (compression by F_c) [-]; f (6, ...)."""
        Fn, Fc, Ft, Mb, Mt = self.scales
        f = np.asarray(f, float)
        s = np.array([Fn, Ft, Ft, Mb, Mb, Mt]).reshape((6,) + (1,) * (f.ndim - 1))
        g = f / s
        g[0] = f[0] / np.where(f[0] >= 0, Fn, Fc)
        return np.sqrt(np.sum(g * g, axis=0))


def reference_strengths3(strengths, lever: float) -> tuple[float, ...]:
    """(F_n, F_c, F_t, M_b, M_t): the finite strengths that normalise loads; an infinite one
    replaced by a finite one (F_n: then F_t, F_c; a moment by the other moment, or by a force
    times the lever min(l1, l2))."""
    fn, fc, ft, mb, mt, _ = (float(v) for v in strengths)
    finite = [v for v in (fn, ft, fc) if math.isfinite(v)]
    m_any = mb if math.isfinite(mb) else mt if math.isfinite(mt) else math.inf
    f_any = finite[0] if finite else m_any / lever if math.isfinite(m_any) else 1.0
    m_any = m_any if math.isfinite(m_any) else f_any * lever
    Fn = fn if math.isfinite(fn) else f_any
    return (Fn, fc if math.isfinite(fc) else Fn, ft if math.isfinite(ft) else f_any,
            mb if math.isfinite(mb) else m_any, mt if math.isfinite(mt) else m_any)


def pair3(model: BondModel, radius, gap: float = 0.0) -> Pair3:
    """The ``Pair3`` of ``model`` between radii ``radius`` (R1, R2 or one) [m]."""
    if not isinstance(model, BondModel):
        raise BondemInputError(f"model={model!r}: expected bondem.bonds.BondModel")
    r = np.broadcast_to(np.asarray(radius, float), (2,))
    r1, r2 = positive("radius[0]", r[0]), positive("radius[1]", r[1])
    gap = positive("gap", gap, allow_zero=True)
    a1, a2 = np.array([r1]), np.array([r2])
    k = tuple(float(v[0]) for v in model.law.stiffness3(a1, a2))
    st = tuple(float(v[0]) for v in model.criterion.strengths3(a1, a2))
    sc = reference_strengths3(st, min(r1, r2) + 0.5 * gap)
    return Pair3(r1, r2, gap, k, st, int(model.criterion.kind), sc)


# ---------------------------------------------------------------------- paths
@dataclass
class Path3:
    """A 3D loading path: ``direction`` (δn [m], δt1, δt2 [m], φb1, φb2, φt [rad]) of the
    bond measures in the bond-local frame, λ d (any scale: renormalised to a unit load)."""

    name: str
    direction: tuple[float, float, float, float, float, float]


def _unit_loads():
    """Default directions in the normalised loads (N, T1, T2, Mb1, Mb2, Mt)."""
    c, s = math.cos(math.radians(60)), math.sin(math.radians(60))
    h = math.sqrt(0.5)
    yield "tension", (1, 0, 0, 0, 0, 0)
    yield "compression", (-1, 0, 0, 0, 0, 0)
    yield "shear-1", (0, 1, 0, 0, 0, 0)
    yield "shear-2", (0, 0, 1, 0, 0, 0)
    yield "bending-1", (0, 0, 0, 1, 0, 0)
    yield "bending-2", (0, 0, 0, 0, 1, 0)
    yield "twist+", (0, 0, 0, 0, 0, 1)
    yield "twist-", (0, 0, 0, 0, 0, -1)
    for a, (cn, sn) in (("60", (c, s)), ("120", (-c, s))):
        yield f"N-T@{a}", (cn, sn * h, -sn * h, 0, 0, 0)
        yield f"N-Mb@{a}", (cn, 0, 0, sn * h, sn * h, 0)
        yield f"N-Mt@{a}", (cn, 0, 0, 0, 0, sn)
    yield "T-Mb@45", (0, h, 0, 0, h, 0)  # the 2D coupling: shear along e1, bending about e2
    yield "T-Mb-par@45", (0, h, 0, h, 0, 0)
    yield "T-Mt@45", (0, 0, h, 0, 0, -h)
    yield "Mb-Mt@45", (0, 0, 0, 0.5, -0.5, h)
    r6 = 1.0 / math.sqrt(6.0)
    yield "all+", (r6, r6, r6, r6, r6, r6)
    yield "all-", (-r6, r6, -r6, -r6, r6, -r6)


def default_paths3(model: BondModel, radius=(1e-3, 1e-3), gap: float = 0.0) -> list[Path3]:
    """The default set: the pure modes (tension, compression, shear along e1 and e2,
    bending about e1 and e2, twist both ways), proportional paths at 60° and 120° from
    tension in the (N, |T|), (N, |M_b|) and (N, M_t) planes, pairs of shear, bending and
    twist at 45°, and two paths in all four loads (unit vectors of the normalised loads,
    turned into measures with the stiffnesses). Paths loading a DOF of zero stiffness are
    left out."""
    g = pair3(model, radius, gap)
    Fn, Fc, Ft, Mb, Mt = g.scales
    k = np.array(g.k)[[0, 1, 1, 2, 2, 3]]
    out = []
    for name, e in _unit_loads():
        e = np.array(e, float)
        if np.any((e != 0) & (k == 0)):
            continue
        f = e * np.array([Fn if e[0] >= 0 else Fc, Ft, Ft, Mb, Mb, Mt])
        out.append(Path3(name, tuple(float(v) for v in np.where(e != 0, f / np.where(
            k > 0, k, 1.0), 0.0))))
    return out


def as_paths3(paths) -> list[Path3]:
    """``Path3`` objects from Path3, dicts (name, direction), (name, direction) pairs or bare
    6-vectors."""
    out = []
    for k, p in enumerate(paths):
        if isinstance(p, Path3):
            out.append(p)
        elif isinstance(p, dict):
            out.append(Path3(str(p.get("name", f"path{k}")), tuple(p["direction"])))
        elif len(p) == 2 and isinstance(p[0], str):
            out.append(Path3(p[0], tuple(p[1])))
        else:
            out.append(Path3(f"path{k}", tuple(p)))
        d = np.asarray(out[-1].direction, float)
        if d.shape != (6,) or not np.isfinite(d).all():
            raise BondemInputError(f"paths[{k}]: direction {out[-1].direction!r}: expected 6 "
                                   "finite numbers (dn, dt1, dt2 [m], phib1, phib2, phit "
                                   "[rad])")
    if not out:
        raise BondemInputError("paths: empty")
    return out


# ---------------------------------------------------------------------- models, options
DEFAULTS3 = {"fn_c": 2.0, "fc_c": math.inf, "ft_c": 1.0, "m_c": 4e-4, "mt_c": 4e-4,
             "friction_angle": 30.0, "moment_factor": 1.0, "radius_ratio": 1.0}
STRENGTHS3 = {"tension": ("fn_c",), "paraboloid": ("fn_c", "ft_c", "m_c", "mt_c"),
              "thresholds": ("fn_c", "fc_c", "ft_c", "m_c", "mt_c"),
              "elliptic": ("fn_c", "fc_c", "ft_c", "m_c", "mt_c"),
              "linear_sum": ("fn_c", "ft_c", "m_c", "mt_c"),
              "beam": ("sigma_c", "cohesion", "friction_angle", "moment_factor",
                       "radius_ratio")}
ALL_STRENGTHS3 = ("fn_c", "fc_c", "ft_c", "m_c", "mt_c", "sigma_c", "cohesion",
                  "friction_angle", "moment_factor", "radius_ratio")
OPTIONS3 = ("mt_c", "ktw", "sigma_c", "cohesion", "friction_angle", "moment_factor",
            "radius_ratio")  # the options only the 3D envelope has


def make_model3(criterion: str = "paraboloid", kn: float | None = None,
                kt: float | None = None, kr: float | None = None, ktw: float | None = None,
                radius: float = 1e-3, **strengths) -> BondModel:
    """A brittle linear-elastic 3D BondModel from plain arguments; ``criterion`` among
    ``CRITERIA3``; ``strengths`` its own (``STRENGTHS3``; fn_c, fc_c, ft_c [N], m_c
    (bending), mt_c (twist) [N m]; beam: sigma_c, cohesion [Pa], friction_angle [deg],
    moment_factor, radius_ratio [-]), a strength it lacks refused. Defaults: DEFAULTS3 (the
    2D defaults, and M_t^c = M^c); beam: σ_c and c such that A σ_c = 2 N and A c = 1 N at
    r_b = radius_ratio ``radius``. Stiffnesses as 2D's ``make_model``: k_n = 1000 F/R (F the
    tensile strength force), k_t = k_n/2, k_b = k_n R²/3, k_tw = k_b."""
    if criterion not in CRITERIA3:
        raise BondemInputError(f"criterion={criterion!r}: allowed {sorted(CRITERIA3)}")
    given = {k: v for k, v in strengths.items() if v is not None}
    extra = sorted(set(given) - set(STRENGTHS3[criterion]))
    if extra:
        raise BondemInputError(f"criterion={criterion!r} has no strength {extra} (its "
                               f"strengths: {', '.join(STRENGTHS3[criterion])})")
    st = DEFAULTS3 | given
    radius = positive("radius", radius)
    if criterion == "beam":
        area = math.pi * (st["radius_ratio"] * radius) ** 2
        crit = Beam(st.get("sigma_c", DEFAULTS3["fn_c"] / area),
                    st.get("cohesion", DEFAULTS3["ft_c"] / area), st["friction_angle"],
                    moment_factor=st["moment_factor"], radius_ratio=st["radius_ratio"])
        f_ten = float(crit.strengths3(radius, radius)[0])
    else:
        f_ten = st["fn_c"]
        if criterion == "tension":
            crit = TensionOnly(st["fn_c"])
        elif criterion == "paraboloid":
            crit = Paraboloid(st["fn_c"], st["ft_c"], st["m_c"], mt_c=st["mt_c"])
        elif criterion == "linear_sum":
            crit = LinearSum(st["fn_c"], st["ft_c"], st["m_c"], st["mt_c"])
        else:
            crit = CRITERIA3[criterion](st["fn_c"], st["fc_c"], st["ft_c"], st["m_c"],
                                        st["mt_c"])
    kn = 1e3 * f_ten / radius if kn is None else kn
    kt = 0.5 * kn if kt is None else kt
    kr = kn * radius**2 / 3.0 if kr is None else kr
    return BondModel(law=LinearElastic(kn=kn, kt=kt, kr=kr, ktw=ktw), criterion=crit)


def add_arguments3(parser: argparse.ArgumentParser) -> None:
    """The options of ``bondem envelope`` that only ``--dimension 3`` reads."""
    a = parser.add_argument
    a("--dimension", type=int, choices=(2, 3), default=2,
      help="2: disks (the seed's envelope), 3: spheres (bending and twist)")
    a("--mt-c", type=float, default=None, help="3D: twist strength [N m] (default 4e-4; "
      "linear_sum: tau_t)")
    a("--ktw", type=float, default=None, help="3D: twisting stiffness [N m/rad] (default kr)")
    a("--sigma-c", type=float, default=None, help="3D beam: tensile strength [Pa] "
      "(default 2 N over the bridge's area)")
    a("--cohesion", type=float, default=None, help="3D beam: cohesion [Pa] (default 1 N "
      "over the bridge's area)")
    a("--friction-angle", type=float, default=None, help="3D beam: [deg] (default 30)")
    a("--moment-factor", type=float, default=None, help="3D beam: beta [-] (default 1)")
    a("--radius-ratio", type=float, default=None,
      help="3D beam: bridge radius / min radius [-] (default 1)")
