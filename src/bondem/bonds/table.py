"""The run's tables of the bonds: the compact integer table the bond pass reads, the images
across a periodic cell, the bonds' rows in the contact list, and the slots of the bonds'
loads on each particle (the order in which they are added, ``bonds.kernel``).

The bond pass reads, per bond and per step, the hot head of the record ``rec`` (float64:
the inverse strengths, the reference state, the stiffnesses and dashpots; ``bonds.layout``)
and ``bij`` (int32: the internal positions of both particles, the law code, the image code
and the load slots): 136 + 24 B in two rows. ``rec`` is the record itself (the user's
``ref`` and ``par`` are views of it), so there is no second copy to keep in step: only its
inverse strengths are derived, at each run entry (``hot_table``) and by the kernel at a
re-bond (``hot_row``); ``bij`` is rebuilt at each run entry, its positions and slots at each
list rebuild (``mark_bonds``), its law code by the kernel at a break or a re-bond.
In a periodic cell J_IMG is the image code of particle 2 (``bondem.cell``): the bond acts
between x1 and x2 + h s, the minimum image, set with the positions.

Threads: the bond pass splits the bonds into one task per thread, boff[n + 1] bonds each
(a multiple of GROUP, ``task_size``, set at the run's entry). A particle all of whose bonds
are in one task (most of them: a bond's particles are near in the cell order, and so are
the bonds made in it) gets its bond loads from that task, added in place in bond order.
Each other particle gets a slot per bond in ``bslot`` (2 nb, 3: fx, fy, torque), laid out
particle after particle: particle p's slots are boff[p] .. boff[p + 1] - 1, one per bond of
p in increasing bond index; bond b writes into slots bij[b, J_S1] (its particle 1) and
bij[b, J_S2] (particle 2), -1 for a particle it loads in place. The pair pass then adds
each particle's slots in order before its pair loads (``bonds.kernel``). Either way, every
particle's bond loads are added in increasing bond index, as by one serial loop: the split
changes no bit. ``bslot`` is sized at the run's entry (``slot_capacity``: the particles
where the tasks meet, with head-room, not two slots per bond).

Locality (issue 28 point 2): the pass visits the bonds in the order ``bperm`` (nb + 1,
int32; ``bond_order``), refreshed at each list rebuild: the particles' cell order (by the
first of a bond's particles in the internal order), as far as it keeps each particle's
bonds in increasing bond index — the sum order of the serial loop. A bond comes in that
order as soon as every bond of lower index of both its particles has come (the first
such in cell order: a topological sort by a heap, needed only when the bonds were not made
in cell order). The tasks are ranges of that order (task t: bperm[t * task ..
(t + 1) * task - 1]); a particle all of whose bonds are in one task is loaded in place in
the visiting order, which for it is increasing bond index; the others through slots as
above. bperm[nb] is 1 when the
order is the bonds' index order (then the pass is exactly the one before it: group sums
in the task), 0 when it is not (the dashpots' dissipation then goes per bond to ``bacc``
and is summed per group in bond order after the pass, ``events``), 2 when locality is off
(``RunContext``), the index order always. A layout that would need more slots than
``bslot`` has falls back to the index order. The stable bond ids the user sees, the
record and the break log are in bond order whatever ``bperm``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..contact.pair import BONDED, H_BOND
from ..kernel_cache import keyed
from ..periodic_cell.cell import NO_SHIFT, image_code
from . import layout as L
from .criteria import MODE_NONE, inverse_strength

J_P1 = 0  # internal position of body 1
J_P2 = 1
J_LAW = 2  # -1: broken; else inelastic kind * 16 + criterion kind
J_IMG = 3  # image code of body 2 (NO_SHIFT outside a periodic cell)
J_S1 = 4  # slot of the bond's loads on body 1 in ``bslot`` (-1: in place; module doc)
J_S2 = 5  # on body 2
NBIJ = 6
GROUP = 256  # bonds per group of the pass's event flags (``bonds.kernel``)


def offsets_size(n: int, nb: int) -> int:
    """Length of ``boff`` for n particles and nb bonds (0 without bonds)."""
    return n + 2 if nb else 0


def task_size(nb: int, threads: int) -> int:
    """Bonds per task of the bond pass on ``threads`` threads (module doc)."""
    task = (nb + threads - 1) // max(threads, 1)
    return max(GROUP, (task + GROUP - 1) // GROUP * GROUP)


@keyed
@njit(cache=True)
def hot_row(b, bint, rec, bij):
    """Bond b's derived columns: its inverse strengths in ``rec`` and its law code in ``bij``
    (not its positions)."""
    for c in range(L.P_MC + 1 - L.P_FN):
        rec[b, L.Q_FN + c] = inverse_strength(rec[b, L.PAR + L.P_FN + c])
    if bint[b, L.I_INTACT] == 1:
        bij[b, J_LAW] = bint[b, L.I_INELASTIC] * 16 + bint[b, L.I_CRIT]
    else:
        bij[b, J_LAW] = -1


@keyed
@njit(cache=True)
def hot_table(bint, rec, pos_of_id, bij, x, cellv, boff, bperm, bslot):
    """Fill the derived columns of every bond from the record and ``pos_of_id``, and lay out
    the visiting order and the load slots (``order_and_slots``)."""
    for b in range(bint.shape[0]):
        hot_row(b, bint, rec, bij)
        bij[b, J_P1] = pos_of_id[bint[b, L.I_ID1]]
        bij[b, J_P2] = pos_of_id[bint[b, L.I_ID2]]
    bond_images(bij, x, cellv)
    order_and_slots(bij, boff, bperm, bslot.shape[0])


def slot_capacity(bint, n: int, task: int) -> int:
    """Rows of ``bslot`` for tasks of ``task`` bonds: the slots of the bonds' index order
    (``slot_count``, which always fits) with head-room for the cell order's."""
    nb = bint.shape[0]
    if task >= nb:
        return 0  # one task: no slots in any valid order
    count = slot_count(bint, n, task)
    return int(min(2 * nb, count + count // 2 + 4 * GROUP))


@keyed
@njit(cache=True)
def slot_count(bint, n, task):
    """The number of load slots of n particles' bonds visited in index order in tasks of
    ``task`` bonds: those of the particles whose bonds are in more than one task (module
    doc), found from the ids (the same particles as from the internal positions)."""
    first = np.full(n, -1, np.int64)
    shared = np.zeros(n, np.bool_)
    for b in range(bint.shape[0]):
        t = b // task
        for side in range(2):
            p = bint[b, L.I_ID1 + side]
            if first[p] < 0:
                first[p] = t
            elif first[p] != t:
                shared[p] = True
    count = 0
    for b in range(bint.shape[0]):
        for side in range(2):
            if shared[bint[b, L.I_ID1 + side]]:
                count += 1
    return count


@keyed
@njit(cache=True)
def _heap_push(heap, size, value):
    """Push ``value`` on the binary min-heap heap[:size]; returns the new size."""
    i = size
    heap[i] = value
    while i > 0:
        up = (i - 1) // 2
        if heap[up] <= heap[i]:
            break
        heap[up], heap[i] = heap[i], heap[up]
        i = up
    return size + 1


@keyed
@njit(cache=True)
def _heap_pop(heap, size):
    """The smallest value of the min-heap heap[:size] (size > 0), removed from it."""
    top = heap[0]
    size -= 1
    heap[0] = heap[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and heap[c + 1] < heap[c]:
            c += 1
        if heap[i] <= heap[c]:
            break
        heap[i], heap[c] = heap[c], heap[i]
        i = c
    return top


@keyed
@njit(cache=True)
def bond_order(bij, n, bperm):
    """The visiting order (module doc) from the internal positions: the bonds by the first of
    their particles in the internal order (by index among equals) if that visits each
    particle's bonds in increasing index (bonds made in cell order: O(n + nb)); else the
    order that takes, of the bonds whose particles' lower-index bonds have all been taken,
    the first in that order (a topological order of the particles' bond lists, O(nb log nb),
    at most a few rows of the lattice from the cell order). Sets bperm[nb] to 1 if it is
    the index order, else 0."""
    nb = bij.shape[0]
    cnt = np.zeros(n + 1, np.int32)  # bonds per particle, then their CSR offsets
    key = np.zeros(n + 1, np.int32)  # bonds per key (the first particle), then offsets
    for b in range(nb):
        cnt[bij[b, J_P1] + 1] += 1
        cnt[bij[b, J_P2] + 1] += 1
        key[min(bij[b, J_P1], bij[b, J_P2]) + 1] += 1
    for p in range(n):
        cnt[p + 1] += cnt[p]
        key[p + 1] += key[p]
    for b in range(nb):  # the cell order, by counting sort
        k = min(bij[b, J_P1], bij[b, J_P2])
        bperm[key[k]] = b
        key[k] += 1
    last = np.full(n, -1, np.int32)
    valid = True
    for q in range(nb):
        b = bperm[q]
        for side in range(2):
            p = bij[b, J_P1 + side]
            if b < last[p]:
                valid = False
            last[p] = b
        if not valid:
            break
    if not valid:
        # each particle's bonds in index order (CSR), nxt[p]: its first not yet taken
        csr = np.empty(2 * nb, np.int32)
        nxt = cnt[:n].copy()
        for b in range(nb):
            for side in range(2):
                p = bij[b, J_P1 + side]
                csr[nxt[p]] = b
                nxt[p] += 1
        nxt[:] = cnt[:n]
        heap = np.empty(nb, np.int64)  # the bonds that may be taken, by (key, index)
        size = 0
        for b in range(nb):
            if csr[nxt[bij[b, J_P1]]] == b and csr[nxt[bij[b, J_P2]]] == b:
                size = _heap_push(heap, size,
                                  np.int64(min(bij[b, J_P1], bij[b, J_P2])) * nb + b)
        done = 0
        while size > 0:
            b = _heap_pop(heap, size) % nb
            size -= 1
            bperm[done] = b
            done += 1
            nxt[bij[b, J_P1]] += 1
            nxt[bij[b, J_P2]] += 1
            for side in range(2):
                p = bij[b, J_P1 + side]
                if nxt[p] < cnt[p + 1]:
                    c = csr[nxt[p]]
                    o = bij[c, J_P1] if bij[c, J_P2] == p else bij[c, J_P2]
                    if csr[nxt[o]] == c:
                        size = _heap_push(heap, size,
                                          np.int64(min(bij[c, J_P1], bij[c, J_P2])) * nb + c)
    same = 1
    for k in range(nb):
        if bperm[k] != k:
            same = 0
            break
    bperm[nb] = same


@keyed
@njit(cache=True)
def order_and_slots(bij, boff, bperm, capacity):
    """The visiting order (unless locality is off) and the slots, at each list rebuild and
    run entry; the index order if the cell order's slots would not fit in ``capacity``."""
    nb = bij.shape[0]
    n = boff.shape[0] - 2
    if n < 0:  # no bonds
        return
    valid = True
    for b in range(nb):
        if not (0 <= bij[b, J_P1] < n and 0 <= bij[b, J_P2] < n):
            valid = False
            break
    if valid and bperm[nb] != 2:
        bond_order(bij, n, bperm)
        if incidence(bij, boff, bperm, capacity):
            return
    if bperm[nb] != 2:
        bperm[nb] = 1
    for b in range(nb):
        bperm[b] = b
    incidence(bij, boff, bperm, capacity)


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
def incidence(bij, boff, bperm, capacity):
    """The tasks of the bond pass and the slots of the particles whose bonds are in more than
    one or are not visited in increasing index (module doc), in O(n + nb). Positions not yet
    set (a run entry before its rebuild, ``pos_of_id`` stale) leave every particle without
    slots: the rebuild makes them. False (and nothing laid out) if more than ``capacity``
    slots are needed."""
    nb = bij.shape[0]
    n = boff.shape[0] - 2
    boff[: n + 1] = 0
    task = boff[n + 1]
    for b in range(nb):
        if not (0 <= bij[b, J_P1] < n and 0 <= bij[b, J_P2] < n):
            bij[:, J_S1] = -1
            bij[:, J_S2] = -1
            return True
    first = np.full(n, -1, np.int64)  # the task of each particle's first bond
    last = np.full(n, -1, np.int64)  # its last bond visited
    shared = np.zeros(n, np.bool_)  # bonds in more than one task, or out of index order
    for k in range(nb):
        b = bperm[k]
        t = k // task
        for side in range(2):
            p = bij[b, J_P1 + side]
            if first[p] < 0:
                first[p] = t
            elif first[p] != t or b < last[p]:
                shared[p] = True
            last[p] = b
    total = 0
    for b in range(nb):
        for side in range(2):
            if shared[bij[b, J_P1 + side]]:
                total += 1
    if total > capacity:
        return False
    for b in range(nb):
        for side in range(2):
            p = bij[b, J_P1 + side]
            if shared[p]:
                boff[p + 1] += 1
    for p in range(n):
        boff[p + 1] += boff[p]
    for b in range(nb):  # boff[p] is the next free slot of p ...
        for side in range(2):
            p = bij[b, J_P1 + side]
            if shared[p]:
                bij[b, J_S1 + side] = boff[p]
                boff[p] += 1
            else:
                bij[b, J_S1 + side] = -1
    for p in range(n, 0, -1):  # ... and ends at the first of p + 1
        boff[p] = boff[p - 1]
    boff[0] = 0
    return True


@keyed
@njit(cache=True, inline="always")
def rot(c, s, bx, by):
    """(bx, by) rotated by the angle of cosine c and sine s."""
    return c * bx - s * by, s * bx + c * by


@keyed
@njit(cache=True)
def set_reference(b, i, j, x, theta, radius, bint, bref, ox=0.0, oy=0.0):
    """Take the current configuration as the bond's reference (unstressed) state: bref is
    an (nb, NREF) table, the user's ``bonds.ref`` or a view of the record's columns.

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
def mark_bonds(bint, rec, radius, pos_of_id, start, partner, hist, bij, x, cellv, boff, bperm,
               bslot):
    """After a list rebuild: find each bond's row in the list (the lower particle's row, or
    across a periodic boundary the other's); flag the intact ones so the contact law skips
    them; refresh the internal positions and images in ``bij``, the visiting order and the
    load slots."""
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
                radius[i], radius[j], rec[b, L.REF + L.R_D0])
    bond_images(bij, x, cellv)
    order_and_slots(bij, boff, bperm, bslot.shape[0])

