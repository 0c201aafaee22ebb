"""The vectorised stages of the 3D bond pass (``kernel``): a group's bonds in structure of
arrays, so that the arithmetic of the kinematics, the linear law and the conjugate loads runs
in SIMD lanes (AVX2/AVX-512 where the CPU has them).

A group of GROUP bonds goes through four loops (``kernel._group``):

1. ``gather`` (scalar): the particles' positions and orientations and the bond's hot
   reference and stiffnesses into the rows of a scratch block;
2. ``elastic_stage`` (vector): the measures (``geometry.kinematics``' own functions:
   ``lever_geometry`` and the rotation log by its series ``log_series``, every bond's usual
   rotation) and the linear law's loads, κ's magnitudes and the elastic energy;
3. the law loop (scalar, ``kernel``): the criterion, damage, plasticity, failure, the
   dashpots, the records; a bond whose rotation is beyond the series gets its exact log
   there (``redo_rotation``);
4. ``loads_stage`` (vector): the particle loads (the conjugate and dashpot loads of
   ``geometry``, fused) into the block, then into ``bload`` (``store_loads``) or, on one
   thread, added to the particles at once (``add_loads``).

Every value is computed by the same operations in the same order as a scalar pass would (the
helpers of ``geometry`` are inlined in both): SIMD lanes round as scalar code does, so the
stages change no bit (the digest tests hold it), and the bits are those of any CPU.

The scratch block is one flat array of NROW rows of GROUP values, row r at r * GROUP, so that
the vectoriser sees rows a constant distance apart (no alias checks) — and the kernels use
``error_model="numpy"`` because Python's error model tests each division for a zero divisor,
a branch that stops vectorisation (a zero divisor needs coincident centres, which the health
checks report as a blow-up).
"""

from __future__ import annotations

import math

from numba import njit

from ...kernel_cache import keyed
from . import layout as L
from .geometry import (
    _cross,
    lever_geometry,
    log_series,
    relative_quaternion,
    relative_rotation,
)
from .table import J_P1, J_P2

GROUP = 64  # bonds per group of the parallel pass (fixed: not per thread)
SERIES_SN = 1e-3  # |v| of the relative quaternion below which its log is the series
# (``geometry.relative_rotation``: θ < 2e-3)

# scratch rows: gathered inputs
X1 = 0  # centre of particle 1 (3) [m]
X2 = 3
Q1 = 6  # orientations (4)
Q2 = 10
RF = 14  # the hot reference (``layout``: R_D0 .. R_C + 3, 13 rows)
KS = 27  # the stiffnesses k_n, k_t, k_b, k_tw (P_KN .. P_KTW)
# measures (``geometry.kinematics``)
U = 31  # u (3) [-]
D = 34  # d [m]
R1 = 35  # lever arms r1, r2 (3) [m]
R2 = 38
DT = 41  # δt (3) [m]
S = 44  # s = u·(I2 - I1) [m]
PHI = 45  # φ (3) [rad]
TH = 48  # θ = |φ| [rad]
CC = 49  # c(θ) of the Jacobians [-]
SN = 50  # |v| of the relative quaternion (>= SERIES_SN: the law loop redoes φ)
DN = 51  # δn [m]
PT = 52  # twist φ_t [rad]
PB = 53  # bending φ_b (3) [rad]
# the loads (the linear law's, then the law loop's) and their dashpot parts
N = 56  # N [N]
T = 57  # T (3) [N]
MB = 60  # M_b (3) [N m]
MT = 63  # M_t [N m]
TM = 64  # |T| [N]
BM = 65  # |M_b| [N m]
E0 = 66  # ½k_n δn² + ½k_t|δt|² + ½k_b|φ_b|² + ½k_tw φ_t² [J]
Y = 67  # dashpot loads y_n, y_t (3), y_φ (3) (``geometry``; 0 without dashpots)
H = 74  # the plastic frame's torque on both particles (3) [N m] (``kernel``)
ACT = 77  # 0: no loads (broken); 1: loads; 2: loads plus H
F = 78  # the loads F1 (3) [N], τ1 (3), τ2 (3) [N m] (``layout``'s ``bload`` row)
NROW = 87


