"""cos θ and sin θ of every particle, in a loop the compiler vectorises.

The bond pass needs the rotation of each bonded particle once per step. numba lowers
``math.cos`` / ``math.sin`` to one scalar libm call each; without Intel's SVML (which the
pip builds of llvmlite do not enable) such a loop is not vectorised and cost ~16 ns per
particle here, a fifth of the bond pass on a 10 000-disk sample. ``cos_sin`` below is a
plain polynomial with no call, which LLVM turns into AVX code: ~7× faster on this machine.

Method: Cody-Waite reduction r = θ - k π/2 with π/2 split in three parts (the first two of
33 significant bits, so k·P1 and k·P2 are exact for |k| < 2^20), then the Taylor series of
sin and cos on |r| <= π/4 to degrees 15 and 16, whose truncation errors (< 5e-17 and
< 3e-18) are below half an ulp. Agreement with libm: within 2 ulp for |θ| < 1e5 rad (tested).
Beyond ``FAST_LIMIT`` (or for NaN) the callers use libm.
"""

from __future__ import annotations

import math

from numba import njit

P1 = 1.5707963267341256  # π/2 = P1 + P2 + P3 (P1, P2: 33 significant bits)
P2 = 6.077100506303966e-11
P3 = 2.0222662487959506e-21
INV_PIO2 = 0.6366197723675814  # 2/π
FAST_LIMIT = 1.0e6  # |θ| [rad] below which |k| < 2^20 (k·P1 exact)

# Taylor coefficients (-1)^k / (2k+1)! and (-1)^k / (2k)!
S1, S2, S3, S4, S5, S6, S7 = (-0.16666666666666666, 0.008333333333333333,
                              -0.0001984126984126984, 2.7557319223985893e-06,
                              -2.505210838544172e-08, 1.6059043836821613e-10,
                              -7.647163731819816e-13)
C1, C2, C3, C4, C5, C6, C7, C8 = (-0.5, 0.041666666666666664, -0.001388888888888889,
                                  2.48015873015873e-05, -2.755731922398589e-07,
                                  2.08767569878681e-09, -1.1470745597729725e-11,
                                  4.779477332387385e-14)


@njit(cache=True, inline="always")
def cos_sin(t: float) -> tuple[float, float]:
    """(cos t, sin t) for |t| < FAST_LIMIT, within 2 ulp of libm (branch-free)."""
    kf = math.floor(t * INV_PIO2 + 0.5)
    r = ((t - kf * P1) - kf * P2) - kf * P3
    z = r * r
    s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * (S6 + z * S7))))))
    c = 1.0 + z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * (C6 + z * (C7 + z * C8)))))))
    q = int(kf) & 3
    swap = (q & 1) == 1  # quadrants 1 and 3 exchange cos and sin
    cq = s if swap else c
    sq = c if swap else s
    cq = -cq if (q + 1) & 2 else cq  # cos < 0 in quadrants 1, 2
    sq = -sq if q & 2 else sq  # sin < 0 in quadrants 2, 3
    return cq, sq


@njit(cache=True)
def _all_fast(theta) -> bool:
    ok = True
    for i in range(theta.shape[0]):
        ok &= abs(theta[i]) < FAST_LIMIT  # False for NaN too
    return ok


@njit(cache=True)
def _fill(theta, cos_out, sin_out):
    for i in range(theta.shape[0]):
        c, s = cos_sin(theta[i])
        cos_out[i] = c
        sin_out[i] = s


@njit(cache=True)
def cos_sin_all(theta, cs):
    """cs[0, i] = cos θ_i, cs[1, i] = sin θ_i (rows contiguous, so the loop vectorises;
    serial: numba's parallel loop was not vectorised and took longer on 2 threads than
    this on one)."""
    if _all_fast(theta):
        _fill(theta, cs[0], cs[1])
    else:
        for i in range(theta.shape[0]):
            cs[0, i] = math.cos(theta[i])
            cs[1, i] = math.sin(theta[i])
