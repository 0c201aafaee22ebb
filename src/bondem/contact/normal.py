"""Normal elastic role: the repulsive part f_n^e of eq. 1 of the seed.

Laws are selected by an integer code inside one compiled kernel (a branch that the CPU
predicts perfectly, and one compile for every model instead of one per combination).

* ``LINEAR``: f_e = k_n (-δn)                        (eq. 3), coefficient ``kn`` [N/m]
* ``HERTZ``:  f_e = 4/3 E* sqrt(R*) (-δn)^{3/2}      (eq. 2), coefficient ``4/3 E*`` [Pa]

Overlaps are passed as ``ov = -δn > 0``.
"""

from __future__ import annotations

import math

from numba import njit

LINEAR = 0
HERTZ = 1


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