@njit(cache=True, inline="always", error_model="numpy")
def elastic_terms(dn, dtx, dty, dtz, px, py, pz, ux, uy, uz, kn, kt, kb, ktw):
    """(φ_t, φ_b (3), N, T (3), M_b (3), M_t, |T|, |M_b|, U) of the linear law (issue 33:
    N = k_n δn, T = k_t δt, M_b = k_b φ_b, M_t = k_tw φ_t; U its energy [J])."""
    pt = px * ux + py * uy + pz * uz
    pbx, pby, pbz = px - pt * ux, py - pt * uy, pz - pt * uz
    tx, ty, tz = kt * dtx, kt * dty, kt * dtz
    bx, by, bz = kb * pbx, kb * pby, kb * pbz
    e0 = 0.5 * (kn * dn * dn + kt * (dtx * dtx + dty * dty + dtz * dtz)
                + kb * (pbx * pbx + pby * pby + pbz * pbz) + ktw * pt * pt)
    return (pt, pbx, pby, pbz, kn * dn, tx, ty, tz, bx, by, bz, ktw * pt,
            math.sqrt(tx * tx + ty * ty + tz * tz), math.sqrt(bx * bx + by * by + bz * bz),
            e0)


@njit(cache=True, inline="always", error_model="numpy")
def put_elastic(w, k, dn, dtx, dty, dtz, px, py, pz, ux, uy, uz, kn, kt, kb, ktw):
    """``elastic_terms`` into column k of the scratch block w."""
    (pt, pbx, pby, pbz, n_, tx, ty, tz, bx, by, bz, mt, tm, bm, e0) = elastic_terms(
        dn, dtx, dty, dtz, px, py, pz, ux, uy, uz, kn, kt, kb, ktw)
    g = GROUP
    w[PT * g + k] = pt
    w[PB * g + k] = pbx
    w[(PB + 1) * g + k] = pby
    w[(PB + 2) * g + k] = pbz
    w[N * g + k] = n_
    w[T * g + k] = tx
    w[(T + 1) * g + k] = ty
    w[(T + 2) * g + k] = tz
    w[MB * g + k] = bx
    w[(MB + 1) * g + k] = by
    w[(MB + 2) * g + k] = bz
    w[MT * g + k] = mt
    w[TM * g + k] = tm
    w[BM * g + k] = bm
    w[E0 * g + k] = e0


@keyed
@njit(cache=True, error_model="numpy")
def gather(lo, m, bij, x, q, rec, w):
    """Bonds lo .. lo + m - 1: their particles' state and hot reference into w (module doc).
    ``bij``: the particles' rows (``table``: J_P1, J_P2)."""
    g = GROUP
    for k in range(m):
        b = lo + k
        i = bij[b, J_P1]
        j = bij[b, J_P2]
        w[X1 * g + k] = x[i, 0]  # (written out: inner loops cost here)
        w[(X1 + 1) * g + k] = x[i, 1]
        w[(X1 + 2) * g + k] = x[i, 2]
        w[X2 * g + k] = x[j, 0]
        w[(X2 + 1) * g + k] = x[j, 1]
        w[(X2 + 2) * g + k] = x[j, 2]
        w[Q1 * g + k] = q[i, 0]
        w[(Q1 + 1) * g + k] = q[i, 1]
        w[(Q1 + 2) * g + k] = q[i, 2]
        w[(Q1 + 3) * g + k] = q[i, 3]
        w[Q2 * g + k] = q[j, 0]
        w[(Q2 + 1) * g + k] = q[j, 1]
        w[(Q2 + 2) * g + k] = q[j, 2]
        w[(Q2 + 3) * g + k] = q[j, 3]
        o = L.REF
        w[(RF + 0) * g + k] = rec[b, o]
        w[(RF + 1) * g + k] = rec[b, o + 1]
        w[(RF + 2) * g + k] = rec[b, o + 2]
        w[(RF + 3) * g + k] = rec[b, o + 3]
        w[(RF + 4) * g + k] = rec[b, o + 4]
        w[(RF + 5) * g + k] = rec[b, o + 5]
        w[(RF + 6) * g + k] = rec[b, o + 6]
        w[(RF + 7) * g + k] = rec[b, o + 7]
        w[(RF + 8) * g + k] = rec[b, o + 8]
        w[(RF + 9) * g + k] = rec[b, o + 9]
        w[(RF + 10) * g + k] = rec[b, o + 10]
        w[(RF + 11) * g + k] = rec[b, o + 11]
        w[(RF + 12) * g + k] = rec[b, o + 12]
        o = L.PAR + L.P_KN
        w[KS * g + k] = rec[b, o]
        w[(KS + 1) * g + k] = rec[b, o + 1]
        w[(KS + 2) * g + k] = rec[b, o + 2]
        w[(KS + 3) * g + k] = rec[b, o + 3]


