"""The compiled bond pass: kinematics (eqs. 4-6), cohesion law ψ (eq. 7), criterion κ (eq. 8),
damage / plasticity, break hand-over to the contact law, and the break log.

Bonds are evaluated before the pair contacts of the same step: a bond that breaks clears its
pair's flag in the contact list, so the contact law acts on that pair in the very same step.
The loop runs serially in bond order, so the result is bitwise independent of threads.
"""

from __future__ import annotations

import math

from numba import njit

from ..cell import CV_L, CV_VIRB, NO_SHIFT, image_code
from ..contact.normal import elastic_normal_energy
from ..contact.pair import BONDED, C_KN, H_BOND, H_FD, contact_reach
from ..kernel_cache import keyed
from ..trig import cos_sin_all
from . import layout as L
from .conjugates import conjugate_loads, conjugate_rates, lever_factor
from .criteria import MODE_NONE, failure_mode, inverse_strength, kappa_terms, kappa_terms_inv
from .inelastic import (
    BRITTLE,
    PLASTIC,
    damage_from_memory,
    damage_load_factor,
    plastic_return,
)

# The bond pass reads, per bond and per step, a hot copy of what it needs: ``bhot`` (float64,
# NHOT columns: the reference state, then the law's and criterion's parameters) and ``bij``
# (int64: the internal positions of both particles and the law code). Read from ``bint``,
# ``bref``, ``bpar`` and ``pos_of_id`` it was 224 B in three tables plus two lookups per bond;
# the copy is 160 B in two. ``bint`` / ``bref`` / ``bpar`` stay the record (checkpoints, the
# user's arrays): the copy is rebuilt at each run entry (``hot_table``), its positions at
# each list rebuild (``mark_bonds``), and the kernel updates both at a break or a re-bond.
# In a periodic cell J_IMG is the image code of particle 2 (``bondem.cell``): the bond acts
# between x1 and x2 + h s, the minimum image, set with the positions.
HOT_REF = 0  # columns HOT_REF + R_*: bref[:, :NREF]
HOT_PAR = L.NREF  # columns HOT_PAR + P_*: bpar[:, :P_MC + 1], the strengths P_FN..P_MC
# as their inverses (``inverse_strength``: the brittle criterion multiplies, see
# ``kappa_terms_inv``); damage and plasticity read the strengths from ``bpar``
NHOT = L.NREF + L.P_MC + 1
J_P1 = 0  # internal position of body 1
J_P2 = 1
J_LAW = 2  # -1: broken; else inelastic kind * 16 + criterion kind
J_IMG = 3  # image code of body 2 (NO_SHIFT outside a periodic cell)
NBIJ = 4


@keyed
@njit(cache=True)
def _hot_row(b, bint, bref, bpar, bhot, bij):
    for c in range(L.NREF):
        bhot[b, HOT_REF + c] = bref[b, c]
    for c in range(L.P_FN):
        bhot[b, HOT_PAR + c] = bpar[b, c]
    for c in range(L.P_FN, L.P_MC + 1):
        bhot[b, HOT_PAR + c] = inverse_strength(bpar[b, c])
    if bint[b, L.I_INTACT] == 1:
        bij[b, J_LAW] = bint[b, L.I_INELASTIC] * 16 + bint[b, L.I_CRIT]
    else:
        bij[b, J_LAW] = -1


@keyed
@njit(cache=True)
def hot_table(bint, bref, bpar, pos_of_id, bhot, bij, x, cellv):
    """Fill the hot copy of every bond (see NHOT) from the record and ``pos_of_id``."""
    for b in range(bint.shape[0]):
        _hot_row(b, bint, bref, bpar, bhot, bij)
        bij[b, J_P1] = pos_of_id[bint[b, L.I_ID1]]
        bij[b, J_P2] = pos_of_id[bint[b, L.I_ID2]]
    bond_images(bij, x, cellv)


@keyed
@njit(cache=True)
def bond_images(bij, x, cellv):
    """The image code of each bond's second particle: its minimum image (a bond is far
    shorter than the cell), NO_SHIFT without a periodic cell."""
    periodic = cellv.shape[0] > 0
    for b in range(bij.shape[0]):
        if periodic:
            i, j = bij[b, J_P1], bij[b, J_P2]
            bij[b, J_IMG] = image_code(cellv, x[i, 0] - x[j, 0], x[i, 1] - x[j, 1])
        else:
            bij[b, J_IMG] = NO_SHIFT


