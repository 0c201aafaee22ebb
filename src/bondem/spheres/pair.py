"""The 3D contact of two spheres, or of a sphere and a wall: the pair kernel on the scalar
laws of ``bondem.contact``.

Geometry (the caller's): pair (i, j), n the unit vector from i to j, overlap
ov = R_i + R_j - d > 0, lever arms to the middle of the overlap l_i = R_i - ov/2,
l_j = R_j - ov/2 (l_i + l_j = d, so the pair conserves angular momentum to round-off),
vn = (v_j - v_i)·n (> 0 separating), and the velocity of i's contact point relative to j's
u = (v_i + ω_i × l_i n) - (v_j + ω_j × (-l_j n)), tangential part v_t = u - (u·n) n.

Normal part: ``contact.pair.normal_force``, the very function of the 2D contact (elastic,
dashpot, Luding's hysteresis, the clip at 0, the friction limit, the dashpot's trapezoid).

Tangential spring: the force on i, f_t, a stored vector made objective each step before it
is incremented (``transport``): rotated with the change of the normal, by the rotation that
takes the last step's n_old to n about n_old × n (Rodrigues' formula, exact:
R v = c v + a × v + (a·v)/(1 + c) a with a = n_old × n, c = n_old·n), then about n by the
pair's mean spin φ = ½(ω_i + ω_j)·n dt (YADE's ``ScGeom::rotate``, with exact rotations
instead of its first-order cross products), and projected on the tangent plane (which
removes round-off only: both rotations keep |f_t| and take a vector ⊥ n_old to one ⊥ n, so
no rescaling is needed). Under a rigid rotation of the pair about n or about an axis
perpendicular to n the transported load is the rotated load to round-off; about any other
axis the split of a step's rotation θ into these two is exact to O(θ³), so the direction is
second order in dt and the magnitude exact to round-off (``tests/spheres/test_contact_law.py``).
Then the trial f* = f_t - k_t v_t dt (k_t = C_KT, Hertz: 8 G* a) and the Coulomb cap |f_t|
<= μ f_n as a radial return, f_t = f* μ f_n/|f*| when |f*| > μ f_n. The slip displacement
is the part of the trial increment the spring does not store, Δs = (f* - f_t)/k_t, along f*;
it is booked with the trapezoid of the old (transported) and new forces, as
``contact/tangential.py`` does in 2D:

    e_slip = ½ (f_old + f_t)·Δs = ½ (f_old·f*/|f*| + μ f_n) (|f*| - μ f_n) / k_t,

which makes e_slip = W - ΔU exactly, W = -½ (f_old + f_t)·v_t dt the trapezoid work into the
spring and ΔU = (|f_t|² - |f_old|²)/(2 k_t) (for a constant k_t; the transport leaves
|f_old| unchanged). In 1D it is ``coulomb_spring``'s formula.

Rolling and twisting (PFC/YADE form, not Marshall's): the relative rotation increment
θ = (ω_i - ω_j) dt splits into its rolling part θ_r = θ - (θ·n) n and its twisting part
θ·n. The rolling moment on i, M_r (a vector ⊥ n, transported like f_t), is
M_r* = M_r - k_r θ_r capped at μ_r R* f_n by the same radial return and trapezoid; the
twisting moment on i, M_tw n (a scalar along n: n carries it), is the shared scalar law
``coulomb_spring`` with k_tw and the cap μ_tw R* f_n. j receives -M_r and -M_tw n. No
dashpot acts on the tangential, rolling or twisting springs.

History columns (``H3_*``) of one contact row: f_t (3), the bond flag / reference overlap
``H3_BOND`` (as 2D ``H_BOND``), the dashpot force ``H3_FD`` (trapezoid), the normal of the
last step (3; 0: a new contact, nothing to rotate), then, with rolling or twisting
resistance (and always for Luding, as in 2D), M_r (3) and M_tw, then Luding's δmax.
``nhist3(model)`` (``NHIST3``) is the width, ``hist3_flip(model)`` the sign change of each
column when the pair's labels are swapped. A contact that opens forgets its history
(``forget_history``), bar ``H3_BOND``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..contact.model import ContactModel
from ..contact.normal import HERTZ, LUDING
from ..contact.pair import C_KR, C_KT, C_KTW, C_MUR, C_MUTW, NCOEF3, normal_energy, normal_force
from ..contact.tangential import coulomb_spring
from ..kernel_cache import keyed

__all__ = ["H3_BASE", "H3_BOND", "H3_DMAX", "H3_FD", "H3_FT", "H3_MR", "H3_MTW", "H3_N",
           "HIST3_FLIP", "NCOEF3", "NHIST3", "contact_energy", "forget_history", "hist3_flip",
           "nhist3", "pair_energy", "pair_loads", "radial_return", "sphere_contact",
           "sphere_contact_call", "sphere_contact_of", "transport"]

H3_FT = 0  # tangential force on i, x, y, z: columns 0, 1, 2 [N]
H3_BOND = 3  # BONDED (-1) under an intact bond, else the reference overlap [m] (2D H_BOND)
H3_FD = 4  # the normal dashpot force applied at the end of the last step [N]
H3_N = 5  # the contact normal of the last step, x, y, z: columns 5, 6, 7 [-]
H3_BASE = 8  # the columns every law has
H3_MR = 8  # rolling moment on i, x, y, z: columns 8, 9, 10 [N m]
H3_MTW = 11  # twisting moment on i along n [N m]
H3_DMAX = 12  # Luding only: largest overlap δmax [m]
# sign of each column when i and j are swapped: n, f_t and M_r flip; M_tw (along n) does not
HIST3_FLIP = (-1.0, -1.0, -1.0, 1.0, 1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 1.0, 1.0)


def nhist3(model: ContactModel) -> int:
    """History columns per 3D contact of ``model`` (also named ``NHIST3``): ``H3_BASE``,
    + 4 (M_r, M_tw) with rolling or twisting resistance, 13 for Luding (M_r, M_tw, δmax, as
    2D keeps H_MR for Luding)."""
    if model.law == LUDING:
        return H3_DMAX + 1
    if model.rolling_stiffness > 0.0 or model.twisting_stiffness > 0.0:
        return H3_MTW + 1
    return H3_BASE


NHIST3 = nhist3  # the name the 3D plan gave it


def hist3_flip(model: ContactModel) -> tuple[float, ...]:
    """The sign change of each of ``model``'s history columns under i <-> j."""
    return HIST3_FLIP[: nhist3(model)]


