"""The run's tables of the bonds: the hot copy the bond pass reads, the reference state, the
images across a periodic cell, the bonds' rows in the contact list, and each particle's list
of bonds (the order in which the parallel pass adds their loads, ``bonds.kernel``).

The bond pass reads, per bond and per step, a hot copy of what it needs: ``bhot`` (float64,
NHOT columns: the reference state, then the law's and criterion's parameters) and ``bij``
(int64: the internal positions of both particles and the law code). Read from ``bint``,
``bref``, ``bpar`` and ``pos_of_id`` it was 224 B in three tables plus two lookups per bond;
the copy is 160 B in two. ``bint`` / ``bref`` / ``bpar`` stay the record (checkpoints, the
user's arrays): the copy is rebuilt at each run entry (``hot_table``), its positions at
each list rebuild (``mark_bonds``), and the kernel updates both at a break or a re-bond.
In a periodic cell J_IMG is the image code of particle 2 (``bondem.cell``): the bond acts
between x1 and x2 + h s, the minimum image, set with the positions.

``binc`` (int64, n + 1 + 2 nb) is the particles' incidence lists, rebuilt with the
positions: binc[p] .. binc[p + 1] - 1 index the entries of particle p, each 2 b + side
(side 0: p is the bond's particle 1, side 1: its particle 2), in increasing bond index b.
"""

from __future__ import annotations

import math

from numba import njit

from ..cell import NO_SHIFT, image_code
from ..contact.pair import BONDED, H_BOND
from ..kernel_cache import keyed
from . import layout as L
from .criteria import MODE_NONE, inverse_strength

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


def incidence_size(n: int, nb: int) -> int:
    """Length of ``binc`` for n particles and nb bonds."""
    return n + 1 + 2 * nb


@keyed
@njit(cache=True)
def hot_row(b, bint, bref, bpar, bhot, bij):
    """The hot copy of bond b's reference, parameters and law code (not its positions)."""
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
def hot_table(bint, bref, bpar, pos_of_id, bhot, bij, x, cellv, binc):
    """Fill the hot copy of every bond (see NHOT) from the record and ``pos_of_id``, and the
    incidence lists ``binc``."""
    for b in range(bint.shape[0]):
        hot_row(b, bint, bref, bpar, bhot, bij)
        bij[b, J_P1] = pos_of_id[bint[b, L.I_ID1]]
        bij[b, J_P2] = pos_of_id[bint[b, L.I_ID2]]
    bond_images(bij, x, cellv)
    incidence(bij, binc)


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
@njit(cache=True)
def incidence(bij, binc):
    """Each particle's bonds (module doc), by a counting sort of the bonds in their order:
    O(n + nb), at each list rebuild. Positions not yet set (a run entry before its rebuild,
    ``pos_of_id`` stale) leave every list empty: the rebuild makes them."""
    nb = bij.shape[0]
    n = binc.shape[0] - 1 - 2 * nb
    for p in range(n + 1):
        binc[p] = 0
    for b in range(nb):
        if not (0 <= bij[b, J_P1] < n and 0 <= bij[b, J_P2] < n):
            binc[: n + 1] = n + 1
            return
    for b in range(nb):
        binc[bij[b, J_P1] + 1] += 1
        binc[bij[b, J_P2] + 1] += 1
    binc[0] = n + 1
    for p in range(n):
        binc[p + 1] += binc[p]
    for b in range(nb):  # binc[p] is the next free entry of p ...
        for side in range(2):
            p = bij[b, J_P1 + side]
            binc[binc[p]] = 2 * b + side
            binc[p] += 1
    for p in range(n, 0, -1):  # ... and ends at the start of p + 1
        binc[p] = binc[p - 1]
    binc[0] = n + 1


@keyed
@njit(cache=True, inline="always")
def rot(c, s, bx, by):
    """(bx, by) rotated by the angle of cosine c and sine s."""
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
    bref[b, L.R_B1X], bref[b, L.R_B1Y] = rot(c1, -s1, px - x[i, 0], py - x[i, 1])
    bref[b, L.R_B2X], bref[b, L.R_B2Y] = rot(c2, -s2, px - xj, py - yj)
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
def mark_bonds(bint, bref, radius, pos_of_id, start, partner, hist, bij, x, cellv, binc):
    """After a list rebuild: find each bond's row in the list (the lower particle's row, or
    across a periodic boundary the other's); flag the intact ones so the contact law skips
    them; refresh the internal positions and images of the hot copy, and the incidence
    lists."""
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
    incidence(bij, binc)