@keyed
@njit(cache=True, error_model="numpy")
def elastic_stage(m, w):
    """The measures and the linear law of the m gathered bonds (module doc): those of
    ``geometry.kinematics`` (its ``lever_geometry`` and, for the rotation, the series
    ``log_series`` of ``relative_rotation``: SN tells the law loop where it does not hold),
    then ``elastic_terms``."""
    g = GROUP
    for k in range(m):
        (ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y, r2z, dtx, dty, dtz, s) = lever_geometry(
            w[X1 * g + k], w[(X1 + 1) * g + k], w[(X1 + 2) * g + k], w[X2 * g + k],
            w[(X2 + 1) * g + k], w[(X2 + 2) * g + k], w[Q1 * g + k], w[(Q1 + 1) * g + k],
            w[(Q1 + 2) * g + k], w[(Q1 + 3) * g + k], w[Q2 * g + k], w[(Q2 + 1) * g + k],
            w[(Q2 + 2) * g + k], w[(Q2 + 3) * g + k], w[(RF + L.R_L1) * g + k],
            w[(RF + L.R_L2) * g + k], w[(RF + L.R_B1) * g + k], w[(RF + L.R_B1 + 1) * g + k],
            w[(RF + L.R_B1 + 2) * g + k], w[(RF + L.R_B2) * g + k],
            w[(RF + L.R_B2 + 1) * g + k], w[(RF + L.R_B2 + 2) * g + k])
        rw, rx, ry, rz = relative_quaternion(
            w[Q1 * g + k], w[(Q1 + 1) * g + k], w[(Q1 + 2) * g + k], w[(Q1 + 3) * g + k],
            w[Q2 * g + k], w[(Q2 + 1) * g + k], w[(Q2 + 2) * g + k], w[(Q2 + 3) * g + k],
            w[(RF + L.R_C) * g + k], w[(RF + L.R_C + 1) * g + k], w[(RF + L.R_C + 2) * g + k],
            w[(RF + L.R_C + 3) * g + k])
        sn2 = rx * rx + ry * ry + rz * rz
        sn = math.sqrt(sn2)
        px, py, pz, theta, cc = log_series(rw, rx, ry, rz, sn2, sn)
        dn = d - w[(RF + L.R_D0) * g + k]
        w[U * g + k] = ux
        w[(U + 1) * g + k] = uy
        w[(U + 2) * g + k] = uz
        w[D * g + k] = d
        w[R1 * g + k] = r1x
        w[(R1 + 1) * g + k] = r1y
        w[(R1 + 2) * g + k] = r1z
        w[R2 * g + k] = r2x
        w[(R2 + 1) * g + k] = r2y
        w[(R2 + 2) * g + k] = r2z
        w[DT * g + k] = dtx
        w[(DT + 1) * g + k] = dty
        w[(DT + 2) * g + k] = dtz
        w[S * g + k] = s
        w[PHI * g + k] = px
        w[(PHI + 1) * g + k] = py
        w[(PHI + 2) * g + k] = pz
        w[TH * g + k] = theta
        w[CC * g + k] = cc
        w[SN * g + k] = sn
        w[DN * g + k] = dn
        put_elastic(w, k, dn, dtx, dty, dtz, px, py, pz, ux, uy, uz, w[KS * g + k],
                    w[(KS + 1) * g + k], w[(KS + 2) * g + k], w[(KS + 3) * g + k])
        w[Y * g + k] = 0.0  # (no inner loop: it would stop the vectoriser)
        w[(Y + 1) * g + k] = 0.0
        w[(Y + 2) * g + k] = 0.0
        w[(Y + 3) * g + k] = 0.0
        w[(Y + 4) * g + k] = 0.0
        w[(Y + 5) * g + k] = 0.0
        w[(Y + 6) * g + k] = 0.0