@njit(cache=True, inline="always")
def forget_history(h, k):
    """Zero row ``k`` of ``h`` but its ``H3_BOND`` column: the contact opened. The passes
    call it only for rows they cannot skip (a pair or wall within a step's reach of
    touching; every row in a probe), so it writes without reading first. Written out
    without a loop: in a loop calling ``forces.wall_contacts`` alone over a 40 960-sphere
    pile, a loop here, on that rarely taken path, made the walls' checks ~6 times slower
    (141 against 23 ns a sphere for five walls); in the engine's passes no difference
    showed."""
    h[k, H3_FT] = 0.0
    h[k, H3_FT + 1] = 0.0
    h[k, H3_FT + 2] = 0.0
    h[k, H3_FD] = 0.0
    h[k, H3_N] = 0.0
    h[k, H3_N + 1] = 0.0
    h[k, H3_N + 2] = 0.0
    if h.shape[1] > H3_MR:
        h[k, H3_MR] = 0.0
        h[k, H3_MR + 1] = 0.0
        h[k, H3_MR + 2] = 0.0
        h[k, H3_MTW] = 0.0
    if h.shape[1] > H3_DMAX:
        h[k, H3_DMAX] = 0.0


@njit(cache=True)  # a call, not inlined in numba's IR (LLVM inlines it): compiles faster
def transport(hx, hy, hz, ox, oy, oz, nx, ny, nz, phi):
    """The stored tangential vector h (⊥ o) made objective: rotated by the rotation that
    takes the old normal o to n (none when o = 0, a new contact), then by ``phi`` [rad]
    about n, projected on the plane ⊥ n. Returns its components.

    Both rotations are exact (they keep |h| and take h ⊥ o to h ⊥ n), so the projection
    removes round-off only and |h| is kept to round-off (a few eps a step, as a rotation's
    roundings); no square root or division a contact and step, bar the rare normal turned
    by more than 0.6° in a step (Rodrigues' 1/(1 + c) then divided, not its series) and the
    fallback of a normal reversed (projected, then rescaled to |h|)."""
    mag2 = hx * hx + hy * hy + hz * hz
    if mag2 == 0.0:
        return 0.0, 0.0, 0.0
    c = ox * nx + oy * ny + oz * nz
    exact = ox * ox + oy * oy + oz * oz > 0.5 and c > -1.0 + 1e-6
    if exact:
        # Rodrigues about a = o × n (|a| = sin θ, c = cos θ): R h = c h + a × h + (a·h)/(1+c) a
        ax = oy * nz - oz * ny
        ay = oz * nx - ox * nz
        az = ox * ny - oy * nx
        s2 = ax * ax + ay * ay + az * az
        if s2 < 1e-4:  # 1/(1 + c) = (1 - c)/s² with c = sqrt(1 - s²): its series in s²,
            # whose next term 7 s⁸/256 < 3e-18 is below an ulp of 1/2; no division
            inv1c = 0.5 + s2 * (0.125 + s2 * (0.0625 + s2 * 0.0390625))
        else:
            inv1c = 1.0 / (1.0 + c)
        g = (ax * hx + ay * hy + az * hz) * inv1c
        rx = c * hx + (ay * hz - az * hy) + g * ax
        ry = c * hy + (az * hx - ax * hz) + g * ay
        rz = c * hz + (ax * hy - ay * hx) + g * az
        hx, hy, hz = rx, ry, rz
    if phi != 0.0:
        p2_ = phi * phi
        if p2_ < 1e-6:  # |φ| < 1e-3: the series to φ⁵ (error < φ⁶/720 < 2e-21: below an ulp),
            # a step's spin being tiny; no libm call per contact and step
            cs = 1.0 - 0.5 * p2_ * (1.0 - p2_ / 12.0)
            sn = phi * (1.0 - p2_ / 6.0 * (1.0 - p2_ / 20.0))
        else:
            cs = math.cos(phi)
            sn = math.sin(phi)
        d = (nx * hx + ny * hy + nz * hz) * (1.0 - cs)
        rx = cs * hx + sn * (ny * hz - nz * hy) + d * nx
        ry = cs * hy + sn * (nz * hx - nx * hz) + d * ny
        rz = cs * hz + sn * (nx * hy - ny * hx) + d * nz
        hx, hy, hz = rx, ry, rz
    d = nx * hx + ny * hy + nz * hz
    hx -= d * nx
    hy -= d * ny
    hz -= d * nz
    if exact:
        return hx, hy, hz
    p2 = hx * hx + hy * hy + hz * hz
    if p2 > 0.0:
        r = math.sqrt(mag2 / p2)
        return hx * r, hy * r, hz * r
    return 0.0, 0.0, 0.0