@keyed
@njit(cache=True, inline="always")
def _rot(c, s, bx, by):
    return c * bx - s * by, s * bx + c * by


@keyed
@njit(cache=True)
def set_reference(b, i, j, x, theta, radius, bint, bref, ox=0.0, oy=0.0):
    """Take the current configuration as the bond's reference (unstressed) state.

    The cohesion point is on the line of centres, where the two disks touch (middle of the
    overlap, or of the gap for a bond across an interposed binder); I1 and I2 coincide there.
    (ox, oy) [m]: the image shift h s of particle j in a periodic cell.
    """
    xj, yj = x[j, 0] + ox, x[j, 1] + oy
    dx = x[i, 0] - xj
    dy = x[i, 1] - yj
    d = math.sqrt(dx * dx + dy * dy)
    nx, ny = dx / d, dy / d
    # point at distance R1 + (d - R1 - R2)/2 from C1 towards C2
    a1 = radius[i] + 0.5 * (d - radius[i] - radius[j])
    px = x[i, 0] - a1 * nx
    py = x[i, 1] - a1 * ny
    c1, s1 = math.cos(theta[i]), math.sin(theta[i])
    c2, s2 = math.cos(theta[j]), math.sin(theta[j])
    bref[b, L.R_B1X], bref[b, L.R_B1Y] = _rot(c1, -s1, px - x[i, 0], py - x[i, 1])
    bref[b, L.R_B2X], bref[b, L.R_B2Y] = _rot(c2, -s2, px - xj, py - yj)
    bref[b, L.R_D0] = d
    bref[b, L.R_TH1] = theta[i]
    bref[b, L.R_TH2] = theta[j]
    bint[b, L.I_INTACT] = 1
    bint[b, L.I_MODE] = MODE_NONE


@keyed
@njit(cache=True)
def broken_offset(r1, r2, d0):
    """Reference overlap [m] of the contact that replaces a broken bond made at distance d0:
    the contact law then measures from where the bond stood (no force jump at failure); a
    bond made across a gap hands over to an ordinary contact (0)."""
    return max(0.0, r1 + r2 - d0)


@keyed
@njit(cache=True)
def handover_energy(law, c, r1, r2, d0, d):
    """Elastic energy [J] of the contact that replaces a bond broken at centre distance d,
    with the coefficients ``c`` of its contact law (its tangential spring starts at 0)."""
    ov = contact_reach(r1, r2, broken_offset(r1, r2, d0)) - d
    if ov <= 0.0:
        return 0.0
    return elastic_normal_energy(law, c[C_KN], ov, r1 * r2 / (r1 + r2))


@keyed
@njit(cache=True)
def mark_bonds(bint, bref, radius, pos_of_id, start, partner, hist, bij, x, cellv):
    """After a list rebuild: find each bond's row in the list (the lower particle's row, or
    across a periodic boundary the other's); flag the intact ones so the contact law skips
    them; refresh the internal positions and images of the hot copy."""
    npair = start[pos_of_id.shape[0]] if pos_of_id.shape[0] > 0 else 0
    for k in range(npair):
        hist[k, H_BOND] = 0.0
    for b in range(bint.shape[0]):
        i = pos_of_id[bint[b, L.I_ID1]]
        j = pos_of_id[bint[b, L.I_ID2]]
        bij[b, J_P1] = i
        bij[b, J_P2] = j
        lo, hi = (i, j) if i < j else (j, i)
        slot = -1
        for k in range(start[lo], start[lo + 1]):
            if partner[k] == hi:
                slot = k
                break
        if slot < 0 and cellv.shape[0] > 0:
            for k in range(start[hi], start[hi + 1]):
                if partner[k] == lo:
                    slot = k
                    break
        bint[b, L.I_SLOT] = slot
        if slot >= 0:
            hist[slot, H_BOND] = BONDED if bint[b, L.I_INTACT] == 1 else broken_offset(
                radius[i], radius[j], bref[b, L.R_D0])
    bond_images(bij, x, cellv)


