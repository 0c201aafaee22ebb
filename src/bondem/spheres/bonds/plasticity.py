"""Plastic flow of the 3D bond (``bondem.bonds.inelastic``'s return mapping on the four
magnitudes N, |T|, |M_b|, M_t, the vectors returned radially), with its plastic vectors
δt^p and φ_b^p stored by their components in the bond's mid frame, which turns with the
pair (``mid_frame``) and is the same for either label order."""

from __future__ import annotations

import math

from numba import njit

from ...bonds.criteria import kappa_terms4
from ...bonds.inelastic import plastic_return4
from ...kernel_cache import keyed
from ..quaternion import qmul, qrotate
from . import layout as L

A_EI = 1  # the row of ``bacc`` (kernel) with the damage's or plastic flow's dissipation [J]


@keyed
@njit(cache=True, inline="always")
def mid_frame(q, i, j, rec, b, px, py, pz):
    """The bond's mid frame e = exp(φ/2) ⊗ Δq2 (Δq2 = q2 ⊗ q2⁰*): co-rotating with the pair
    (a rigid rotation turns it with the pair) and the same for either label order (exp(-φ/2)
    ⊗ Δq1 = e). Plastic vectors are stored by their components in it."""
    o = L.REF + L.R_Q2
    dw, dx, dy, dz = qmul(q[j, 0], q[j, 1], q[j, 2], q[j, 3], rec[b, o], -rec[b, o + 1],
                          -rec[b, o + 2], -rec[b, o + 3])
    th = math.sqrt(px * px + py * py + pz * pz)
    if th > 0.0:
        k = math.sin(0.5 * th) / th
        hw, hx, hy, hz = math.cos(0.5 * th), k * px, k * py, k * pz
    else:
        hw, hx, hy, hz = 1.0, 0.0, 0.0, 0.0
    return qmul(hw, hx, hy, hz, dw, dx, dy, dz)