@njit(cache=True)  # as ``transport``
def radial_return(ox, oy, oz, tx, ty, tz, k, cap):
    """Cap the trial load t at |t| <= ``cap`` >= 0 by a radial return; ``o`` is the
    (transported) old load, ``k`` > 0 the spring's stiffness. Returns (x, y, z, dissipated
    by slip [J]) with the trapezoid ½ (o·t/|t| + cap) (|t| - cap) / k (module doc)."""
    t2 = tx * tx + ty * ty + tz * tz
    if t2 <= cap * cap:
        return tx, ty, tz, 0.0
    tm = math.sqrt(t2)
    r = cap / tm
    e = 0.0
    if k > 0.0:
        e = 0.5 * ((ox * tx + oy * ty + oz * tz) / tm + cap) * (tm - cap) / k
    return tx * r, ty * r, tz * r, e


@njit(cache=True, inline="always")
def sphere_contact(law, c, h, k, ov, nx, ny, nz, li, lj, vix, viy, viz, vjx, vjy, vjz,
                   wix, wiy, wiz, wjx, wjy, wjz, m_eff, r_eff, dt):
    """Loads of a non-bonded 3D contact with overlap ``ov`` > 0 [m] (module doc).

    ``c``: the pair's 3D coefficient row (``model.table(mats, dimension=3)``); ``h[k, :]``
    its history row, read (the last step's values) and overwritten with the new ones;
    (nx, ny, nz): unit normal from i to j; li, lj: lever arms [m]; v [m/s] and ω [rad/s]
    of i and j (a wall: j's velocity and ω, l_j its lever arm, if it turns); m_eff = m* [kg]
    and r_eff = R* [m] (a plane wall: m_i, R_i); ``dt`` [s], 0: a probe (no spring moves;
    the history is still carried to the current normal).

    Returns (fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, f_n, e_damp, e_slip, e_roll, e_twist,
    e_hyst): the force on i [N] (j gets its opposite), the torques on i and j [N m], the
    normal force (repulsive positive) [N], and the energy dissipated this step [J] by the
    dashpot, slip, rolling, twisting and Luding's plastic hysteresis.
    """
    luding = law == LUDING
    vn = (vjx - vix) * nx + (vjy - viy) * ny + (vjz - viz) * nz
    fn, s, limit, dmax, fd, e_damp, e_hyst = normal_force(
        law, c, ov, vn, m_eff, r_eff, h[k, H3_DMAX] if luding else 0.0, h[k, H3_FD], dt)
    # the old normal, and the pair's mean spin about n over the step
    ox = h[k, H3_N]
    oy = h[k, H3_N + 1]
    oz = h[k, H3_N + 2]
    phi = 0.5 * ((wix + wjx) * nx + (wiy + wjy) * ny + (wiz + wjz) * nz) * dt
    # tangential: u = (v_i - v_j) + (l_i ω_i + l_j ω_j) × n, v_t = u - (u·n) n
    ax = li * wix + lj * wjx
    ay = li * wiy + lj * wjy
    az = li * wiz + lj * wjz
    ux = vix - vjx + (ay * nz - az * ny)
    uy = viy - vjy + (az * nx - ax * nz)
    uz = viz - vjz + (ax * ny - ay * nx)
    un = ux * nx + uy * ny + uz * nz
    kt = c[C_KT] * s
    gx, gy, gz = transport(h[k, H3_FT], h[k, H3_FT + 1], h[k, H3_FT + 2], ox, oy, oz,
                           nx, ny, nz, phi)
    ftx, fty, ftz, e_slip = radial_return(
        gx, gy, gz, gx - kt * (ux - un * nx) * dt, gy - kt * (uy - un * ny) * dt,
        gz - kt * (uz - un * nz) * dt, kt, limit)
    # rolling and twisting on θ = (ω_i - ω_j) dt
    mrx = mry = mrz = mtw = 0.0
    e_roll = e_twist = 0.0
    kr = c[C_KR]
    ktw = c[C_KTW]
    if kr > 0.0 or ktw > 0.0:
        wrx = wix - wjx
        wry = wiy - wjy
        wrz = wiz - wjz
        wn = wrx * nx + wry * ny + wrz * nz
        fpos = max(fn, 0.0)
        if kr > 0.0:
            gx, gy, gz = transport(h[k, H3_MR], h[k, H3_MR + 1], h[k, H3_MR + 2], ox, oy, oz,
                                   nx, ny, nz, phi)
            mrx, mry, mrz, e_roll = radial_return(
                gx, gy, gz, gx - kr * (wrx - wn * nx) * dt, gy - kr * (wry - wn * ny) * dt,
                gz - kr * (wrz - wn * nz) * dt, kr, c[C_MUR] * r_eff * fpos)
        if ktw > 0.0:
            mtw, e_twist = coulomb_spring(h[k, H3_MTW], ktw, wn, dt, c[C_MUTW] * r_eff * fpos)
        h[k, H3_MR] = mrx
        h[k, H3_MR + 1] = mry
        h[k, H3_MR + 2] = mrz
        h[k, H3_MTW] = mtw
    h[k, H3_FT] = ftx
    h[k, H3_FT + 1] = fty
    h[k, H3_FT + 2] = ftz
    h[k, H3_FD] = fd
    h[k, H3_N] = nx
    h[k, H3_N + 1] = ny
    h[k, H3_N + 2] = nz
    if luding:
        h[k, H3_DMAX] = dmax
    # n × f_t: the tangential force's torque per unit lever arm (on i at +l_i n, on j, which
    # receives -f_t, at -l_j n: the same sign)
    cx = ny * ftz - nz * fty
    cy = nz * ftx - nx * ftz
    cz = nx * fty - ny * ftx
    return (ftx - fn * nx, fty - fn * ny, ftz - fn * nz,
            li * cx + mrx + mtw * nx, li * cy + mry + mtw * ny, li * cz + mrz + mtw * nz,
            lj * cx - mrx - mtw * nx, lj * cy - mry - mtw * ny, lj * cz - mrz - mtw * nz,
            fn, e_damp, e_slip, e_roll, e_twist, e_hyst)