@keyed
@njit(cache=True)
def bond_pass(x, v, theta, omega, force, torque, radius, bhot, bij, bint, bref, bpar, bst,
              hist, dt, step, log, info, benergy, cs, record, law, coef, mat, commit, cellv,
              img):
    """Bond forces of one step, or of a probe (``dt`` = 0: nothing is dissipated).

    ``cellv``, ``img``: the periodic cell (``bondem.cell``; empty without one): particle 2
    acts from its image x2 + img[code], the relative velocity has the affine part L d
    (SLLOD), and the bonds' virial Σ f1 ⊗ (x2 + h s - x1) goes to cellv[CV_VIRB:].

    ``commit``: apply the irreversible part — failure (break, hand-over, log), damage and
    plastic flow, re-bonding — at this state (every step does; a probe does only when asked,
    ``Simulation.compute_forces(failure=True)``); a probe without it breaks nothing.

    ``law``, ``coef``, ``mat``: the contact law that takes a broken pair over (its elastic
    energy at the hand-over is not released: see ``handover_energy``).

    ``record``: store δn, δt, θ, κ and the forces of brittle bonds in ``bst`` (the last step
    of a chunk, a break, a probe); a brittle bond needs no state between steps, and not
    writing 10 numbers per bond per step is a third of the pass's memory traffic.

    info[0] counts the rows of ``log`` in use; a full log stops logging (the caller flushes it
    after every step chunk and sizes it so that this does not happen). ``cs`` (2, n) is scratch
    for the particles' cos θ and sin θ, computed once per step rather than twice per bond.
    """
    periodic = cellv.shape[0] > 0
    if periodic:
        for c in range(4):
            cellv[CV_VIRB + c] = 0.0
    if bint.shape[0] == 0:
        return
    cos_sin_all(theta, cs)
    vxx = vxy = vyx = vyy = 0.0
    # the dashpots' dissipation summed in a register, not in ``benergy`` at every bond (a
    # load-add-store chain through memory)
    e_dashpot = 0.0
    for b in range(bint.shape[0]):
        i = bij[b, J_P1]
        j = bij[b, J_P2]
        code = bij[b, J_LAW]
        ox = oy = 0.0
        if periodic:
            ox = img[bij[b, J_IMG], 0]
            oy = img[bij[b, J_IMG], 1]
        xj = x[j, 0] + ox
        yj = x[j, 1] + oy
        if code < 0:  # broken
            if bint[b, L.I_REBOND] == 1 and commit:
                dx = x[i, 0] - xj
                dy = x[i, 1] - yj
                if dx * dx + dy * dy < (radius[i] + radius[j]) ** 2:
                    set_reference(b, i, j, x, theta, radius, bint, bref, ox, oy)
                    _hot_row(b, bint, bref, bpar, bhot, bij)
                    for c in range(bst.shape[1]):
                        bst[b, c] = 0.0
                    if bint[b, L.I_SLOT] >= 0:
                        hist[bint[b, L.I_SLOT], H_BOND] = BONDED
            continue
        # --- kinematics, eqs. 4-6: n = C2C1 / |C2C1|, t = n rotated by +90°
        dx = x[i, 0] - xj
        dy = x[i, 1] - yj
        d = math.sqrt(dx * dx + dy * dy)
        inv_d = 1.0 / d
        nx, ny = dx * inv_d, dy * inv_d
        tx, ty = -ny, nx
        c1, s1 = cs[0, i], cs[1, i]
        c2, s2 = cs[0, j], cs[1, j]
        r1x, r1y = _rot(c1, s1, bhot[b, HOT_REF + L.R_B1X], bhot[b, HOT_REF + L.R_B1Y])  # C1->I1
        r2x, r2y = _rot(c2, s2, bhot[b, HOT_REF + L.R_B2X], bhot[b, HOT_REF + L.R_B2Y])  # C2->I2
        i1x, i1y = x[i, 0] + r1x, x[i, 1] + r1y
        i2x, i2y = xj + r2x, yj + r2y
        dn = d - bhot[b, HOT_REF + L.R_D0]
        dtt = (i2x - i1x) * tx + (i2y - i1y) * ty
        th = (theta[i] - bhot[b, HOT_REF + L.R_TH1]) - (theta[j] - bhot[b, HOT_REF + L.R_TH2])
        # --- cohesion law ψ (eq. 7): tension-positive conjugates N, T, W = M of δn, δt, θ
        kn, kt, kr = bhot[b, HOT_PAR + L.P_KN], bhot[b, HOT_PAR + L.P_KT], bhot[b, HOT_PAR + L.P_KR]
        kind = code & 15
        inel = code >> 4
        broken = False
        if inel == BRITTLE:
            N, T, W = kn * dn, kt * dtt, kr * th
            kap, tn, tt, tm = kappa_terms_inv(
                kind, N, T, W, bhot[b, HOT_PAR + L.P_FN], bhot[b, HOT_PAR + L.P_FC],
                bhot[b, HOT_PAR + L.P_FT], bhot[b, HOT_PAR + L.P_MC])
            broken = kap >= 0.0
            e_release = 0.0
            if broken:
                e_release = 0.5 * (kn * dn * dn + kt * dtt * dtt + kr * th * th)
        else:
            fn_c, fc_c = bpar[b, L.P_FN], bpar[b, L.P_FC]
            ft_c, m_c = bpar[b, L.P_FT], bpar[b, L.P_MC]
            if inel == PLASTIC:
                q = 1.0 + bpar[b, L.P_HARD] * bst[b, L.S_P]
                Ntr = kn * (dn - bst[b, L.S_DPN])
                Ttr = kt * (dtt - bst[b, L.S_DPT])
                Wtr = kr * (th - bst[b, L.S_DPR])
                kap, tn, tt, tm = kappa_terms(kind, Ntr, Ttr, Wtr, q * fn_c, q * fc_c, q * ft_c,
                                              q * m_c)
                N, T, W = Ntr, Ttr, Wtr
                if kap > 0.0:
                    N, T, W = plastic_return(kind, Ntr, Ttr, Wtr, kn, kt, kr, q * fn_c,
                                             q * fc_c, q * ft_c, q * m_c)
                if kap > 0.0 and commit:
                    dpn = (Ntr - N) / kn
                    dpt = (Ttr - T) / kt if kt > 0.0 else 0.0
                    dpr = (Wtr - W) / kr if kr > 0.0 else 0.0
                    bst[b, L.S_DPN] += dpn
                    bst[b, L.S_DPT] += dpt
                    bst[b, L.S_DPR] += dpr
                    benergy[L.B_PLASTIC] += N * dpn + T * dpt + W * dpr
                    dp = 0.0
                    if fn_c < math.inf and N >= 0.0:
                        dp += abs(dpn) * kn / fn_c
                    if fc_c < math.inf and N < 0.0:
                        dp += abs(dpn) * kn / fc_c
                    if ft_c < math.inf:
                        dp += abs(dpt) * kt / ft_c
                    if m_c < math.inf:
                        dp += abs(dpr) * kr / m_c
                    bst[b, L.S_P] += dp
                    broken = bst[b, L.S_P] >= bpar[b, L.P_PULT]
                    kap = 0.0
                e_release = 0.5 * (N * N / kn + (T * T / kt if kt > 0.0 else 0.0)
                                   + (W * W / kr if kr > 0.0 else 0.0))
            else:  # damage
                N0, T, W = kn * dn, kt * dtt, kr * th
                s = damage_load_factor(kind, N0, T, W, fn_c, fc_c, ft_c, m_c)
                if commit and s > bst[b, L.S_SMAX]:
                    bst[b, L.S_SMAX] = s
                eta = damage_from_memory(inel, bst[b, L.S_SMAX], bpar[b, L.P_SOFT])
                e0 = 0.5 * ((kn * dn * dn if dn > 0.0 else 0.0) + kt * dtt * dtt + kr * th * th)
                if commit and eta > bst[b, L.S_ETA]:
                    # dissipation E0 dη, E0 at mid-step (trapezoid with the last step's state)
                    dn0, dt0, th0 = bst[b, L.S_DN], bst[b, L.S_DT], bst[b, L.S_TH]
                    e_prev = 0.5 * ((kn * dn0 * dn0 if dn0 > 0.0 else 0.0) + kt * dt0 * dt0
                                    + kr * th0 * th0)
                    benergy[L.B_DAMAGE] += 0.5 * (e0 + e_prev) * (eta - bst[b, L.S_ETA])
                bst[b, L.S_ETA] = eta
                f = 1.0 - eta
                N = N0 * f if N0 > 0.0 else N0
                T *= f
                W *= f
                kap, tn, tt, tm = kappa_terms(kind, N0, kt * dtt, kr * th, fn_c, fc_c, ft_c, m_c)
                broken = eta >= 1.0
                e_release = 0.5 * (kn * dn * dn if dn < 0.0 else 0.0)  # compression: not damaged
        keep = record or broken or inel != BRITTLE
        if keep:
            bst[b, L.S_DN] = dn
            bst[b, L.S_DT] = dtt
            bst[b, L.S_TH] = th
            bst[b, L.S_KAPPA] = kap
            bst[b, L.S_KN] = tn
            bst[b, L.S_KT] = tt
            bst[b, L.S_KM] = tm
        if broken and commit:
            # failure: the pair becomes a frictional contact without cohesion, this step
            bint[b, L.I_INTACT] = 0
            bij[b, J_LAW] = -1
            mode = failure_mode(N, tn, tt, tm)
            bint[b, L.I_MODE] = mode
            if bint[b, L.I_SLOT] >= 0:
                hist[bint[b, L.I_SLOT], H_BOND] = broken_offset(radius[i], radius[j],
                                                                bref[b, L.R_D0])
                # the contact's dashpot did not act while the bond stood: its trapezoid
                # starts from 0 (a value from before the bond was made is stale)
                hist[bint[b, L.I_SLOT], H_FD] = 0.0
            # the bond's energy leaves the bond; what the contact stores at once stays stored
            # (a stiffer or softer contact makes this negative or larger: the force jump)
            benergy[L.B_BREAK] += e_release - handover_energy(
                law, coef[mat[i], mat[j]], radius[i], radius[j], bref[b, L.R_D0], d)
            bst[b, L.S_FN] = 0.0
            bst[b, L.S_FT] = 0.0
            bst[b, L.S_M] = 0.0
            row = info[0]
            if row < log.shape[0]:  # logged at the bond point, the middle of I1 and I2
                log[row, L.L_STEP] = step
                log[row, L.L_BOND] = b
                log[row, L.L_ID1] = bint[b, L.I_ID1]
                log[row, L.L_ID2] = bint[b, L.I_ID2]
                log[row, L.L_X] = 0.5 * (i1x + i2x)
                log[row, L.L_Y] = 0.5 * (i1y + i2y)
                log[row, L.L_MODE] = mode
                log[row, L.L_FN] = N
                log[row, L.L_FT] = T
                log[row, L.L_M] = W
                log[row, L.L_KN] = tn
                log[row, L.L_KT] = tt
                log[row, L.L_KM] = tm
                info[0] = row + 1
            continue
        # --- dashpots, then the loads on the particles: the work conjugates of (δn, δt, θ)
        # (conjugates.py), tension-positive N, T, M as the criteria read them
        g = lever_factor(nx, ny, d, r1x, r1y, r2x, r2y)
        cn = bhot[b, HOT_PAR + L.P_CN]
        ct = bhot[b, HOT_PAR + L.P_CT]
        cr = bhot[b, HOT_PAR + L.P_CR]
        if cn != 0.0 or ct != 0.0 or cr != 0.0:  # (bonds without dashpots skip the rates)
            v2x, v2y = v[j, 0], v[j, 1]
            if periodic:  # relative velocity v1 - v2 + L d: the affine field's part
                v2x -= cellv[CV_L] * dx + cellv[CV_L + 1] * dy
                v2y -= cellv[CV_L + 2] * dx + cellv[CV_L + 3] * dy
            dn_dot, dt_dot, th_dot = conjugate_rates(
                v[i, 0], v[i, 1], omega[i], v2x, v2y, omega[j], nx, ny, g,
                r1x, r1y, r2x, r2y)
            N += cn * dn_dot
            T += ct * dt_dot
            W += cr * th_dot
            if dt > 0.0:
                e_dashpot += (cn * dn_dot * dn_dot + ct * dt_dot * dt_dot
                              + cr * th_dot * th_dot) * dt
        if keep:
            bst[b, L.S_FN] = N
            bst[b, L.S_FT] = T
            bst[b, L.S_M] = W
        fx, fy, tau1, tau2 = conjugate_loads(N, T, W, nx, ny, g, r1x, r1y, r2x, r2y)
        force[i, 0] += fx
        force[i, 1] += fy
        force[j, 0] -= fx
        force[j, 1] -= fy
        torque[i] += tau1
        torque[j] += tau2
        if periodic:  # f1 ⊗ r12, r12 = -d
            vxx -= fx * dx
            vxy -= fx * dy
            vyx -= fy * dx
            vyy -= fy * dy
    benergy[L.B_DAMP] += e_dashpot
    if periodic:
        cellv[CV_VIRB] = vxx
        cellv[CV_VIRB + 1] = vxy
        cellv[CV_VIRB + 2] = vyx
        cellv[CV_VIRB + 3] = vyy
