"""The composed contact kernel: normal + viscous + cohesive slot, tangential, rolling roles.

Coefficient rows ``c = coef[mat_i, mat_j]`` are produced once by the host-side models in
``model.py``; the column indices are below. One kernel serves particle pairs and walls.
"""

from __future__ import annotations

from numba import njit

from .damping import damping_coefficient
from .normal import elastic_normal
from .rolling import rolling_spring
from .tangential import coulomb_spring

# columns of a coefficient row
C_KN = 0  # linear: k_n [N/m]; Hertz: 4/3 E* [Pa]
C_KT = 1  # linear: k_t [N/m]; Hertz: 8 G* [Pa] (k_t = 8 G* a)
C_MU = 2  # Coulomb friction coefficient [-]
C_DA = 3  # dashpot factor A [-] (see damping.py)
C_DB = 4  # constant dashpot coefficient B [N s/m] (linear only)
C_KR = 5  # rolling stiffness [N m/rad]
C_MUR = 6  # rolling friction coefficient [-] (limit μ_r R* f_n)
NCOEF = 7

# history columns of a contact
H_FT = 0  # tangential force [N]
H_MR = 1  # rolling moment [N m]
H_BOND = 2  # 1 while an intact bond joins the pair: the bond, not this law, acts on it
NHIST = 3
HIST_FLIP = (1.0, -1.0, 1.0)  # sign change of each column under i <-> j


@njit(cache=True, inline="always")
def contact_force(law, c, ov, vn, vt, wrel, m_eff, r_eff, ft_old, mr_old, dt):
    """Forces of a non-bonded contact with overlap ``ov`` = -δn > 0 [m].

    ``c`` is the pair's coefficient row (columns C_*); ``r_eff`` = R* [m] (only read by
    Hertz and by rolling resistance).

    vn: normal relative velocity [m/s] (> 0 separating); vt: tangential relative velocity of
    the contact point [m/s]; wrel: ω_i - ω_j [rad/s]. ``dt`` = 0 evaluates without advancing
    the springs (a probe). Returns (f_n, f_t, M_r, dissipated by dashpot, by slip, by rolling)
    with f_n >= 0 repulsive: f_n = f_e + f_d + f_c (eq. 1), clipped at 0 because a non-cohesive
    contact never attracts (f_c = 0 here).
    """
    fe, s = elastic_normal(law, c[C_KN], ov, r_eff)
    cd = damping_coefficient(law, c[C_DA], c[C_DB], c[C_KN], s, m_eff)
    fd = -cd * vn
    fc = 0.0
    fn = fe + fd + fc
    if fn < 0.0:
        fn = 0.0
    e_damp = -(fn - fe) * vn * dt
    ft, e_slip = coulomb_spring(ft_old, c[C_KT] * s, vt, dt, c[C_MU] * fn)
    if c[C_KR] > 0.0:
        mr, e_roll = rolling_spring(mr_old, c[C_KR], wrel, dt, c[C_MUR] * r_eff * fn)
    else:
        mr, e_roll = 0.0, 0.0
    return fn, ft, mr, e_damp, e_slip, e_roll
