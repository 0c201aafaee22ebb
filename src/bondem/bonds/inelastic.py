"""Beyond brittle failure: damage η and plasticity with hardening (compiled updates).

Forces are written in a "positive" convention: N = k_n δn (tension positive), T = k_t δt,
W = k_r θ (the moment on particle 1 is -W); the criteria only use |T|, |W| or their squares.

**Damage** (Delenne et al. 2008; as YADE's CPM, a pure function of a monotone memory): the
undamaged forces F0 = K δ give the load factor s (``criteria.load_factor``, s = 1 at onset);
s_max = max over the history. Linear softening: along a radial path the force measure falls
linearly from the onset to zero at s = s_f, i.e. (1 - η) s_max = (s_f - s_max) / (s_f - 1):
η = s_f (s_max - 1) / (s_max (s_f - 1)). Exponential: (1 - η) s_max = exp(-(s_max - 1) /
(s_f - 1)), the bond breaks at η = ETA_BREAK. Carried forces are (1 - η) F0, except the
normal force in compression (crack closure: compression is not damaged). Dissipation rate
E0 η̇, with E0 = ½ (k_n δn⁺² + k_t δt² + k_r θ²). s_f -> 1 is the brittle bond.

**Plasticity**: the criterion, with every threshold scaled by q = 1 + h p, is the yield
surface; beyond it the bond flows along ∂κ/∂F (associated flow) by a return mapping on the
plastic multiplier; plastic displacements (δn^p, δt^p, θ^p) are kept; p accumulates
Σ |Δu^p_k| / u_c,k with u_c,k = threshold_k / k_k (onset displacement); the bond breaks at
p >= p_u. p_u -> 0 is the brittle bond; h = 0 is perfect plasticity.

**3D** (issue 33): the same laws on the four loads (N, |T|, |M_b|, M_t) (``*4`` kernels);
the vectors T and M_b are scaled radially by the caller (associated flow on the
magnitudes). LINEAR_SUM has a return mapping (its gradient is piecewise constant: each
magnitude falls by λ k_i / c_i, clamped at 0, the closest point in the energy norm); BEAM
(two surfaces, corners) has none: ``BondModel`` refuses ``Beam`` with ``Plasticity``.
"""

from __future__ import annotations

import math

from numba import njit

from ..kernel_cache import keyed
from .criteria import (
    ELLIPTIC,
    LINEAR_SUM,
    PARABOLOID,
    TENSION,
    THRESHOLDS,
    inverse_strength,
    kappa_terms,
    kappa_terms4,
    load_factor,
    load_factor4,
)

BRITTLE = 0
DAMAGE_LINEAR = 1
DAMAGE_EXPONENTIAL = 2
PLASTIC = 3
ETA_BREAK = 0.999  # exponential softening never reaches η = 1


@keyed
@njit(cache=True)
def damage_from_memory(kind, s_max, s_f):
    """η(s_max) for linear or exponential softening (s_max <= 1: undamaged)."""
    if s_max <= 1.0:
        return 0.0
    if s_f <= 1.0:
        return 1.0
    if kind == DAMAGE_LINEAR:
        return min(1.0, s_f * (s_max - 1.0) / (s_max * (s_f - 1.0)))
    eta = 1.0 - math.exp(-(s_max - 1.0) / (s_f - 1.0)) / s_max
    return 1.0 if eta >= ETA_BREAK else eta


@keyed
@njit(cache=True)
def _scaled(kind, N, T, W, lam, kn, kt, kr, fn, fc, ft, mc):
    """Forces after a plastic multiplier ``lam`` along ∂κ/∂F (separable criteria)."""
    if kind == PARABOLOID:
        Nn = N - lam * kn / fn if fn < math.inf else N
    else:  # elliptic: quadratic in N with the tension or compression axis
        c = fn if N >= 0.0 else fc
        Nn = N / (1.0 + 2.0 * lam * kn / (c * c)) if c < math.inf else N
    Tn = T / (1.0 + 2.0 * lam * kt / (ft * ft)) if ft < math.inf else T
    Wn = W / (1.0 + 2.0 * lam * kr / (mc * mc)) if mc < math.inf else W
    return Nn, Tn, Wn


@keyed
@njit(cache=True)
def plastic_return(kind, N, T, W, kn, kt, kr, fn, fc, ft, mc):
    """Return mapping of the trial forces onto the (scaled) yield surface.

    Returns the admissible forces (N, T, W); the plastic displacement increments follow as
    (trial - admissible) / stiffness.
    """
    if kind == TENSION:
        return min(N, fn), T, W
    if kind == THRESHOLDS:
        return max(-fc, min(N, fn)), max(-ft, min(T, ft)), max(-mc, min(W, mc))
    # elliptic / paraboloid: κ(λ) decreases monotonically; bracket then bisect
    lo, hi = 0.0, 1e-12
    for _ in range(200):
        Nn, Tn, Wn = _scaled(kind, N, T, W, hi, kn, kt, kr, fn, fc, ft, mc)
        if kappa_terms(kind, Nn, Tn, Wn, fn, fc, ft, mc)[0] <= 0.0:
            break
        lo, hi = hi, 2.0 * hi
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        Nn, Tn, Wn = _scaled(kind, N, T, W, mid, kn, kt, kr, fn, fc, ft, mc)
        if kappa_terms(kind, Nn, Tn, Wn, fn, fc, ft, mc)[0] > 0.0:
            lo = mid
        else:
            hi = mid
    return _scaled(kind, N, T, W, hi, kn, kt, kr, fn, fc, ft, mc)


