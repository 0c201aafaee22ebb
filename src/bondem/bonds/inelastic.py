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
"""

from __future__ import annotations

import math

from numba import njit

from ..kernel_cache import keyed
from .criteria import PARABOLOID, TENSION, THRESHOLDS, kappa_terms, load_factor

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
