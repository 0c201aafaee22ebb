"""Time-step control for the velocity-Verlet integrator (the kernels are in ``engine``).

The stable step of central differences for one contact (or bond) oscillator of angular
frequency ω and damping ratio ζ is dt_crit = 2 (sqrt(1 + ζ²) - ζ) / ω. bondem takes ω from
the stiffest two-body mode (normal, tangential + rotation, rolling; and the bonds' modes) of
the lightest pairs; a dt above that is unstable whatever the packing, so it is refused. Dense
packings are stiffer than one contact (several contacts per particle), hence the default
safety factor.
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
    with np.errstate(over="ignore"):  # absurd inputs overflow to dt = 0, refused by run()
        w2, zeta = model.omega2_and_zeta(coef_max, radius, mass, inertia)
        dt = 2.0 * (np.sqrt(1.0 + zeta**2) - zeta) / np.sqrt(w2)
    return float(dt.min())


def bond_critical_time_step(bonds, radius, mass, inertia) -> float:
    """Two-body stable step [s] of the bonds: normal k_n/m*, shear with the rotations of both
    disks about their centres k_t (1/m1 + 1/m2 + a1²/I1 + a2²/I2), bending k_r (1/I1 + 1/I2);
    a = lever arm to the bond point. Particle arrays in id order (as between runs)."""
    from .bonds import layout as BL

    if len(bonds) == 0:
        return np.inf
    i = bonds.int[:, BL.I_ID1]
    j = bonds.int[:, BL.I_ID2]
    kn, kt, kr = (bonds.par[:, c] for c in (BL.P_KN, BL.P_KT, BL.P_KR))
    a1 = np.hypot(bonds.ref[:, BL.R_B1X], bonds.ref[:, BL.R_B1Y])
    a2 = np.hypot(bonds.ref[:, BL.R_B2X], bonds.ref[:, BL.R_B2Y])
    inv_m = 1.0 / mass[i] + 1.0 / mass[j]
    w2 = np.maximum.reduce([kn * inv_m,
                            kt * (inv_m + a1**2 / inertia[i] + a2**2 / inertia[j]),
                            kr * (1.0 / inertia[i] + 1.0 / inertia[j])])
    # dashpot ratio of the stiffest mode, bounded by the largest of the three
    m_eff = 1.0 / inv_m
    zeta = np.maximum(bonds.par[:, BL.P_CN] / (2 * np.sqrt(kn * m_eff)), 0.0)
    dt = 2.0 * (np.sqrt(1.0 + zeta**2) - zeta) / np.sqrt(w2)
    return float(dt.min())
