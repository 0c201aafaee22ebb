"""Failure criteria κ(f_n, f_t, M) = 0 of eq. 8 of the seed; κ < 0 is intact.

N is the **tension-positive** normal load, as ``sim.bonds.fn`` and ``sim.breaks['fn']`` report
it (one convention everywhere), so compression lowers κ.
Each criterion returns κ and its three terms (normal, shear, moment), whose dominant one
names the failure mode, and a *load factor* s: the factor by which the forces must be divided
to lie on the surface (s = 1 on it, s < 1 inside), which drives damage.

Adding a criterion: one code below, one branch in ``kappa_terms_inv`` and ``load_factor``, one
host class; the bond kernel and its tests use it unchanged.
"""

from __future__ import annotations

import math

from numba import njit

from ..kernel_cache import keyed
from ..validation import BondemInputError, real

TENSION = 0  # Fig. 4a: tension only
THRESHOLDS = 1  # Fig. 4b: separate thresholds per DOF (compression included)
ELLIPTIC = 2  # Fig. 4c: (N/c)² + (f_t/f_t^c)² + (M/M^c)² - 1, c = tension or compression axis
PARABOLOID = 3  # eq. 9: (f_t/f_t^c)² + (M/M^c)² + N/f_n^c - 1

MODE_NONE = 0
MODE_TENSION = 1
MODE_COMPRESSION = 2
MODE_SHEAR = 3
MODE_MOMENT = 4
MODE_MIXED = 5
MODE_NAMES = ("none", "tension", "compression", "shear", "moment", "mixed")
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


class Criterion:
    """Host-side description of a failure criterion: its code and thresholds (SI).

    Parameters
    ----------
    fn_c : float, optional
        Tensile strength [N], > 0 (inf: never reached); default inf.
    fc_c : float, optional
        Compressive strength [N], > 0; default inf.
    ft_c : float, optional
        Shear strength [N], > 0; default inf.
    m_c : float, optional
        Moment strength [N m], > 0; default inf.
    """

    kind: int = -1

    def __init__(self, fn_c=math.inf, fc_c=math.inf, ft_c=math.inf, m_c=math.inf):
        self.fn_c = _strength("fn_c", fn_c)
        self.fc_c = _strength("fc_c", fc_c)
        self.ft_c = _strength("ft_c", ft_c)
        self.m_c = _strength("m_c", m_c)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(fn_c={self.fn_c}, fc_c={self.fc_c}, "
                f"ft_c={self.ft_c}, m_c={self.m_c})")


def _strength(name, value):
    """A strength: finite and > 0, or +inf (never reached)."""
    v = real(name, value)
    if not v > 0.0:  # NaN compares false
        raise BondemInputError(f"{name}={value!r}: must be > 0 (inf: never reached)")
    return v


class TensionOnly(Criterion):
    """Fig. 4a: breaks when the tensile force reaches fn_c [N]; never in shear or torsion.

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
    shear ft_c [N], moment m_c [N m]; κ = max of the ratios - 1. An omitted threshold is
    infinite (``Thresholds()`` never breaks: say ``Unbreakable()``).

    Parameters
    ----------
    fn_c, fc_c, ft_c : float, optional
        Tensile, compressive and shear strengths [N], > 0; default inf.
    m_c : float, optional
        Moment strength [N m], > 0; default inf.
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
    compression (infinite: compression never contributes).

    Parameters
    ----------
    fn_c, fc_c, ft_c : float, optional
        Tensile, compressive and shear strengths [N], > 0; default inf.
    m_c : float, optional
        Moment strength [N m], > 0; default inf.
    """

    kind = ELLIPTIC


class Paraboloid(Criterion):
    """Eq. 9 of the seed: κ = (f_t/ft_c)² + (M/m_c)² + N/fn_c - 1 (aluminium cylinders glued
    with epoxy); compression strength infinite.

    Parameters
    ----------
    fn_c : float
        Tensile strength [N], > 0.
    ft_c : float
        Shear strength [N], > 0.
    m_c : float
        Moment strength [N m], > 0.
    """

    kind = PARABOLOID

    def __init__(self, fn_c: float, ft_c: float, m_c: float):
        super().__init__(fn_c=fn_c, ft_c=ft_c, m_c=m_c)