@keyed
@njit(cache=True, error_model="numpy")
def redo_rotation(w, k, q, i, j, rec, b):
    """Bond b (column k) rotated beyond the series: its exact φ, θ, c(θ)
    (``geometry.relative_rotation``) and its linear law again."""
    g = GROUP
    o = L.REF
    px, py, pz, theta, cc = relative_rotation(
        q[i, 0], q[i, 1], q[i, 2], q[i, 3], q[j, 0], q[j, 1], q[j, 2], q[j, 3],
        rec[b, o + L.R_C], rec[b, o + L.R_C + 1], rec[b, o + L.R_C + 2], rec[b, o + L.R_C + 3])
    w[PHI * g + k] = px
    w[(PHI + 1) * g + k] = py
    w[(PHI + 2) * g + k] = pz
    w[TH * g + k] = theta
    w[CC * g + k] = cc
    put_elastic(w, k, w[DN * g + k], w[DT * g + k], w[(DT + 1) * g + k], w[(DT + 2) * g + k],
                px, py, pz, w[U * g + k], w[(U + 1) * g + k], w[(U + 2) * g + k],
                w[KS * g + k], w[(KS + 1) * g + k], w[(KS + 2) * g + k], w[(KS + 3) * g + k])


@keyed
@njit(cache=True, error_model="numpy")
def loads_stage(m, w):
    """The particle loads of the group's bonds into the block's rows F: the conjugate
    loads of (N, T, M_b, M_t) (``geometry.conjugate_loads``) plus those of the dashpot loads
    (y_n, y_t, y_φ) (``geometry.dashpot_particle_loads``), fused, the shared cross products
    once: (F1, τ1, τ2; F2 = -F1) with A = g + y_φ + c φ×(φ×(g + y_φ)), g = M_b + M_t u,
    B = ½ φ × g, T' = T + P y_t: τ1 = r1 × T' + ½ δt × y_t - A - B,
    τ2 = -r2 × T' + ½ δt × y_t + A - B; plus the plastic frame's torque H on both where ACT
    is 2, zero where ACT is 0. (Written out, not a call: numba inlines no call of this many
    arguments, and a call stops the vectoriser.)"""
    g = GROUP
    for k in range(m):
        N_ = w[N * g + k]
        tx, ty, tz = w[T * g + k], w[(T + 1) * g + k], w[(T + 2) * g + k]
        bx, by, bz = w[MB * g + k], w[(MB + 1) * g + k], w[(MB + 2) * g + k]
        mt = w[MT * g + k]
        yn = w[Y * g + k]
        ytx, yty, ytz = w[(Y + 1) * g + k], w[(Y + 2) * g + k], w[(Y + 3) * g + k]
        yfx, yfy, yfz = w[(Y + 4) * g + k], w[(Y + 5) * g + k], w[(Y + 6) * g + k]
        ux, uy, uz = w[U * g + k], w[(U + 1) * g + k], w[(U + 2) * g + k]
        d = w[D * g + k]
        r1x, r1y, r1z = w[R1 * g + k], w[(R1 + 1) * g + k], w[(R1 + 2) * g + k]
        r2x, r2y, r2z = w[R2 * g + k], w[(R2 + 1) * g + k], w[(R2 + 2) * g + k]
        dtx, dty, dtz = w[DT * g + k], w[(DT + 1) * g + k], w[(DT + 2) * g + k]
        s = w[S * g + k]
        px, py, pz = w[PHI * g + k], w[(PHI + 1) * g + k], w[(PHI + 2) * g + k]
        cc = w[CC * g + k]
        pt = px * ux + py * uy + pz * uz
        pbx, pby, pbz = px - pt * ux, py - pt * uy, pz - pt * uz
        yu = ytx * ux + yty * uy + ytz * uz
        Tx, Ty, Tz = tx + ytx - yu * ux, ty + yty - yu * uy, tz + ytz - yu * uz  # T + P y_t
        a = 1.0 - s / d
        inv_d = 1.0 / d
        e = yu * inv_d
        f1x = (N_ + yn) * ux + a * Tx - e * dtx + (mt * pbx - pt * bx) * inv_d
        f1y = (N_ + yn) * uy + a * Ty - e * dty + (mt * pby - pt * by) * inv_d
        f1z = (N_ + yn) * uz + a * Tz - e * dtz + (mt * pbz - pt * bz) * inv_d
        gx, gy, gz = bx + mt * ux, by + mt * uy, bz + mt * uz
        hx, hy, hz = gx + yfx, gy + yfy, gz + yfz
        ax, ay, az = _cross(px, py, pz, hx, hy, hz)
        ax, ay, az = _cross(px, py, pz, ax, ay, az)
        Ax, Ay, Az = hx + cc * ax, hy + cc * ay, hz + cc * az
        Bx, By, Bz = _cross(px, py, pz, gx, gy, gz)
        Bx, By, Bz = 0.5 * Bx, 0.5 * By, 0.5 * Bz
        sx, sy, sz = _cross(dtx, dty, dtz, ytx, yty, ytz)
        sx, sy, sz = 0.5 * sx - Bx, 0.5 * sy - By, 0.5 * sz - Bz
        c1x, c1y, c1z = _cross(r1x, r1y, r1z, Tx, Ty, Tz)
        c2x, c2y, c2z = _cross(r2x, r2y, r2z, Tx, Ty, Tz)
        a1x, a1y, a1z = c1x + sx - Ax, c1y + sy - Ay, c1z + sz - Az
        a2x, a2y, a2z = sx - c2x + Ax, sy - c2y + Ay, sz - c2z + Az
        act = w[ACT * g + k]
        if act == 2.0:
            hx, hy, hz = w[H * g + k], w[(H + 1) * g + k], w[(H + 2) * g + k]
            a1x, a1y, a1z = a1x + hx, a1y + hy, a1z + hz
            a2x, a2y, a2z = a2x + hx, a2y + hy, a2z + hz
        if act == 0.0:
            f1x = f1y = f1z = a1x = a1y = a1z = a2x = a2y = a2z = 0.0
        w[F * g + k] = f1x  # (into the block: stores to ``bload`` would need alias checks)
        w[(F + 1) * g + k] = f1y
        w[(F + 2) * g + k] = f1z
        w[(F + 3) * g + k] = a1x
        w[(F + 4) * g + k] = a1y
        w[(F + 5) * g + k] = a1z
        w[(F + 6) * g + k] = a2x
        w[(F + 7) * g + k] = a2y
        w[(F + 8) * g + k] = a2z


