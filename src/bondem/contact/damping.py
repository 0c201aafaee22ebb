"""Viscous role: the dashpot f_n^d of eq. 1 of the seed.

f_d = -c vn, with vn the normal relative velocity (> 0 separating) and

* linear:  c = A sqrt(m* k_n) + B   (A = 2ζ for a damping ratio ζ, B a constant coefficient)
* Hertz:   c = A sqrt(m* k_H) (-δn)^{1/4},  k_H = 4/3 E* sqrt(R*)

The Hertz form makes the restitution coefficient independent of the impact velocity (the
non-dimensional collision has no free parameter but A); ``restitution.py`` maps a target e to
A for both laws, including the clipping of the total normal force at zero. It is Tsuji's
(1992) dashpot c = 2ζ sqrt(m* df_e/d(-δn)), a damping ratio ζ on the tangent stiffness
df_e/d(-δn) = 2E* sqrt(R* (-δn)) = 3/2 k_H (-δn)^{1/2}: A = sqrt(6) ζ, what
``Hertz(damping_ratio=ζ)`` sets. No dashpot acts on the tangential spring (either law).
"""

from __future__ import annotations

import math

from numba import njit

from .normal import HERTZ


@njit(cache=True, inline="always")
def damping_coefficient(law: int, a_coef: float, b_coef: float, k: float, s: float,
                        m_eff: float) -> float:
    """Dashpot coefficient c [N s/m]; ``s`` is the second output of ``elastic_normal``."""
    if law == HERTZ:
        # sqrt(m* k_H) ov^{1/4} = sqrt(m* (4/3 E*) sqrt(R* ov))
        return a_coef * math.sqrt(m_eff * k * s)
    if a_coef == 0.0:  # a constant dashpot: no square root a contact (0 sqrt(.) + b is b)
        return b_coef
    return a_coef * math.sqrt(m_eff * k) + b_coef