@njit(cache=True, inline="always")
def contact_energy(law, c, h, k, ov, r_eff):
    """Elastic energy [J] stored by the 3D contact of history row ``h[k]`` at overlap
    ``ov`` > 0 [m]: (normal (``contact.pair.normal_energy``), tangential ½|f_t|²/k_t,
    rolling ½|M_r|²/k_r, twisting ½ M_tw²/k_tw)."""
    en = normal_energy(law, c, ov, r_eff, h[k, H3_DMAX] if law == LUDING else 0.0)
    kt = c[C_KT] * (math.sqrt(r_eff * ov) if law == HERTZ else 1.0)
    f2 = h[k, H3_FT] ** 2 + h[k, H3_FT + 1] ** 2 + h[k, H3_FT + 2] ** 2
    et = 0.5 * f2 / kt if kt > 0.0 else 0.0
    er = etw = 0.0
    if c[C_KR] > 0.0:
        er = 0.5 * (h[k, H3_MR] ** 2 + h[k, H3_MR + 1] ** 2 + h[k, H3_MR + 2] ** 2) / c[C_KR]
    if c[C_KTW] > 0.0:
        etw = 0.5 * h[k, H3_MTW] ** 2 / c[C_KTW]
    return en, et, er, etw


@keyed  # compiles in other files' code and constants (kernel_cache.py)
@njit(cache=True, _nrt=False)  # no reference counts: no atomic inc/dec of c's and h's
def sphere_contact_call(law, c, h, k, ov, nx, ny, nz, li, lj, vix, viy, viz, vjx, vjy, vjz,
                        wix, wiy, wiz, wjx, wjy, wjz, m_eff, r_eff, dt):
    """``sphere_contact`` compiled once as a function of its own (called, not inlined):
    the engine's loops and ``pair_loads`` share this one compilation of the law."""
    return sphere_contact(law, c, h, k, ov, nx, ny, nz, li, lj, vix, viy, viz, vjx, vjy,
                          vjz, wix, wiy, wiz, wjx, wjy, wjz, m_eff, r_eff, dt)