@keyed
@njit(cache=True, error_model="numpy")
def store_loads(lo, m, w, bload):
    """The group's particle loads from the block into their rows of ``bload`` (the parallel
    pass: each particle sums its rows later, ``kernel.bond_loads``)."""
    g = GROUP
    for k in range(m):
        b = lo + k
        for c in range(L.NLOAD):
            bload[b, c] = w[(F + c) * g + k]


@keyed
@njit(cache=True, error_model="numpy")
def add_loads(lo, m, w, bij, force, torque):
    """The group's particle loads from the block added straight to ``force`` and ``torque``
    (the one-thread pass), bond after bond: each particle receives its bonds' loads in
    increasing bond index, with the operations of ``kernel.bond_loads`` (+F1 on particle 1,
    -F1 on particle 2, each its torque), from the same start (0.0), so the same bits as the
    rows summed later; no row is written and read back."""
    g = GROUP
    for k in range(m):
        i = bij[lo + k, J_P1]
        j = bij[lo + k, J_P2]
        fx, fy, fz = w[F * g + k], w[(F + 1) * g + k], w[(F + 2) * g + k]
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        torque[i, 0] += w[(F + 3) * g + k]
        torque[i, 1] += w[(F + 4) * g + k]
        torque[i, 2] += w[(F + 5) * g + k]
        force[j, 0] -= fx
        force[j, 1] -= fy
        force[j, 2] -= fz
        torque[j, 0] += w[(F + 6) * g + k]
        torque[j, 1] += w[(F + 7) * g + k]
        torque[j, 2] += w[(F + 8) * g + k]
