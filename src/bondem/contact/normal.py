"""Normal elastic role: the repulsive part f_n^e of eq. 1 of the seed.

Laws are selected by an integer code inside one compiled kernel (a branch that the CPU
predicts perfectly, and one compile for every model instead of one per combination).

* ``LINEAR``: f_e = k_n (-δn)                        (eq. 3), coefficient ``kn`` [N/m]
* ``HERTZ``:  f_e = 4/3 E* sqrt(R*) (-δn)^{3/2}      (eq. 2), coefficient ``4/3 E*`` [Pa]
* ``LUDING``: the elasto-plastic adhesive law of eq. 10 (``luding_force``), with history δmax

Overlaps are passed as ``ov = -δn > 0``.
"""

from __future__ import annotations

import math

from numba import njit

LINEAR = 0
HERTZ = 1
LUDING = 2


@njit(cache=True, inline="always")
def elastic_normal(law: int, k: float, ov: float, r_eff: float) -> tuple[float, float]:
    """Return (f_e [N], s) where s = sqrt(R* ov) [m] for Hertz (contact radius a), 1 for linear.

    For Hertz ``k`` is 4/3 E*, so f_e = k * a * ov = 4/3 E* sqrt(R*) ov^{3/2}.
    """
    if law == HERTZ:
        a = math.sqrt(r_eff * ov)
        return k * a * ov, a
    return k * ov, 1.0


@njit(cache=True, inline="always")
def elastic_normal_energy(law: int, k: float, ov: float, r_eff: float) -> float:
    """Elastic energy stored by the normal spring [J]: ∫ f_e d(ov)."""
    if law == HERTZ:
        # ∫ 4/3 E* sqrt(R*) x^{3/2} dx = 8/15 E* sqrt(R*) ov^{5/2} = 2/5 f_e ov
        return 0.4 * k * math.sqrt(r_eff * ov) * ov * ov
    return 0.5 * k * ov * ov


@njit(cache=True, inline="always")
def luding_k2(k1, k2max, phi_f, r_eff, dmax):
    """Unloading stiffness: constant k2 (phi_f = 0, the seed's form) or Luding's (2008)
    k2(δmax) = k1 + (k̂2 - k1) δmax / δ*, capped at k̂2, δ* = k̂2/(k̂2 - k1) φ_f 2R*."""
    if phi_f <= 0.0 or k2max <= k1:
        return k2max
    dstar = k2max / (k2max - k1) * phi_f * 2.0 * r_eff
    if dmax >= dstar:
        return k2max
    return k1 + (k2max - k1) * dmax / dstar


@njit(cache=True, inline="always")
def luding_potential(k1, k2, kc, dmax, ov):
    """Energy [J] stored at overlap ``ov`` on the reversible branch of memory ``dmax``: the
    work the contact gives back if it is unloaded from there to separation."""
    d0 = (1.0 - k1 / k2) * dmax
    dmin = (k2 - k1) * dmax / (k2 + kc)
    if ov <= dmin:
        return -0.5 * kc * ov * ov
    return -0.5 * kc * dmin * dmin + 0.5 * k2 * ((ov - d0) ** 2 - (dmin - d0) ** 2)


@njit(cache=True, inline="always")
def luding_force(k1, k2max, kc, phi_f, r_eff, ov, dmax, dsep):
    """Luding's hysteretic force f [N] (repulsive positive) at overlap ov = -δn, eq. 10:

        k1 ov                 if k2 (ov - δ0) >= k1 ov             (loading: δmax = ov)
        k2 (ov - δ0)          if k1 ov > k2 (ov - δ0) > -kc ov      (un/reloading)
        -kc ov                if k2 (ov - δ0) <= -kc ov             (adhesive branch)

    with δ0 = (1 - k1/k2) δmax. On the adhesive branch δmax is lowered so that the k2 branch
    passes through the current point (Luding 2008). ``dsep`` is this step's separation
    increment (vn dt) used for the plastic dissipation f dδ - dU. Returns (f, δmax, dissipated).
    """
    k2 = luding_k2(k1, k2max, phi_f, r_eff, dmax)
    u_old = luding_potential(k1, k2, kc, dmax, ov + dsep)
    d0 = (1.0 - k1 / k2) * dmax
    fk2 = k2 * (ov - d0)
    if fk2 >= k1 * ov:
        dmax = ov
        k2 = luding_k2(k1, k2max, phi_f, r_eff, dmax)
        f = k1 * ov
    elif fk2 > -kc * ov:
        f = fk2
    else:
        f = -kc * ov
        dmax = ov * (k2 + kc) / (k2 - k1) if k2 > k1 else ov
    u_new = luding_potential(k1, k2, kc, dmax, ov)
    # work done on the contact this step (ov grows by -dsep) minus the change of stored energy
    e_pl = -f * dsep - (u_new - u_old)
    return f, dmax, e_pl
