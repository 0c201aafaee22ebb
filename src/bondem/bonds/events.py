"""The bond pass's scratch (the load slots, the per-bond and per-group rows, the events) and
its serial part: what the bonds share (``bonds.kernel``'s module doc), done in bond order.
"""

from __future__ import annotations

from numba import njit

from ..contact.pair import BONDED, H_BOND, H_FD
from ..kernel_cache import keyed
from ..periodic_cell.cell import CV_VIRB
from . import layout as L
from .table import GROUP, J_IMG, J_P1, J_P2, broken_offset, offsets_size, rot

# the load slots ``bslot`` (2 nb, NSLOT), zero for a bond that did not act
SL_FX = 0  # force on the particle [N]
SL_FY = 1
SL_T = 2  # torque on the particle [N m]
NSLOT = 3
# the pass's ``bacc`` (NACC rows, NACC_PERIODIC in a periodic cell; nb + one per group
# columns: each quantity contiguous, so a step streams only what it uses): per bond, its
# step's terms; per group, its sum. (The bonds' last dashpot loads are the record's own
# S_FDN..S_FDM rows, ``bonds.layout``: no copy here)
A_E = 0  # EV_BREAK: the energy released [J]; a group's row: its dashpots' dissipation [J]
A_EI = 1  # EV_DAMAGE / EV_PLASTIC: the damage's or plastic flow's dissipation [J]
A_ED = 2  # bonds visited out of index order (``table.bond_order``): the bond's dashpot
# dissipation of the step [J], summed per group in bond order after the pass (in index
# order the task sums it at once; the row's pages are then never written)
A_DX = 3  # periodic, for the virial: x1 - (x2 + h s) [m] (0 for a bond that did not act)
A_DY = 4
A_FX = 5  # periodic: the force on particle 1 [N] (0 for a bond that did not act)
A_FY = 6
NACC = 3
NACC_PERIODIC = 7
# events of the step (bev[b], int8; bev[nb + g]: their union over group g of GROUP bonds)
EV_DAMAGE = 2
EV_PLASTIC = 4
EV_BREAK = 8
EV_REBOND = 16


def scratch_shapes(n: int, nb: int, periodic: bool, slots: int):
    """Shapes of ``bslot``, ``boff``, ``bacc`` and ``bev`` for n particles, nb bonds and
    ``slots`` load slots (``bonds.table.slot_capacity``)."""
    return ((slots, NSLOT), (offsets_size(n, nb),),
            (NACC_PERIODIC if periodic else NACC, nb + (nb + GROUP - 1) // GROUP),
            (nb + (nb + GROUP - 1) // GROUP,))


@keyed
@njit(cache=True, inline="always")
def arms(b, i, j, cs, rec):
    """C1 -> I1 and C2 -> I2 of bond b at the particles' current rotations."""
    r1x, r1y = rot(cs[0, i], cs[1, i], rec[b, L.REF + L.R_B1X], rec[b, L.REF + L.R_B1Y])
    r2x, r2y = rot(cs[0, j], cs[1, j], rec[b, L.REF + L.R_B2X], rec[b, L.REF + L.R_B2Y])
    return r1x, r1y, r2x, r2y


@keyed
@njit(cache=True)
def shared_part(x, cs, radius, rec, bij, bint, bst, hist, step, log, info, benergy, cellv,
                img, bslot, bacc, bev):
    """The serial part of the pass, in bond order (module doc): energy sums, breaks (the
    pair's flag in the contact list, the log, the energy released), re-bonds, the virial."""
    periodic = cellv.shape[0] > 0
    nb = bint.shape[0]
    e_dashpot = 0.0  # summed in a register: the groups' sums in group order
    vxx = vxy = vyx = vyy = 0.0
    for g in range((nb + GROUP - 1) // GROUP):
        e_dashpot += bacc[A_E, nb + g]
        if bev[nb + g] == 0 and not periodic:
            continue
        for b in range(g * GROUP, min(nb, (g + 1) * GROUP)):
            if periodic:  # f1 ⊗ r12, r12 = -d (zero for a bond that did not act)
                fx = bacc[A_FX, b]
                fy = bacc[A_FY, b]
                vxx -= fx * bacc[A_DX, b]
                vxy -= fx * bacc[A_DY, b]
                vyx -= fy * bacc[A_DX, b]
                vyy -= fy * bacc[A_DY, b]
            ev = bev[b]
            if ev == 0:
                continue
            bev[b] = 0
            if ev & EV_DAMAGE:
                benergy[L.B_DAMAGE] += bacc[A_EI, b]
            if ev & EV_PLASTIC:
                benergy[L.B_PLASTIC] += bacc[A_EI, b]
            slot = bint[b, L.I_SLOT]
            if ev & EV_REBOND and slot >= 0:
                hist[slot, H_BOND] = BONDED
            if ev & EV_BREAK:
                log_break(b, x, cs, radius, rec, bij, bint, bst, hist, step, log, info,
                          benergy, cellv, img, bacc, slot)
    benergy[L.B_DAMP] += e_dashpot
    if periodic:
        cellv[CV_VIRB] = vxx
        cellv[CV_VIRB + 1] = vxy
        cellv[CV_VIRB + 2] = vyx
        cellv[CV_VIRB + 3] = vyy


@keyed
@njit(cache=True)
def log_break(b, x, cs, radius, rec, bij, bint, bst, hist, step, log, info, benergy, cellv,
              img, bacc, slot):
    """The shared part of bond b's break: the contact list's flag, the energy, the log."""
    i = bij[b, J_P1]
    j = bij[b, J_P2]
    if slot >= 0:
        hist[slot, H_BOND] = broken_offset(radius[i], radius[j], rec[b, L.REF + L.R_D0])
        # the contact's dashpot did not act while the bond stood: its trapezoid starts from
        # 0 (a value from before the bond was made is stale)
        hist[slot, H_FD] = 0.0
    benergy[L.B_BREAK] += bacc[A_E, b]
    row = info[0]
    if row < log.shape[0]:  # logged at the bond point, the middle of I1 and I2
        ox = oy = 0.0
        if cellv.shape[0] > 0:
            ox = img[bij[b, J_IMG], 0]
            oy = img[bij[b, J_IMG], 1]
        xj = x[j, 0] + ox
        yj = x[j, 1] + oy
        r1x, r1y, r2x, r2y = arms(b, i, j, cs, rec)  # as the pass computed them
        i1x, i1y = x[i, 0] + r1x, x[i, 1] + r1y
        i2x, i2y = xj + r2x, yj + r2y
        log[row, L.L_STEP] = step
        log[row, L.L_BOND] = b
        log[row, L.L_ID1] = bint[b, L.I_ID1]
        log[row, L.L_ID2] = bint[b, L.I_ID2]
        log[row, L.L_X] = 0.5 * (i1x + i2x)
        log[row, L.L_Y] = 0.5 * (i1y + i2y)
        log[row, L.L_MODE] = bint[b, L.I_MODE]
        log[row, L.L_FN] = bst[L.S_FN, b]
        log[row, L.L_FT] = bst[L.S_FT, b]
        log[row, L.L_M] = bst[L.S_M, b]
        log[row, L.L_KN] = bst[L.S_KN, b]
        log[row, L.L_KT] = bst[L.S_KT, b]
        log[row, L.L_KM] = bst[L.S_KM, b]
        info[0] = row + 1
    bst[L.S_FN, b] = 0.0
    bst[L.S_FT, b] = 0.0
    bst[L.S_M, b] = 0.0
