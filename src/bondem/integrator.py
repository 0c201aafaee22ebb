"""Time-step control for the velocity-Verlet integrator (the kernels are in ``engine``).

The stable step of central differences for one contact oscillator of angular frequency ω and
damping ratio ζ is dt_crit = 2 (sqrt(1 + ζ²) - ζ) / ω. bondem takes ω from the stiffest
two-body mode (normal, tangential + rotation, rolling) of the lightest pair of each material;
a dt above that is unstable whatever the packing, so it is refused. Dense packings are stiffer
than one contact (several contacts per particle), hence the default safety factor.
"""

from __future__ import annotations

import numpy as np

DEFAULT_SAFETY = 0.2


def critical_time_step(model, coef: np.ndarray, radius: np.ndarray, mass: np.ndarray,
                       inertia: np.ndarray, material: np.ndarray) -> float:
    """Two-body stable time step [s] of the contact model for these particles."""
    if radius.size == 0:
        return np.inf
    coef_max = coef.max(axis=1)[material]  # stiffest partner material of each particle
    w2, zeta = model.omega2_and_zeta(coef_max, radius, mass, inertia)
    dt = 2.0 * (np.sqrt(1.0 + zeta**2) - zeta) / np.sqrt(w2)
    return float(dt.min())
