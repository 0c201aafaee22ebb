"""The 3D bond pass's per-run table (``kernel``): each bond's particle rows and law code in
``bij``, the bonds by particle (``pstart``, ``pent``) and the contact list's flags of bonded
and broken pairs, refreshed after each rebuild of the list; and the lookups they share with
the pass's serial part (``pair_row``, ``broken_offset``).
"""

from __future__ import annotations

from numba import njit

from ...contact.pair import BONDED  # ``H3_BOND`` under an intact bond: the 2D marker
from ...kernel_cache import keyed
from ..pair import H3_BOND
from . import layout as L

# ``bij`` columns (nb, NBIJ) int64: the particles' rows in the internal order, the law code
J_P1 = 0
J_P2 = 1
J_CODE = 2  # criterion kind | inelastic code << 4; -1: broken
NBIJ = 3


@keyed
@njit(cache=True)
def broken_offset(r1, r2, d0):
    """Reference overlap [m] of the contact that replaces a bond made at distance d0: the
    contact law then measures from where the bond stood (no force jump at failure); a bond
    made across a gap hands over to an ordinary contact (0). As 2D."""
    return max(0.0, r1 + r2 - d0)


@keyed
@njit(cache=True)
def pair_row(start, partner, i, j):
    """The row of pair (i, j) (internal rows) in the half list, -1 if not listed."""
    lo, hi = (i, j) if i < j else (j, i)
    for k in range(start[lo], start[lo + 1]):
        if partner[k] == hi:
            return k
    return -1


@keyed
@njit(cache=True)
def refresh_bonds(bint, rec, radius, pos_of_id, start, partner, hist, pflag, bij, pstart,
                  pent):
    """After a list rebuild: each bond's particle rows in ``bij``, the flags of the bonded
    and broken pairs in the list (``H3_BOND``), and the index of the bonds by particle,
    ``pent[pstart[p]:pstart[p + 1]]`` = 2 b + side (side 0: particle 1), b ascending.
    ``pflag[k]`` (int8, one per listed pair): 1 where ``H3_BOND`` is ``BONDED``, so that
    the pair passes skip a bonded pair on one byte, without reading its history row (a
    listed pair's 64 B or more; ``shared_part`` keeps it in step at breaks and re-bonds)."""
    n = pos_of_id.shape[0]
    nb = bint.shape[0]
    for p in range(n + 1):
        pstart[p] = 0
    for b in range(nb):
        i = pos_of_id[bint[b, L.I_ID1]]
        j = pos_of_id[bint[b, L.I_ID2]]
        bij[b, J_P1] = i
        bij[b, J_P2] = j
        bij[b, J_CODE] = (bint[b, L.I_CRIT] | (bint[b, L.I_INELASTIC] << 4)
                          if bint[b, L.I_INTACT] == 1 else -1)
        k = pair_row(start, partner, i, j)
        bint[b, L.I_SLOT] = k
        if k >= 0:
            hist[k, H3_BOND] = BONDED if bint[b, L.I_INTACT] == 1 else broken_offset(
                radius[i], radius[j], rec[b, L.REF + L.R_D0])
        pstart[i + 1] += 1
        pstart[j + 1] += 1
    for p in range(n):
        pstart[p + 1] += pstart[p]
    for k in range(start[n]):
        pflag[k] = 1 if hist[k, H3_BOND] == BONDED else 0
    fill = pstart[:n].copy()
    for b in range(nb):  # b ascending: each particle's entries in bond order
        for side in range(2):
            p = bij[b, side]
            pent[fill[p]] = 2 * b + side
            fill[p] += 1
