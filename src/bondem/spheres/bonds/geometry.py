"""The 3D bond's kinematics and its loads: exact work conjugates and objective dashpots.

Notation (issue 33; the seed's section 3 in 3D): centres x1, x2, unit quaternions q1, q2 (w,
x, y, z, active), Q(q) their rotation matrices; u = (x2 - x1)/d, d = |x2 - x1| (the seed's
n = -u). The reference, taken at bonding (``reference``): d0, the lever lengths
l_i = a_i + g/2 (g = d0 - a1 - a2, so that the material points I1 and I2 coincide at
bonding, in the middle of the gap or overlap, as in 2D), the body-frame directions
b1 = Q(q1⁰)ᵀ u0, b2 = -Q(q2⁰)ᵀ u0 and the orientations q1⁰, q2⁰ themselves (a particle
rotated before bonding does not pre-stress the bond).

Measures: r_i = l_i Q(q_i) b_i, I_i = x_i + r_i,

    δn = d - d0 (eq. 4),   δt = (1 - u uᵀ)(I2 - I1) (eq. 5's I1I2·t in 3D),
    φ = log(ΔQ1 ΔQ2ᵀ), ΔQ_i = Q(q_i) Q(q_i⁰)ᵀ (eq. 6's θ1 - θ2 in 3D; YADE's ScGeom6D
    product), twist φ_t = φ·u, bending φ_b = φ - φ_t u.

In quaternions ΔQ1 ΔQ2ᵀ is q1 ⊗ c ⊗ q2* with c = q1⁰* ⊗ q2⁰ (stored); its log is taken
with w >= 0 (|φ| <= π) and not wrapped further: beyond ``layout.PHI_LIMIT`` the bond breaks.

**Loads, the exact work conjugates.** For loads (N, T, M_b, M_t) with T, M_b ⟂ u (the
linear law: N = k_n δn, T = k_t δt, M_b = k_b φ_b, M_t = k_tw φ_t, the gradient of
U = ½k_n δn² + ½k_t|δt|² + ½k_b|φ_b|² + ½k_tw φ_t²), the generalised forces -∂U/∂q on the
particles (positions, and world-frame virtual rotations δQ_i = [δθ_i]× Q_i) are

    F1 = N u + (1 - s/d) T + (M_t φ_b - φ_t M_b)/d,   F2 = -F1,   s = u·(I2 - I1),
    τ1 = r1 × T - J_r⁻¹(φ) g,   τ2 = -r2 × T + J_l⁻¹(φ) g,   g = M_b + M_t u,

from δφ = J_l⁻¹ δθ1 - J_r⁻¹ δθ2 (the left and right Jacobians of SO(3)'s exponential,
J_l⁻¹ = I - ½[φ]× + c(θ)[φ]×², J_r⁻¹ = I + ½[φ]× + c(θ)[φ]×²,
c = 1/θ² - (1 + cos θ)/(2 θ sin θ), its series to θ⁶ below θ = 0.05) and from the
dependence of the split (φ_t, φ_b) on u, which gives the centre force (M_t φ_b - φ_t M_b)/d
((k_tw - k_b) φ_t φ_b / d for the linear law: a pure couple is not the conjugate when
k_b ≠ k_tw). The power of these loads is exactly -(N δ̇n + T·δ̇t + M_b·φ̇_b + M_t φ̇_t): an
elastic bond does no work over a closed path, and, the measures being invariant under rigid
motions, the loads have no net force nor net moment.

**Dashpots on objective rates.** δt and φ co-rotate with the pair: under a rigid spin Ω
their rates are Ω × δt and Ω × φ. The dashpots act on their rates relative to the pair's
mean spin ω_m = ½(ω1 + ω2) (the frame co-rotating with the pair, symmetric under exchange
of labels): ρ_n = δ̇n, ρ_t = δ̇t - ω_m × δt, ρ_φ = φ̇ - ω_m × φ, all zero under any rigid
motion, from the dissipation function D = ½c_n ρ_n² + ½c_t|ρ_t|² + ½c_b|P ρ_φ|²
+ ½c_tw (u·ρ_φ)² (P = 1 - u uᵀ). Their loads are -∂D/∂q̇ (``dashpot_loads``): they act
along y_n = c_n ρ_n, y_t = c_t ρ_t, y_φ = c_b P ρ_φ + c_tw (u·ρ_φ) u, dissipate -2D <= 0,
and, D vanishing on rigid motions, exert no net force nor net moment.

The compiled kernels use the scalar functions (``kinematics``, ``relative_rotation``,
``objective_rates``; the bond pass runs their operations and those of ``conjugate_loads`` and
``dashpot_particle_loads`` in the vector stages of ``batch``); the array functions below them
(``reference``, ``measures``, ``energy``, ``loads``, ``rates``, ``dashpot_loads``) are for
users and tests.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...kernel_cache import keyed
from ..quaternion import qmul, qrotate
from . import layout as L

# θ [rad] below which c(θ) is its series to θ⁶ (``c_series``): its next term θ⁸/47900160 is
# < 1e-18 there, while the closed form loses ~eps/θ² to cancellation (1e-13 at 0.05)
SERIES_BELOW = 0.05


@njit(cache=True, inline="always")
def c_series(th2):
    """c(θ) = 1/12 + θ²/720 + θ⁴/30240 + θ⁶/1209600 from θ² (the series of 1/θ² - cot(θ/2)/(2θ))."""
    return 1.0 / 12.0 + th2 * (1.0 / 720.0 + th2 * (1.0 / 30240.0 + th2 / 1209600.0))


@keyed
@njit(cache=True, inline="always")
def jacobian_coefficient(theta):
    """c(θ) = 1/θ² - (1 + cos θ)/(2 θ sin θ) [-] of the inverse Jacobians (module doc)."""
    if theta < SERIES_BELOW:
        return c_series(theta * theta)
    return 1.0 / (theta * theta) - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))


@njit(cache=True, inline="always")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@keyed
@njit(cache=True, inline="always")
def inverse_jacobian(px, py, pz, cc, gx, gy, gz, side):
    """J⁻¹ g for the rotation vector φ = (px, py, pz) with c(θ) = ``cc``: side = -1 the left
    inverse Jacobian J_l⁻¹ = I - ½[φ]× + c[φ]×², side = +1 the right one."""
    ax, ay, az = _cross(px, py, pz, gx, gy, gz)
    bx, by, bz = _cross(px, py, pz, ax, ay, az)
    h = 0.5 * side
    return gx + h * ax + cc * bx, gy + h * ay + cc * by, gz + h * az + cc * bz


@njit(cache=True, inline="always")
def relative_quaternion(q1w, q1x, q1y, q1z, q2w, q2x, q2y, q2z, cw, cx, cy, cz):
    """q1 ⊗ c ⊗ q2* with w >= 0 (the relative rotation of ``relative_rotation``)."""
    aw, ax, ay, az = qmul(q1w, q1x, q1y, q1z, cw, cx, cy, cz)
    rw, rx, ry, rz = qmul(aw, ax, ay, az, q2w, -q2x, -q2y, -q2z)
    if rw < 0.0:
        return -rw, -rx, -ry, -rz
    return rw, rx, ry, rz


@njit(cache=True, inline="always")
def log_series(rw, rx, ry, rz, sn2, sn):
    """(φ, θ, c(θ)) of the relative quaternion (rw >= 0, |v|² = sn2, |v| = sn) by the series
    that ``relative_rotation`` takes below |v| = 1e-3 (θ < 2e-3, a bond's usual rotation):
    θ/|v| = 2 atan(t)/|v| = (2/w)(1 - t²/3 + t⁴/5 - t⁶/7), t = |v|/w (next term t⁸/9 <
    2e-25), c(θ) its series; no atan2 and no cancellation, and no branch (``batch`` runs it in
    SIMD lanes)."""
    inv = 1.0 / rw
    t2 = sn2 * inv * inv
    k = 2.0 * inv * (1.0 - t2 * (1.0 / 3.0 - t2 * (0.2 - t2 / 7.0)))
    theta = k * sn
    return k * rx, k * ry, k * rz, theta, c_series(theta * theta)


@keyed
@njit(cache=True, inline="always")
def relative_rotation(q1w, q1x, q1y, q1z, q2w, q2x, q2y, q2z, cw, cx, cy, cz):
    """φ = log(q1 ⊗ c ⊗ q2*) [rad] (3), θ = |φ| and c(θ) of the Jacobians, taken with w >= 0
    (|φ| <= π). c(θ) from the quaternion itself: (1 + cos θ)/sin θ = cot(θ/2) = w/|v|, so
    c = 1/θ² - w/(2 θ |v|) with no trigonometric call (``jacobian_coefficient`` is the same
    function of θ); below |v| = 1e-3 the series ``log_series``."""
    rw, rx, ry, rz = relative_quaternion(q1w, q1x, q1y, q1z, q2w, q2x, q2y, q2z, cw, cx, cy,
                                         cz)
    sn2 = rx * rx + ry * ry + rz * rz
    sn = math.sqrt(sn2)
    if sn < 1e-3:
        return log_series(rw, rx, ry, rz, sn2, sn)
    theta = 2.0 * math.atan2(sn, rw)
    k = theta / sn
    if theta < SERIES_BELOW:
        cc = c_series(theta * theta)
    else:
        cc = 1.0 / (theta * theta) - rw / (2.0 * theta * sn)
    return k * rx, k * ry, k * rz, theta, cc


@njit(cache=True, inline="always")
def lever_geometry(x1x, x1y, x1z, x2x, x2y, x2z, q1w, q1x, q1y, q1z, q2w, q2x, q2y, q2z, l1,
                   l2, b1x, b1y, b1z, b2x, b2y, b2z):
    """(u (3), d [m], r1 (3), r2 (3) [m], δt (3) [m], s [m]) of a bond with lever lengths l1,
    l2 and body-frame directions b1, b2 (``kinematics``; ``batch`` runs it in SIMD lanes)."""
    dx = x2x - x1x
    dy = x2y - x1y
    dz = x2z - x1z
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    inv = 1.0 / d
    ux, uy, uz = dx * inv, dy * inv, dz * inv
    r1x, r1y, r1z = qrotate(q1w, q1x, q1y, q1z, b1x, b1y, b1z)
    r2x, r2y, r2z = qrotate(q2w, q2x, q2y, q2z, b2x, b2y, b2z)
    r1x, r1y, r1z = l1 * r1x, l1 * r1y, l1 * r1z
    r2x, r2y, r2z = l2 * r2x, l2 * r2y, l2 * r2z
    ex = dx + r2x - r1x  # I2 - I1
    ey = dy + r2y - r1y
    ez = dz + r2z - r1z
    s = ex * ux + ey * uy + ez * uz
    return (ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y, r2z, ex - s * ux, ey - s * uy,
            ez - s * uz, s)


@keyed
@njit(cache=True, inline="always")
def kinematics(x1x, x1y, x1z, x2x, x2y, x2z, q1w, q1x, q1y, q1z, q2w, q2x, q2y, q2z, rec, b):
    """The measures of bond b (its ``rec`` row: ``layout``) at the particles' state.

    Returns (ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y, r2z, dtx, dty, dtz, s, px, py, pz,
    theta, cc): u, d [m], the lever arms r1, r2 [m], δt [m], s = u·(I2 - I1) [m], φ [rad],
    θ = |φ| [rad] and the Jacobians' c(θ) [-]."""
    o = L.REF
    (ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y, r2z, dtx, dty, dtz, s) = lever_geometry(
        x1x, x1y, x1z, x2x, x2y, x2z, q1w, q1x, q1y, q1z, q2w, q2x, q2y, q2z,
        rec[b, o + L.R_L1], rec[b, o + L.R_L2], rec[b, o + L.R_B1], rec[b, o + L.R_B1 + 1],
        rec[b, o + L.R_B1 + 2], rec[b, o + L.R_B2], rec[b, o + L.R_B2 + 1],
        rec[b, o + L.R_B2 + 2])
    px, py, pz, theta, cc = relative_rotation(
        q1w, q1x, q1y, q1z, q2w, q2x, q2y, q2z, rec[b, o + L.R_C], rec[b, o + L.R_C + 1],
        rec[b, o + L.R_C + 2], rec[b, o + L.R_C + 3])
    return (ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y, r2z, dtx, dty, dtz, s, px, py, pz,
            theta, cc)


@keyed
@njit(cache=True, inline="always")
def conjugate_loads(N, tx, ty, tz, bx, by, bz, mt, ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y,
                    r2z, s, px, py, pz, cc):
    """The particle loads of a bond carrying N [N], T = (tx, ty, tz) [N] ⟂ u, M_b = (bx, by,
    bz) [N m] ⟂ u and M_t [N m] (module doc): (F1 (3) [N], τ1 (3), τ2 (3) [N m]); F2 = -F1.
    ``cc``: c(θ) of ``jacobian_coefficient``, computed once per bond and step."""
    pt = px * ux + py * uy + pz * uz  # φ_t
    pbx, pby, pbz = px - pt * ux, py - pt * uy, pz - pt * uz  # φ_b
    a = 1.0 - s / d
    inv_d = 1.0 / d
    fx = N * ux + a * tx + (mt * pbx - pt * bx) * inv_d
    fy = N * uy + a * ty + (mt * pby - pt * by) * inv_d
    fz = N * uz + a * tz + (mt * pbz - pt * bz) * inv_d
    gx, gy, gz = bx + mt * ux, by + mt * uy, bz + mt * uz
    jrx, jry, jrz = inverse_jacobian(px, py, pz, cc, gx, gy, gz, 1.0)
    jlx, jly, jlz = inverse_jacobian(px, py, pz, cc, gx, gy, gz, -1.0)
    c1x, c1y, c1z = _cross(r1x, r1y, r1z, tx, ty, tz)
    c2x, c2y, c2z = _cross(r2x, r2y, r2z, tx, ty, tz)
    return (fx, fy, fz, c1x - jrx, c1y - jry, c1z - jrz, jlx - c2x, jly - c2y, jlz - c2z)


@keyed
@njit(cache=True, inline="always")
def objective_rates(v1x, v1y, v1z, v2x, v2y, v2z, w1x, w1y, w1z, w2x, w2y, w2z, ux, uy, uz,
                    d, r1x, r1y, r1z, r2x, r2y, r2z, dtx, dty, dtz, s, px, py, pz, cc):
    """(ρ_n [m/s], ρ_t (3) [m/s], ρ_φ (3) [rad/s]): the rates of δn, δt and φ relative to the
    pair's mean spin (module doc); zero under any rigid motion. ``cc``: c(θ)."""
    gx, gy, gz = v2x - v1x, v2y - v1y, v2z - v1z
    rn = gx * ux + gy * uy + gz * uz
    inv_d = 1.0 / d
    dux, duy, duz = (gx - rn * ux) * inv_d, (gy - rn * uy) * inv_d, (gz - rn * uz) * inv_d
    a2x, a2y, a2z = _cross(w2x, w2y, w2z, r2x, r2y, r2z)
    a1x, a1y, a1z = _cross(w1x, w1y, w1z, r1x, r1y, r1z)
    ex, ey, ez = gx + a2x - a1x, gy + a2y - a1y, gz + a2z - a1z  # (I2 - I1)'
    eu = ex * ux + ey * uy + ez * uz
    # δ̇t = P (I2 - I1)' - (u̇·(I2 - I1)) u - s u̇, with u̇·(I2 - I1) = u̇·δt
    k = dux * dtx + duy * dty + duz * dtz
    mx, my, mz = 0.5 * (w1x + w2x), 0.5 * (w1y + w2y), 0.5 * (w1z + w2z)
    cx, cy, cz = _cross(mx, my, mz, dtx, dty, dtz)
    rtx = ex - eu * ux - k * ux - s * dux - cx
    rty = ey - eu * uy - k * uy - s * duy - cy
    rtz = ez - eu * uz - k * uz - s * duz - cz
    # φ̇ = J_l⁻¹ ω1 - J_r⁻¹ ω2
    l1x, l1y, l1z = inverse_jacobian(px, py, pz, cc, w1x, w1y, w1z, -1.0)
    j2x, j2y, j2z = inverse_jacobian(px, py, pz, cc, w2x, w2y, w2z, 1.0)
    ox, oy, oz = _cross(mx, my, mz, px, py, pz)
    return rn, rtx, rty, rtz, l1x - j2x - ox, l1y - j2y - oy, l1z - j2z - oz


@keyed
@njit(cache=True, inline="always")
def dashpot_particle_loads(yn, ytx, yty, ytz, yfx, yfy, yfz, ux, uy, uz, d, r1x, r1y, r1z,
                           r2x, r2y, r2z, dtx, dty, dtz, s, px, py, pz, cc):
    """The particle loads -∂D/∂q̇ of dashpot loads y_n [N], y_t (3) [N], y_φ (3) [N m] along
    the rates of ``objective_rates``: (F1 (3) [N], τ1 (3), τ2 (3) [N m]); F2 = -F1.

    From y·ρ as a linear form in the velocities: the force G = (1 - s/d) P y_t
    - (u·y_t/d) δt + y_n u on particle 1, the torques r1 × P y_t + ½ δt × y_t (on 1) and
    -r2 × P y_t + ½ δt × y_t (on 2) of the shear dashpot, and the couple ∓(y_φ + c φ×(φ×y_φ))
    of the rotational one (the ±½[φ]× terms of the Jacobians cancel ω_m's)."""
    yu = ytx * ux + yty * uy + ytz * uz
    ypx, ypy, ypz = ytx - yu * ux, yty - yu * uy, ytz - yu * uz
    a = 1.0 - s / d
    e = yu / d
    fx = yn * ux + a * ypx - e * dtx
    fy = yn * uy + a * ypy - e * dty
    fz = yn * uz + a * ypz - e * dtz
    hx, hy, hz = _cross(dtx, dty, dtz, ytx, yty, ytz)
    hx, hy, hz = 0.5 * hx, 0.5 * hy, 0.5 * hz
    c1x, c1y, c1z = _cross(r1x, r1y, r1z, ypx, ypy, ypz)
    c2x, c2y, c2z = _cross(r2x, r2y, r2z, ypx, ypy, ypz)
    ax, ay, az = _cross(px, py, pz, yfx, yfy, yfz)
    bx, by, bz = _cross(px, py, pz, ax, ay, az)
    kx, ky, kz = yfx + cc * bx, yfy + cc * by, yfz + cc * bz
    return (fx, fy, fz, c1x + hx - kx, c1y + hy - ky, c1z + hz - kz,
            hx - c2x + kx, hy - c2y + ky, hz - c2z + kz)


@keyed
@njit(cache=True)
def set_reference(b, i, j, x, q, radius, bint, bref):
    """Take the current configuration of particles i, j as bond b's unstressed reference:
    bref is an (nb, NREF) table (``layout``: the user's ``bonds.ref`` or a view of the
    record's columns)."""
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    dz = x[j, 2] - x[i, 2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    ux, uy, uz = dx / d, dy / d, dz / d
    half_gap = 0.5 * (d - radius[i] - radius[j])
    bref[b, L.R_D0] = d
    bref[b, L.R_L1] = radius[i] + half_gap
    bref[b, L.R_L2] = radius[j] + half_gap
    for side, p, sign in ((0, i, 1.0), (1, j, -1.0)):
        w, qx, qy, qz = q[p, 0], q[p, 1], q[p, 2], q[p, 3]
        bx, by, bz = qrotate(w, -qx, -qy, -qz, sign * ux, sign * uy, sign * uz)  # Q(q)ᵀ
        c = L.R_B1 if side == 0 else L.R_B2
        bref[b, c] = bx
        bref[b, c + 1] = by
        bref[b, c + 2] = bz
        c = L.R_Q1 if side == 0 else L.R_Q2
        for k in range(4):
            bref[b, c + k] = q[p, k]
    cw, cx, cy, cz = qmul(q[i, 0], -q[i, 1], -q[i, 2], -q[i, 3], q[j, 0], q[j, 1], q[j, 2],
                          q[j, 3])
    bref[b, L.R_C] = cw
    bref[b, L.R_C + 1] = cx
    bref[b, L.R_C + 2] = cy
    bref[b, L.R_C + 3] = cz
    bint[b, L.I_INTACT] = 1
    bint[b, L.I_MODE] = 0


# ---------------------------------------------------------------------- array functions
def _row(ref) -> np.ndarray:
    """A one-bond record row holding ``ref`` (NREF,) at REF."""
    rec = np.zeros((1, L.NREC))
    rec[0, L.REF:L.REF + L.NREF] = ref
    return rec


@keyed
@njit(cache=True)
def _kin(x1, x2, q1, q2, rec):
    return kinematics(x1[0], x1[1], x1[2], x2[0], x2[1], x2[2], q1[0], q1[1], q1[2], q1[3],
                      q2[0], q2[1], q2[2], q2[3], rec, 0)


def _unit(q) -> np.ndarray:
    q = np.asarray(q, float)
    return q / np.linalg.norm(q)


def reference(x1, x2, q1, q2, a1: float, a2: float) -> np.ndarray:
    """The reference row (``layout.NREF``,) of a bond made between spheres of radii a1, a2
    [m] at centres x1, x2 [m] with orientations q1, q2 (w, x, y, z)."""
    x = np.array([x1, x2], float)
    q = np.array([_unit(q1), _unit(q2)])
    ref = np.zeros((1, L.NREF))
    set_reference(0, 0, 1, x, q, np.array([a1, a2], float), np.zeros((1, L.NINT), np.int64),
                  ref)
    return ref[0]


def measures(x1, x2, q1, q2, ref) -> dict:
    """The measures of a bond with reference ``ref`` at the state (x1, x2 [m], q1, q2): a
    dict of dn [m], dt (3) [m], phi (3) [rad], phi_t [rad], phi_b (3) [rad], u (3) [-],
    d [m], s [m], r1, r2 (3) [m] (module doc)."""
    k = _kin(np.asarray(x1, float), np.asarray(x2, float), _unit(q1), _unit(q2), _row(ref))
    # (u, d, r1, r2, δt, s, φ, θ, c(θ))
    u = np.array(k[0:3])
    phi = np.array(k[14:17])
    pt = float(phi @ u)
    return {"dn": k[3] - float(ref[L.R_D0]), "dt": np.array(k[10:13]), "phi": phi,
            "phi_t": pt, "phi_b": phi - pt * u, "u": u, "d": k[3], "s": k[13],
            "r1": np.array(k[4:7]), "r2": np.array(k[7:10])}


def energy(x1, x2, q1, q2, ref, k) -> float:
    """U = ½k_n δn² + ½k_t|δt|² + ½k_b|φ_b|² + ½k_tw φ_t² [J] for k = (k_n [N/m], k_t
    [N/m], k_b [N m/rad], k_tw [N m/rad])."""
    m = measures(x1, x2, q1, q2, ref)
    kn, kt, kb, ktw = k
    return 0.5 * (kn * m["dn"] ** 2 + kt * m["dt"] @ m["dt"] + kb * m["phi_b"] @ m["phi_b"]
                  + ktw * m["phi_t"] ** 2)


@keyed
@njit(cache=True)
def _loads(x1, x2, q1, q2, rec, k):
    (ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y, r2z, dtx, dty, dtz, s, px, py, pz, theta,
     cc) = _kin(x1, x2, q1, q2, rec)
    pt = px * ux + py * uy + pz * uz
    return conjugate_loads(
        k[0] * (d - rec[0, L.REF + L.R_D0]), k[1] * dtx, k[1] * dty, k[1] * dtz,
        k[2] * (px - pt * ux), k[2] * (py - pt * uy), k[2] * (pz - pt * uz), k[3] * pt,
        ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y, r2z, s, px, py, pz, cc)


def loads(x1, x2, q1, q2, ref, k):
    """The linear law's loads on the particles: (F1 (3) [N], τ1 (3), τ2 (3) [N m]), F2 = -F1,
    for k = (k_n, k_t, k_b, k_tw) (``energy``)."""
    out = np.array(_loads(np.asarray(x1, float), np.asarray(x2, float), _unit(q1),
                          _unit(q2), _row(ref), np.asarray(k, float)))
    return out[0:3], out[3:6], out[6:9]


@keyed
@njit(cache=True)
def _rates(x1, x2, q1, q2, v1, v2, w1, w2, rec):
    (ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y, r2z, dtx, dty, dtz, s, px, py, pz, theta,
     cc) = _kin(x1, x2, q1, q2, rec)
    return objective_rates(v1[0], v1[1], v1[2], v2[0], v2[1], v2[2], w1[0], w1[1], w1[2],
                           w2[0], w2[1], w2[2], ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y,
                           r2z, dtx, dty, dtz, s, px, py, pz, cc)


def _args(*a):
    return [np.asarray(v, float) for v in a]


def rates(x1, x2, q1, q2, v1, v2, w1, w2, ref):
    """The objective rates (ρ_n [m/s], ρ_t (3) [m/s], ρ_φ (3) [rad/s]) of a bond at the
    state (x, q) with velocities v [m/s] and world-frame spins ω [rad/s]."""
    x1, x2, v1, v2, w1, w2 = _args(x1, x2, v1, v2, w1, w2)
    r = _rates(x1, x2, _unit(q1), _unit(q2), v1, v2, w1, w2, _row(ref))
    return r[0], np.array(r[1:4]), np.array(r[4:7])


@keyed
@njit(cache=True)
def _dashpot(x1, x2, q1, q2, v1, v2, w1, w2, rec, c):
    (ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y, r2z, dtx, dty, dtz, s, px, py, pz, theta,
     cc) = _kin(x1, x2, q1, q2, rec)
    rn, rtx, rty, rtz, rfx, rfy, rfz = _rates(x1, x2, q1, q2, v1, v2, w1, w2, rec)
    ru = rfx * ux + rfy * uy + rfz * uz
    yn = c[0] * rn
    ytx, yty, ytz = c[1] * rtx, c[1] * rty, c[1] * rtz
    yfx = c[2] * (rfx - ru * ux) + c[3] * ru * ux
    yfy = c[2] * (rfy - ru * uy) + c[3] * ru * uy
    yfz = c[2] * (rfz - ru * uz) + c[3] * ru * uz
    return dashpot_particle_loads(yn, ytx, yty, ytz, yfx, yfy, yfz, ux, uy, uz, d, r1x, r1y,
                                  r1z, r2x, r2y, r2z, dtx, dty, dtz, s, px, py, pz, cc)


def dashpot_loads(x1, x2, q1, q2, v1, v2, w1, w2, ref, c):
    """The dashpots' loads on the particles (F1 (3) [N], τ1 (3), τ2 (3) [N m]; F2 = -F1) and
    their power Σ F·v + τ·ω [W] (= -2D <= 0), for c = (c_n [N s/m], c_t [N s/m], c_b
    [N m s/rad], c_tw [N m s/rad])."""
    x1, x2, v1, v2, w1, w2 = _args(x1, x2, v1, v2, w1, w2)
    out = np.array(_dashpot(x1, x2, _unit(q1), _unit(q2), v1, v2, w1, w2, _row(ref),
                            np.asarray(c, float)))
    f1, t1, t2 = out[0:3], out[3:6], out[6:9]
    power = float(f1 @ (v1 - v2) + t1 @ w1 + t2 @ w2)
    return f1, t1, t2, power