@keyed
@njit(cache=True)
def damage_load_factor(kind, N, T, W, fn, fc, ft, mc):
    _, tn, tt, tm = kappa_terms(kind, N, T, W, fn, fc, ft, mc)
    return load_factor(kind, tn, tt, tm)


@keyed
@njit(cache=True)
def damage_load_factor4(kind, N, T, Mb, Mt, fn, fc, ft, mb, mt, tanphi):
    """Load factor s (``criteria.load_factor4``) of the undamaged 3D loads N [N] (tension
    positive), |T| [N], |M_b| [N m], M_t [N m] (signed), from the strengths (inf: never
    reached; BEAM: its strength forces and tanφ, ``Beam.strengths3``)."""
    _, tn, tt, tb, tw = kappa_terms4(kind, N, T, Mb, Mt, fn, fc, ft, mb, mt, tanphi)
    return load_factor4(kind, N, tn, tt, tb, tw, inverse_strength(ft), tanphi)


@keyed
@njit(cache=True)
def _scaled4(kind, N, T, Mb, Mt, lam, kn, kt, kb, ktw, fn, fc, ft, mb, mt):
    """3D loads after a plastic multiplier ``lam`` along ∂κ/∂F (separable criteria)."""
    if kind == LINEAR_SUM:  # piecewise-constant gradient: each magnitude falls, clamped at 0
        Nn = max(N - lam * kn / fn, 0.0) if (N > 0.0 and fn < math.inf) else N
        Tn = max(T - lam * kt / ft, 0.0) if ft < math.inf else T
        Bn = max(Mb - lam * kb / mb, 0.0) if mb < math.inf else Mb
        Wn = math.copysign(max(abs(Mt) - lam * ktw / mt, 0.0), Mt) if mt < math.inf else Mt
        return Nn, Tn, Bn, Wn
    if kind == PARABOLOID:
        Nn = N - lam * kn / fn if fn < math.inf else N
    else:  # elliptic: quadratic in N with the tension or compression axis
        c = fn if N >= 0.0 else fc
        Nn = N / (1.0 + 2.0 * lam * kn / (c * c)) if c < math.inf else N
    Tn = T / (1.0 + 2.0 * lam * kt / (ft * ft)) if ft < math.inf else T
    Bn = Mb / (1.0 + 2.0 * lam * kb / (mb * mb)) if mb < math.inf else Mb
    Wn = Mt / (1.0 + 2.0 * lam * ktw / (mt * mt)) if mt < math.inf else Mt
    return Nn, Tn, Bn, Wn


@keyed
@njit(cache=True)
def plastic_return4(kind, N, T, Mb, Mt, kn, kt, kb, ktw, fn, fc, ft, mb, mt):
    """Return mapping of the trial 3D loads onto the (scaled) yield surface.

    N [N] tension-positive and M_t [N m] signed; T = |T| [N] and Mb = |M_b| [N m]
    magnitudes (the caller scales the vectors radially by the returned magnitudes over the
    trial ones). Returns the admissible (N, T, Mb, Mt) (T, Mb >= 0); the plastic increments
    follow as (trial - admissible) / stiffness. TENSION and THRESHOLDS clamp; ELLIPTIC,
    PARABOLOID and LINEAR_SUM bisect on the multiplier (κ(λ) falls monotonically), ending
    at κ <= 0 within the round-off of λ. BEAM is not supported (``BondModel`` refuses it):
    the trial loads come back unchanged.
    """
    if kind == TENSION:
        return min(N, fn), T, Mb, Mt
    if kind == THRESHOLDS:
        return (max(-fc, min(N, fn)), min(T, ft), min(Mb, mb), max(-mt, min(Mt, mt)))
    if kind != PARABOLOID and kind != LINEAR_SUM and kind != ELLIPTIC:
        return N, T, Mb, Mt
    if kappa_terms4(kind, N, T, Mb, Mt, fn, fc, ft, mb, mt, 0.0)[0] <= 0.0:
        return N, T, Mb, Mt
    lo, hi = 0.0, 1e-12
    for _ in range(200):
        Nn, Tn, Bn, Wn = _scaled4(kind, N, T, Mb, Mt, hi, kn, kt, kb, ktw, fn, fc, ft, mb, mt)
        if kappa_terms4(kind, Nn, Tn, Bn, Wn, fn, fc, ft, mb, mt, 0.0)[0] <= 0.0:
            break
        lo, hi = hi, 2.0 * hi
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        Nn, Tn, Bn, Wn = _scaled4(kind, N, T, Mb, Mt, mid, kn, kt, kb, ktw, fn, fc, ft, mb,
                                  mt)
        if kappa_terms4(kind, Nn, Tn, Bn, Wn, fn, fc, ft, mb, mt, 0.0)[0] > 0.0:
            lo = mid
        else:
            hi = mid
    return _scaled4(kind, N, T, Mb, Mt, hi, kn, kt, kb, ktw, fn, fc, ft, mb, mt)