@keyed
@njit(cache=True, inline="always")
def plastic_flow(b, bst, rec, kind, kn, kt, kb, ktw, dn, tx, ty, tz, bx, by, bz, pt, ux, uy, uz,
             ew, ex, ey, ez, commit, bacc):
    """Plastic flow of bond b (``bondem.bonds.inelastic``, associated flow on the magnitudes
    N, |T|, |M_b|, M_t, the vectors returned radially): the trial loads from the elastic
    measures less the plastic ones (δt^p, φ_b^p stored by their components in the mid frame
    (ew, ex, ey, ez), projected ⟂ u), the admissible loads, and with ``commit`` the plastic
    increments, their dissipation in bacc[A_EI, b] and the accumulated measure. Returns
    (N, T (3), M_b (3), M_t, κ, tn, tt, tb, tw, broken, flowed, w_t (3), w_b (3)), w_t and
    w_b the world plastic vectors δt^p, φ_b^p after the step (T ∥ δt - w_t, M_b ∥ φ_b - w_b:
    the caller adds their frame's torque, ``kernel._group``)."""
    q = 1.0 + rec[b, L.PAR + L.P_HARD] * bst[L.S_P, b]
    fn = q * rec[b, L.PAR + L.P_FN]
    fc = q * rec[b, L.PAR + L.P_FC]
    ft = q * rec[b, L.PAR + L.P_FT]
    mb = q * rec[b, L.PAR + L.P_MB]
    mt = q * rec[b, L.PAR + L.P_MT]
    wx, wy, wz = qrotate(ew, ex, ey, ez, bst[L.S_DPT, b], bst[L.S_DPT + 1, b],
                         bst[L.S_DPT + 2, b])
    a = wx * ux + wy * uy + wz * uz
    ptx, pty, ptz = wx - a * ux, wy - a * uy, wz - a * uz
    Tx, Ty, Tz = kt * (tx - ptx), kt * (ty - pty), kt * (tz - ptz)
    wx, wy, wz = qrotate(ew, ex, ey, ez, bst[L.S_DPB, b], bst[L.S_DPB + 1, b],
                         bst[L.S_DPB + 2, b])
    a = wx * ux + wy * uy + wz * uz
    pbx, pby, pbz = wx - a * ux, wy - a * uy, wz - a * uz
    Bx, By, Bz = kb * (bx - pbx), kb * (by - pby), kb * (bz - pbz)
    Ntr = kn * (dn - bst[L.S_DPN, b])
    Wtr = ktw * (pt - bst[L.S_DPW, b])
    Ttr = math.sqrt(Tx * Tx + Ty * Ty + Tz * Tz)
    Btr = math.sqrt(Bx * Bx + By * By + Bz * Bz)
    kap, tn, tt, tb, tw = kappa_terms4(kind, Ntr, Ttr, Btr, Wtr, fn, fc, ft, mb, mt, 0.0)
    if kap <= 0.0:
        return (Ntr, Tx, Ty, Tz, Bx, By, Bz, Wtr, kap, tn, tt, tb, tw, False, False, ptx, pty,
                ptz, pbx, pby, pbz)
    N, Tm, Bm, W = plastic_return4(kind, Ntr, Ttr, Btr, Wtr, kn, kt, kb, ktw, fn, fc, ft, mb, mt)
    st = Tm / Ttr if Ttr > 0.0 else 0.0
    sb = Bm / Btr if Btr > 0.0 else 0.0
    if not commit:
        return (N, st * Tx, st * Ty, st * Tz, sb * Bx, sb * By, sb * Bz, W, kap, tn, tt, tb,
                tw, False, False, ptx, pty, ptz, pbx, pby, pbz)
    # the increments (trial - admissible) / stiffness, world vectors into the mid frame
    dpn = (Ntr - N) / kn
    dpw = (Wtr - W) / ktw if ktw > 0.0 else 0.0
    ctx = (1.0 - st) / kt if kt > 0.0 else 0.0
    cbx = (1.0 - sb) / kb if kb > 0.0 else 0.0
    gx, gy, gz = qrotate(ew, -ex, -ey, -ez, ctx * Tx, ctx * Ty, ctx * Tz)
    hx, hy, hz = qrotate(ew, -ex, -ey, -ez, cbx * Bx, cbx * By, cbx * Bz)
    bst[L.S_DPN, b] += dpn
    bst[L.S_DPW, b] += dpw
    bst[L.S_DPT, b] += gx
    bst[L.S_DPT + 1, b] += gy
    bst[L.S_DPT + 2, b] += gz
    bst[L.S_DPB, b] += hx
    bst[L.S_DPB + 1, b] += hy
    bst[L.S_DPB + 2, b] += hz
    dt_ = ctx * Ttr
    db_ = cbx * Btr
    # the dissipation: the admissible loads times the plastic increments (as 2D)
    bacc[A_EI, b] = N * dpn + Tm * dt_ + Bm * db_ + W * dpw
    dp = 0.0
    if fn < math.inf and N >= 0.0:
        dp += abs(dpn) * kn / rec[b, L.PAR + L.P_FN]
    if fc < math.inf and N < 0.0:
        dp += abs(dpn) * kn / rec[b, L.PAR + L.P_FC]
    if ft < math.inf:
        dp += dt_ * kt / rec[b, L.PAR + L.P_FT]
    if mb < math.inf:
        dp += db_ * kb / rec[b, L.PAR + L.P_MB]
    if mt < math.inf:
        dp += abs(dpw) * ktw / rec[b, L.PAR + L.P_MT]
    bst[L.S_P, b] += dp
    broken = bst[L.S_P, b] >= rec[b, L.PAR + L.P_PULT]
    return (N, st * Tx, st * Ty, st * Tz, sb * Bx, sb * By, sb * Bz, W, 0.0, tn, tt, tb, tw,
            broken, True, ptx + ctx * Tx, pty + ctx * Ty, ptz + ctx * Tz, pbx + cbx * Bx,
            pby + cbx * By, pbz + cbx * Bz)