@keyed  # compiles in other files' code and constants (kernel_cache.py)
@njit(cache=True, _nrt=False)  # no reference counts (as ``sphere_contact_call``)
def sphere_contact_of(law, coef, ci, cj, h, k, ov, nx, ny, nz, li, lj, vix, viy, viz, vjx,
                      vjy, vjz, wix, wiy, wiz, wjx, wjy, wjz, m_eff, r_eff, dt):
    """``sphere_contact`` of materials ``ci`` and ``cj`` of the coefficient table ``coef``
    (``ContactModel.table``): the engine's loops call this, so that they take no view of
    the table themselves. A view made in a loop of a function compiled with reference
    counts costs an atomic increment and decrement each time (numba's NRT), ~4 per listed
    pair in the 3D sweep (~17 % of a settle3d step in ``benchmarks/kernel_profile.py``);
    here the view costs nothing."""
    return sphere_contact(law, coef[ci, cj], h, k, ov, nx, ny, nz, li, lj, vix, viy, viz,
                          vjx, vjy, vjz, wix, wiy, wiz, wjx, wjy, wjz, m_eff, r_eff, dt)


@keyed  # compiles in other files' code and constants (kernel_cache.py)
@njit(cache=True)
def pair_loads(law, c, h, k, ov, n, li, lj, vi, vj, wi, wj, m_eff, r_eff, dt):
    """``sphere_contact`` compiled standalone, with 3-vectors as arrays (tests, probes from
    Python): returns its 15 outputs as a float64 array and updates ``h[k]``."""
    r = sphere_contact_call(law, c, h, k, ov, n[0], n[1], n[2], li, lj, vi[0], vi[1], vi[2],
                            vj[0], vj[1], vj[2], wi[0], wi[1], wi[2], wj[0], wj[1], wj[2],
                            m_eff, r_eff, dt)
    out = np.empty(15)
    for a in range(15):
        out[a] = r[a]
    return out


@keyed  # compiles in other files' code and constants (kernel_cache.py)
@njit(cache=True)
def pair_energy(law, c, h, k, ov, r_eff):
    """``contact_energy`` compiled standalone: (normal, tangential, rolling, twisting) [J]."""
    en, et, er, etw = contact_energy(law, c, h, k, ov, r_eff)
    return np.array([en, et, er, etw])
