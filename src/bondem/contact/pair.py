"""The composed contact kernel: normal + viscous + cohesive slot, tangential, rolling roles.

Coefficient rows ``c = coef[mat_i, mat_j]`` are produced once by the host-side models in
``model.py``; the column indices are below. One kernel serves particle pairs and walls.
"""

from __future__ import annotations

import math

from numba import njit

from .damping import damping_coefficient
from .normal import (
    LUDING,
    elastic_normal,
    elastic_normal_energy,
    luding_force,
    luding_k2,
    luding_potential,
)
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
C_K2 = 7  # Luding: unloading stiffness k2 (its largest value k̂2 with the k2(δmax) option)
C_KC = 8  # Luding: adhesive stiffness k_c [N/m]
C_PHIF = 9  # Luding: plastic flow limit overlap φ_f [-] (0: constant k2)
NCOEF = 10  # the 2D rows (``model.table(mats)``)
# the 3D rows (``model.table(mats, dimension=3)``) add the twisting columns after the 2D ones
C_KTW = 10  # twisting stiffness k_tw [N m/rad]
C_MUTW = 11  # twisting friction coefficient μ_tw [-] (limit μ_tw R* f_n)
NCOEF3 = 12

# history columns of a contact
H_FT = 0  # tangential force [N]
# H_BOND: BONDED while an intact bond joins the pair (the bond, not this law, acts on it);
# otherwise the contact's reference overlap [m]: that of the bond a broken bond was made at
# (R1 + R2 - d0 > 0 for a bond made overlapping), so the contact after failure starts where
# the bond stood, without a force jump (as YADE's unp); 0 for a pair never bonded
H_BOND = 1
BONDED = -1.0


@njit(cache=True, inline="always")
def contact_reach(ri, rj, off):
    """Centre distance [m] below which a non-bonded pair touches: R_i + R_j less ``off``,
    the reference overlap of a broken bond (column H_BOND). The one place of that rule for
    the engine, the energy bookkeeping and the measurements."""
    return (ri + rj) - off
# H_FD: the normal dashpot force f_d [N] the contact applied at the end of the last step
# (f_n - f_e - f_c, the clip at 0 included), so that the step's dissipation is booked with
# the trapezoid of the old and new forces, as velocity Verlet books the kinetic energy
H_FD = 2
NHIST = 3  # the columns every law has
# H_MR only with rolling resistance (and in Luding's layout): a contact list without it is a
# quarter lighter, and the pair loop is bound by memory traffic on large systems
H_MR = 3  # rolling moment [N m]
H_DMAX = 4  # Luding only: largest overlap δmax reached (memory of plastic deformation) [m]
HIST_FLIP = (1.0, 1.0, 1.0, -1.0, 1.0)  # sign change of each column under i <-> j


