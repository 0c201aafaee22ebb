"""Viscous role: the dashpot f_n^d of eq. 1 of the seed.

f_d = -c vn, with vn the normal relative velocity (> 0 separating) and

* linear:  c = A sqrt(m* k_n) + B   (A = 2ζ for a damping ratio ζ, B a constant coefficient)
* Hertz:   c = A sqrt(m* k_H) (-δn)^{1/4},  k_H = 4/3 E* sqrt(R*)

The Hertz form makes the restitution coefficient independent of the impact velocity (the
non-dimensional collision has no free parameter but A); ``restitution.py`` maps a target e to
A for both laws, including the clipping of the total normal force at zero.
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
    return a_coef * math.sqrt(m_eff * k) + b_coef
