"""Failure criteria κ(f_n, f_t, M) = 0 of eq. 8 of the seed; κ < 0 is intact.

N is the **tension-positive** normal load, as ``sim.bonds.fn`` and ``sim.breaks['fn']`` report
it (one convention everywhere), so compression lowers κ.
Each criterion returns κ and its three terms (normal, shear, moment), whose dominant one
names the failure mode, and a *load factor* s: the factor by which the forces must be divided
to lie on the surface (s = 1 on it, s < 1 inside), which drives damage.

The 3D bond (issue 33) reads the same criteria on four loads (``kappa_terms4_inv`` and the
other ``*4`` kernels): N, the magnitudes |T| and |M_b| of the shear force and the bending
moment, and the signed twist M_t; the twist term enters as the moment term does, and two
criteria of the peers are 3D only (``LINEAR_SUM``, ``BEAM``). With M_t = 0 the ``*4``
kernels give the 2D kernels' values bitwise for the 2D codes; the 2D bond kernel calls the
three-term kernels only.

Adding a criterion: one code below, one branch in ``kappa_terms_inv`` and ``load_factor``
(``kappa_terms4_inv`` and ``load_factor4`` in 3D), one host class; the
bond kernel and its tests use it unchanged.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernel_cache import keyed
from ..validation import BondemInputError, in_range, positive, real

TENSION = 0  # Fig. 4a: tension only
THRESHOLDS = 1  # Fig. 4b: separate thresholds per DOF (compression included)
ELLIPTIC = 2  # Fig. 4c: (N/c)² + (f_t/f_t^c)² + (M/M^c)² - 1, c = tension or compression axis
PARABOLOID = 3  # eq. 9: (f_t/f_t^c)² + (M/M^c)² + N/f_n^c - 1
LINEAR_SUM = 4  # 3D only, LAMMPS bpm/rotational: max(N,0)/F_r + |T|/F_s + |M_b|/τ_b + |M_t|/τ_t - 1
BEAM = 5  # 3D only, PFC parallel bond: max(σ/σ_c, τ/(c - σ tanφ)) - 1

MODE_NONE = 0
MODE_TENSION = 1
MODE_COMPRESSION = 2
MODE_SHEAR = 3
MODE_MOMENT = 4
MODE_MIXED = 5
MODE_BENDING = 6  # 3D: |M_b| dominant
MODE_TWIST = 7  # 3D: |M_t| dominant
MODE_NAMES = ("none", "tension", "compression", "shear", "moment", "mixed")  # 2D codes 0-5
MODE_NAMES_3D = MODE_NAMES + ("bending", "twist")  # every code (2D's and 3D's), by code
MIXED_SHARE = 0.6  # the dominant term must carry this share of κ's positive terms


@keyed
@njit(cache=True, inline="always")
def inverse_strength(c):
    """1 / c [1/N or 1/(N m)]; 0 for an infinite strength (never reached)."""
    return 1.0 / c if c < math.inf else 0.0


@keyed
@njit(cache=True, inline="always")
def kappa_terms_inv(kind, N, ft, m, ifn, ifc, ift, imc):
    """``kappa_terms`` from the inverse strengths (``inverse_strength``): multiplications
    instead of three divisions per bond and step, from the hot head of the bond record
    (``layout.Q_*``)."""
    if kind == TENSION:
        tn = N * ifn
        return tn - 1.0, tn, 0.0, 0.0
    if kind == THRESHOLDS:
        tn = N * ifn if N >= 0.0 else -N * ifc
        tt = abs(ft) * ift
        tm = abs(m) * imc
        return max(tn, tt, tm) - 1.0, tn, tt, tm
    if kind == ELLIPTIC:
        tn = N * ifn if N >= 0.0 else N * ifc
        tt = ft * ift
        tm = m * imc
        return tn * tn + tt * tt + tm * tm - 1.0, tn * tn, tt * tt, tm * tm
    # PARABOLOID
    tn = N * ifn
    tt = ft * ift
    tm = m * imc
    return tn + tt * tt + tm * tm - 1.0, tn, tt * tt, tm * tm


@keyed
@njit(cache=True)
def kappa_terms(kind, N, ft, m, fn_c, fc_c, ft_c, m_c):
    """(κ, normal term, shear term, moment term) for tension-positive N [N]."""
    return kappa_terms_inv(kind, N, ft, m, inverse_strength(fn_c), inverse_strength(fc_c),
                           inverse_strength(ft_c), inverse_strength(m_c))


@keyed
@njit(cache=True)
def load_factor(kind, tn, tt, tm):
    """Load factor s from the terms of ``kappa_terms`` (s = 1 on the surface)."""
    if kind == TENSION:
        return max(tn, 0.0)
    if kind == THRESHOLDS:
        return max(tn, tt, tm)
    if kind == ELLIPTIC:
        return math.sqrt(tn + tt + tm)
    a = tt + tm  # paraboloid: a / s² + tn / s = 1
    disc = tn * tn + 4.0 * a
    s = 0.5 * (tn + math.sqrt(disc))
    return max(s, 0.0)


@keyed
@njit(cache=True)
def failure_mode(N, tn, tt, tm):
    """Dominant positive term of κ: tension/compression (by the sign of N), shear, moment,
    or mixed when none carries MIXED_SHARE of the positive terms."""
    pn = abs(tn)
    total = pn + max(tt, 0.0) + max(tm, 0.0)
    if total <= 0.0:
        return MODE_NONE
    best = max(pn, tt, tm)
    if best < MIXED_SHARE * total:
        return MODE_MIXED
    if best == pn:
        return MODE_TENSION if N >= 0.0 else MODE_COMPRESSION
    if best == tt:
        return MODE_SHEAR
    return MODE_MOMENT


# ---------------------------------------------------------------- 3D: four loads (issue 33)
@keyed
@njit(cache=True, inline="always")
def kappa_terms4_inv(kind, N, T, Mb, Mt, ifn, ifc, ift, imb, imt, tanphi):
    """(κ, tn, tt, tb, tw) of the 3D bond from the inverse strengths (``inverse_strength``).

    N [N] tension-positive; T = |T| [N] and Mb = |M_b| [N m] magnitudes (>= 0); Mt [N m] the
    signed twist (|Mt| is read). The twist term enters as the moment term (bending) does:
    thresholds max(tn, |T|/ft_c, |M_b|/mb_c, |M_t|/mt_c) - 1, elliptic and the 3D paraboloid
    (|T|/ft_c)² + (|M_b|/mb_c)² + (|M_t|/mt_c)² + N/fn_c - 1. ``tanphi`` is read by BEAM only.

    LINEAR_SUM (LAMMPS ``bpm/rotational``, its classic form with the signed radial force
    clamped at 0, not the 2026 average-frame |F_r|): κ = max(N,0)/F_r + |T|/F_s + |M_b|/τ_b +
    |M_t|/τ_t - 1 (ifn, ift, imb, imt = 1/F_r, 1/F_s, 1/τ_b, 1/τ_t; compression never acts).

    BEAM (PFC parallel bond, moment-contribution factor β̄): σ = N/A + β̄|M_b| r_b/I >= σ_c or
    τ = |T|/A + β̄|M_t| r_b/J >= c - σ̄ tanφ with σ̄ = N/A **tension-positive** (compression
    raises the shear strength, tension lowers it). With the strength forces F_σ = A σ_c,
    M_σ = I σ_c/(β̄ r_b), F_τ = A c, M_τ = J c/(β̄ r_b) (ifn, imb, ift, imt their inverses):
    κ = max(N/F_σ + |M_b|/M_σ, (|T|/F_τ + |M_t|/M_τ) / d) - 1, d = 1 - tanφ N/F_τ. Beyond the
    apex of the Mohr-Coulomb line (d <= 0: no shear strength left) the shear part is the
    linear form b - d of the same inequality (b the numerator), finite and >= 0. The terms
    are tn = N/F_σ, tt = |T|/F_τ, tb = |M_b|/M_σ, tw = |M_t|/M_τ.
    """
    aw = abs(Mt)
    if kind == TENSION:
        tn = N * ifn
        return tn - 1.0, tn, 0.0, 0.0, 0.0
    if kind == THRESHOLDS:
        tn = N * ifn if N >= 0.0 else -N * ifc
        tt = T * ift
        tb = Mb * imb
        tw = aw * imt
        return max(tn, tt, tb, tw) - 1.0, tn, tt, tb, tw
    if kind == ELLIPTIC:
        tn = N * ifn if N >= 0.0 else N * ifc
        tt = T * ift
        tb = Mb * imb
        tw = aw * imt
        return (tn * tn + tt * tt + tb * tb + tw * tw - 1.0, tn * tn, tt * tt, tb * tb,
                tw * tw)
    if kind == PARABOLOID:
        tn = N * ifn
        tt = T * ift
        tb = Mb * imb
        tw = aw * imt
        return tn + tt * tt + tb * tb + tw * tw - 1.0, tn, tt * tt, tb * tb, tw * tw
    if kind == LINEAR_SUM:
        tn = max(N, 0.0) * ifn
        tt = T * ift
        tb = Mb * imb
        tw = aw * imt
        return tn + tt + tb + tw - 1.0, tn, tt, tb, tw
    # BEAM
    tn = N * ifn
    tt = T * ift
    tb = Mb * imb
    tw = aw * imt
    d = 1.0 - tanphi * N * ift
    b = tt + tw
    shear = b / d if d > 0.0 else b - d + 1.0
    return max(tn + tb, shear) - 1.0, tn, tt, tb, tw


@keyed
@njit(cache=True)
def kappa_terms4(kind, N, T, Mb, Mt, fn_c, fc_c, ft_c, mb_c, mt_c, tanphi):
    """``kappa_terms4_inv`` from the strengths [N], [N m] (inf: never reached)."""
    return kappa_terms4_inv(kind, N, T, Mb, Mt, inverse_strength(fn_c),
                            inverse_strength(fc_c), inverse_strength(ft_c),
                            inverse_strength(mb_c), inverse_strength(mt_c), tanphi)


@keyed
@njit(cache=True)
def load_factor4(kind, N, tn, tt, tb, tw, ift, tanphi):
    """Load factor s from the terms of ``kappa_terms4``: the loads divided by s lie on the
    surface (s = 1 on it, s < 1 inside, 0 when no positive multiple of the loads reaches
    it). Along a proportional path λ F0 the bond reaches κ = 0 at λ = 1 / s(F0).
    LINEAR_SUM is homogeneous of degree 1 (s = tn + tt + tb + tw); BEAM: with F / s,
    N/(s F_σ) + |M_b|/(s M_σ) = 1 gives s = tn + tb and (tt + tw)/s = 1 - tanφ N/(s F_τ)
    gives s = tt + tw + tanφ N ift, so s = max(the two, 0) (``ift`` = 1/F_τ, read by BEAM)."""
    if kind == TENSION:
        return max(tn, 0.0)
    if kind == THRESHOLDS:
        return max(tn, tt, tb, tw)
    if kind == ELLIPTIC:
        return math.sqrt(tn + tt + tb + tw)
    if kind == PARABOLOID:
        a = tt + tb + tw  # a / s² + tn / s = 1
        disc = tn * tn + 4.0 * a
        s = 0.5 * (tn + math.sqrt(disc))
        return max(s, 0.0)
    if kind == LINEAR_SUM:
        return tn + tt + tb + tw
    return max(tn + tb, tt + tw + tanphi * N * ift, 0.0)


@keyed
@njit(cache=True)
def failure_mode4(N, tn, tt, tb, tw):
    """Dominant positive term of the 3D κ: tension/compression (by the sign of N), shear,
    bending, twist, or mixed when none carries MIXED_SHARE of the positive terms. A negative
    normal term (compression in the paraboloid or BEAM: it lowers κ) is not a cause."""
    pn = max(tn, 0.0)
    pt = max(tt, 0.0)
    pb = max(tb, 0.0)
    pw = max(tw, 0.0)
    total = pn + pt + pb + pw
    if total <= 0.0:
        return MODE_NONE
    best = max(pn, pt, pb, pw)
    if best < MIXED_SHARE * total:
        return MODE_MIXED
    if best == pn:
        return MODE_TENSION if N >= 0.0 else MODE_COMPRESSION
    if best == pt:
        return MODE_SHEAR
    if best == pb:
        return MODE_BENDING
    return MODE_TWIST


class Criterion:
    """Host-side description of a failure criterion: its code and thresholds (SI).

    The same objects serve the 2D and the 3D bond: in 3D ``m_c`` is the bending strength
    (on |M_b|) and ``mt_c`` the twist strength (on |M_t|), which 2D lacks (``usable_in_2d``).

    Parameters
    ----------
    fn_c : float, optional
        Tensile strength [N], > 0 (inf: never reached); default inf.
    fc_c : float, optional
        Compressive strength [N], > 0; default inf.
    ft_c : float, optional
        Shear strength [N], > 0; default inf.
    m_c : float, optional
        Moment (3D: bending) strength [N m], > 0; default inf.
    mt_c : float, optional
        Twist strength [N m], > 0, 3D only; default inf.
    """

    kind: int = -1
    mt_c: float = math.inf  # class default: objects saved before the twist strength existed
    three_d_only: bool = False  # a formula the 2D bond lacks (LinearSum, Beam)

    def __init__(self, fn_c=math.inf, fc_c=math.inf, ft_c=math.inf, m_c=math.inf,
                 mt_c=math.inf):
        self.fn_c = _strength("fn_c", fn_c)
        self.fc_c = _strength("fc_c", fc_c)
        self.ft_c = _strength("ft_c", ft_c)
        self.m_c = _strength("m_c", m_c)
        self.mt_c = _strength("mt_c", mt_c)

    @property
    def usable_in_2d(self) -> bool:
        """False for a 3D-only criterion (``LinearSum``, ``Beam``) or a finite twist strength
        ``mt_c``: the 2D bond has no twist and must refuse them."""
        return not self.three_d_only and self.mt_c == math.inf

    def strengths3(self, r1, r2) -> tuple[np.ndarray, ...]:
        """Per-bond strengths of the 3D bond between radii ``r1``, ``r2`` [m] (arrays):
        (fn [N], fc [N], ft [N], mb [N m], mt [N m], tanphi [-]), the arguments of
        ``kappa_terms4``; constant here (tanphi = 0: read by ``Beam`` only)."""
        one = np.ones(np.broadcast(np.asarray(r1, float), np.asarray(r2, float)).shape)
        return (self.fn_c * one, self.fc_c * one, self.ft_c * one, self.m_c * one,
                self.mt_c * one, 0.0 * one)

    def __repr__(self) -> str:
        twist = f", mt_c={self.mt_c}" if self.mt_c < math.inf else ""
        return (f"{type(self).__name__}(fn_c={self.fn_c}, fc_c={self.fc_c}, "
                f"ft_c={self.ft_c}, m_c={self.m_c}{twist})")


def _strength(name, value):
    """A strength: finite and > 0, or +inf (never reached)."""
    v = real(name, value)
    if not v > 0.0:  # NaN compares false
        raise BondemInputError(f"{name}={value!r}: must be > 0 (inf: never reached)")
    return v


class TensionOnly(Criterion):
    """Fig. 4a: breaks when the tensile force reaches fn_c [N]; never in shear, bending or
    torsion (no twist strength: the formula has none).

    Parameters
    ----------
    fn_c : float
        Tensile strength [N], > 0 (inf: never reached).
    """

    kind = TENSION

    def __init__(self, fn_c: float):
        super().__init__(fn_c=fn_c)


class Thresholds(Criterion):
    """Fig. 4b: independent thresholds: tension fn_c, compression fc_c (binder crushing),
    shear ft_c [N], moment m_c [N m] (3D: bending on |M_b|, and twist mt_c on |M_t|);
    κ = max of the ratios - 1. An omitted threshold is infinite (``Thresholds()`` never
    breaks: say ``Unbreakable()``).

    Parameters
    ----------
    fn_c, fc_c, ft_c : float, optional
        Tensile, compressive and shear strengths [N], > 0; default inf.
    m_c : float, optional
        Moment (3D: bending) strength [N m], > 0; default inf.
    mt_c : float, optional
        Twist strength [N m], > 0, 3D only; default inf.
    """

    kind = THRESHOLDS


class Unbreakable(Criterion):
    """A bond that never breaks: every strength infinite, κ = -1 whatever the loads (the
    THRESHOLDS code with inverse strengths 0, so every term is 0). ``BondModel(criterion=None)``
    means the same. Damage never starts (load factor 0) and plasticity never yields."""

    kind = THRESHOLDS

    def __init__(self):
        super().__init__()

    def __repr__(self) -> str:
        return "Unbreakable()"


class Elliptic(Criterion):
    """Fig. 4c: κ = (N/c)² + (f_t/ft_c)² + (M/m_c)² - 1, c = fn_c in tension, fc_c in
    compression (infinite: compression never contributes); in 3D + (|M_t|/mt_c)², M the
    bending |M_b|.

    Parameters
    ----------
    fn_c, fc_c, ft_c : float, optional
        Tensile, compressive and shear strengths [N], > 0; default inf.
    m_c : float, optional
        Moment (3D: bending) strength [N m], > 0; default inf.
    mt_c : float, optional
        Twist strength [N m], > 0, 3D only; default inf.
    """

    kind = ELLIPTIC


class Paraboloid(Criterion):
    """Eq. 9 of the seed: κ = (f_t/ft_c)² + (M/m_c)² + N/fn_c - 1 (aluminium cylinders glued
    with epoxy); compression strength infinite. In 3D (issue 33):
    κ = (|T|/ft_c)² + (|M_b|/m_c)² + (|M_t|/mt_c)² + N/fn_c - 1 (norms of the vectors).

    Parameters
    ----------
    fn_c : float
        Tensile strength [N], > 0.
    ft_c : float
        Shear strength [N], > 0.
    m_c : float
        Moment (3D: bending) strength [N m], > 0.
    mt_c : float, optional
        Twist strength [N m], > 0, 3D only; default inf (twist never contributes).
    """

    kind = PARABOLOID

    def __init__(self, fn_c: float, ft_c: float, m_c: float, mt_c: float = math.inf):
        super().__init__(fn_c=fn_c, ft_c=ft_c, m_c=m_c, mt_c=mt_c)


class LinearSum(Criterion):
    """3D only: the linear sum of LAMMPS ``bpm/rotational`` (its classic form: the signed
    radial force clamped at 0, so compression never acts; not the 2026 average-frame form
    with |F_r|): κ = max(N,0)/fr_c + |T|/fs_c + |M_b|/tb_c + |M_t|/tt_c - 1.

    Parameters
    ----------
    fr_c : float
        Radial (tensile) strength F_r^c [N], > 0 (inf: never contributes).
    fs_c : float
        Shear strength F_s^c [N], > 0.
    tb_c : float
        Bending strength τ_b^c [N m], > 0.
    tt_c : float
        Twist strength τ_t^c [N m], > 0.
    """

    kind = LINEAR_SUM
    three_d_only = True

    def __init__(self, fr_c: float, fs_c: float, tb_c: float, tt_c: float):
        super().__init__(fn_c=_strength("fr_c", fr_c), ft_c=_strength("fs_c", fs_c),
                         m_c=_strength("tb_c", tb_c), mt_c=_strength("tt_c", tt_c))

    def __repr__(self) -> str:
        return (f"LinearSum(fr_c={self.fn_c}, fs_c={self.ft_c}, tb_c={self.m_c}, "
                f"tt_c={self.mt_c})")


class Beam(Criterion):
    """3D only: PFC's parallel-bond beam with a moment-contribution factor β̄: breaks when
    σ = N/A + β̄|M_b| r_b/I >= σ_c or τ = |T|/A + β̄|M_t| r_b/J >= c - σ̄ tanφ, σ̄ = N/A
    **tension-positive** (compression raises the shear strength: c + |σ̄| tanφ). Circular
    cross-section of radius r_b = radius_ratio min(r1, r2): A = π r_b², I = π r_b⁴/4,
    J = 2I; strengths per bond from ``strengths3`` (``kappa_terms4_inv`` for κ).

    Parameters
    ----------
    tensile_strength : float
        σ_c [Pa], > 0 (inf: never breaks in tension and bending).
    cohesion : float
        c [Pa], > 0 (inf: never breaks in shear and twist).
    friction_angle : float
        φ [deg], in [0, 90).
    moment_factor : float, optional
        β̄ [-], in [0, 1] (0: the moments do not load the bond); default 1.
    radius_ratio : float, optional
        r_b / min(r1, r2) [-], > 0; default 1.
    """

    kind = BEAM
    three_d_only = True

    def __init__(self, tensile_strength: float, cohesion: float, friction_angle: float,
                 moment_factor: float = 1.0, radius_ratio: float = 1.0):
        self.tensile_strength = _strength("tensile_strength", tensile_strength)
        self.cohesion = _strength("cohesion", cohesion)
        phi = real("friction_angle", friction_angle)
        if not 0.0 <= phi < 90.0:
            raise BondemInputError(f"friction_angle={friction_angle!r}: must be in [0, 90) "
                                   "degrees")
        self.friction_angle = phi
        self.moment_factor = in_range("moment_factor", moment_factor, 0.0, 1.0)
        self.radius_ratio = positive("radius_ratio", radius_ratio)
        self.fn_c = self.fc_c = self.ft_c = self.m_c = self.mt_c = math.nan  # per bond

    def strengths3(self, r1, r2) -> tuple[np.ndarray, ...]:
        """(F_σ = A σ_c [N], inf, F_τ = A c [N], M_σ = I σ_c/(β̄ r_b) [N m],
        M_τ = J c/(β̄ r_b) [N m], tanφ [-]) per bond between radii ``r1``, ``r2`` [m]
        (β̄ = 0: the moment strengths are infinite)."""
        rb = self.radius_ratio * np.minimum(np.asarray(r1, float), np.asarray(r2, float))
        area = math.pi * rb**2
        inertia = math.pi * rb**4 / 4.0
        polar = 2.0 * inertia
        sc, c, beta = self.tensile_strength, self.cohesion, self.moment_factor
        with np.errstate(divide="ignore", invalid="ignore"):
            mb = inertia * sc / (beta * rb) if beta > 0.0 else np.full_like(rb, math.inf)
            mt = polar * c / (beta * rb) if beta > 0.0 else np.full_like(rb, math.inf)
        return (area * sc, np.full_like(rb, math.inf), area * c, mb, mt,
                np.full_like(rb, math.tan(math.radians(self.friction_angle))))

    def __repr__(self) -> str:
        return (f"Beam(tensile_strength={self.tensile_strength}, cohesion={self.cohesion}, "
                f"friction_angle={self.friction_angle}, moment_factor={self.moment_factor}, "
                f"radius_ratio={self.radius_ratio})")