@njit(cache=True, inline="always")
def normal_force(law, c, ov, vn, m_eff, r_eff, dmax_old, fd_old, dt):
    """The normal part of a non-bonded contact with overlap ``ov`` = -δn > 0 [m], in 2D and
    3D alike: elastic + dashpot (+ Luding's hysteresis and adhesion), the clip at 0, the
    friction limit and the dashpot's dissipation booked with the trapezoid.

    ``c``: the pair's coefficient row (columns C_*); ``vn``: normal relative velocity [m/s]
    (> 0 separating); ``dmax_old``: Luding's δmax (column H_DMAX) [m]; ``fd_old``: the
    dashpot force of the last step (column H_FD) [N]; ``dt`` [s] (0: a probe).
    Returns (f_n [N], s, limit [N], δmax [m], f_d [N], dissipated by the dashpot [J], by
    plastic hysteresis [J]) with f_n repulsive positive, f_n = f_e + f_d + f_c (eq. 1),
    s = a = sqrt(R* ov) [m] for Hertz (k_t = C_KT s) and 1 otherwise, and ``limit`` the
    Coulomb limit μ f_n (Luding: μ (f_n + k_c ov)). The dashpot dissipates
    -(f_d,old + f_d)/2 v_n dt over the step (v_n dt: the step's normal displacement, the
    half-step velocities'); the end-of-step force alone is first order in dt (+4 % on a
    settling pile at dt = 0.2 t_crit). Linear and Hertz contacts never attract: f_c = 0 and
    the sum is clipped at 0. Luding's law splits its hysteretic force into f_e = max(f, 0)
    and f_c = min(f, 0) and may attract; its friction limit is μ (f_n + k_c ov) (Luding
    2008).
    """
    e_hyst = 0.0
    dmax = dmax_old
    if law == LUDING:
        f, dmax, e_hyst = luding_force(c[C_KN], c[C_K2], c[C_KC], c[C_PHIF], r_eff, ov,
                                       dmax_old, vn * dt)
        fe = max(f, 0.0)
        fc = min(f, 0.0)
        cd = c[C_DA] * math.sqrt(m_eff * c[C_KN]) + c[C_DB]
        fd = -cd * vn
        fn = fe + fd + fc
        limit = c[C_MU] * max(fn + c[C_KC] * ov, 0.0)
        s = 1.0
    else:
        fe, s = elastic_normal(law, c[C_KN], ov, r_eff)
        cd = damping_coefficient(law, c[C_DA], c[C_DB], c[C_KN], s, m_eff)
        fd = -cd * vn
        fc = 0.0
        fn = fe + fd + fc
        if fn < 0.0:
            fn = 0.0
        limit = c[C_MU] * fn
    fd = fn - fe - fc  # the dashpot force applied (after the clip)
    e_damp = -0.5 * (fd_old + fd) * vn * dt
    return fn, s, limit, dmax, fd, e_damp, e_hyst


@njit(cache=True, inline="always")
def normal_energy(law, c, ov, r_eff, dmax):
    """Elastic energy [J] stored by the normal spring at overlap ``ov`` > 0 [m] (Luding: on
    the reversible branch of memory ``dmax`` [m]), in 2D and 3D alike."""
    if law == LUDING:
        k2 = luding_k2(c[C_KN], c[C_K2], c[C_PHIF], r_eff, dmax)
        return luding_potential(c[C_KN], k2, c[C_KC], dmax, ov)
    return elastic_normal_energy(law, c[C_KN], ov, r_eff)


@njit(cache=True, inline="always")
def contact_force(law, c, ov, vn, vt, wrel, m_eff, r_eff, ft_old, mr_old, dmax_old, fd_old,
                  dt):
    """Forces of a non-bonded 2D contact with overlap ``ov`` = -δn > 0 [m].

    ``c`` is the pair's coefficient row (columns C_*); ``r_eff`` = R* [m] (only read by
    Hertz, Luding's k2(δmax) option and rolling resistance).

    vn: normal relative velocity [m/s] (> 0 separating); vt: tangential relative velocity of
    the contact point [m/s]; wrel: ω_i - ω_j [rad/s]. ``dt`` = 0 evaluates without advancing
    the springs (a probe). ``fd_old``: the dashpot force of the last step (column H_FD).
    Returns (f_n, f_t, M_r, δmax, f_d, dissipated by dashpot, by slip, by rolling, by plastic
    hysteresis) with f_n repulsive positive; the normal part is ``normal_force`` (shared
    with the 3D contact, ``bondem.spheres.pair``).
    """
    fn, s, limit, dmax, fd, e_damp, e_hyst = normal_force(law, c, ov, vn, m_eff, r_eff,
                                                          dmax_old, fd_old, dt)
    ft, e_slip = coulomb_spring(ft_old, c[C_KT] * s, vt, dt, limit)
    if c[C_KR] > 0.0:
        mr, e_roll = rolling_spring(mr_old, c[C_KR], wrel, dt,
                                    c[C_MUR] * r_eff * max(fn, 0.0))
    else:
        mr, e_roll = 0.0, 0.0
    return fn, ft, mr, dmax, fd, e_damp, e_slip, e_roll, e_hyst
