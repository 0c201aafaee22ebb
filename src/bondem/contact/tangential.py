"""Tangential role: Coulomb friction with an incremental tangential spring.

The history is the tangential force f_t itself (a scalar along t = n rotated by +90°), which in
2D rotates with the contact frame by construction and does not change sign when the two
particles of the pair are swapped (both n and t flip). Each step

    f_t* = f_t - k_t v_t dt,   f_t = f_t* if |f_t*| <= μ f_n else sign(f_t*) μ f_n,

and the slip dissipates ½ |f_t_old + f_t| |f_t* - f_t| / k_t: the work of the step's
tangential displacement, with the trapezoid of the old and new forces (as velocity Verlet
books the kinetic energy), less the spring's change of energy. (The end-of-step force μ f_n
alone is first order in dt: +3.5 % on a settling pile at dt = 0.2 t_crit.) For Hertz,
k_t = 8 G* a (Mindlin, no slip), a = sqrt(R* ov).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def coulomb_spring(ft_old: float, kt: float, vt: float, dt: float, limit: float
                   ) -> tuple[float, float]:
    """Return (f_t [N], energy dissipated by slip this step [J]); ``limit`` = μ f_n >= 0."""
    ft = ft_old - kt * vt * dt
    if ft > limit:
        slip = (ft - limit) / kt if kt > 0.0 else 0.0
        return limit, 0.5 * (ft_old + limit) * slip
    if ft < -limit:
        slip = (-limit - ft) / kt if kt > 0.0 else 0.0
        return -limit, 0.5 * (limit - ft_old) * slip
    return ft, 0.0
