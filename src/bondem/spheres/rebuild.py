"""The neighbour-list rebuild of spheres: every per-particle array permuted into cell order
in place, the half list rebuilt in place, the contact history carried over by the stable
ids (``bondem.neighbors.remap_history``, shared with 2D), the index of the pairs by partner
remade, the walls' list rebuilt (``spheres.wall_list``).

Lean on memory (issue 32): the old list's history is first compacted to its rows that hold
any (``neighbors.touched_rows``: the contacts and bonds, ~2 a sphere in a settled pile, against ~5
listed pairs), and the new list is written over the old one. A second list of the full
capacity (the double buffer this replaced: 72 B per listed pair, ~410 B a sphere) is never
held; the compacted rows live only during the rebuild (~160 B a sphere). The permutations
follow the cycles of the order with one row in hand, instead of copying each array. The
trajectory is bitwise that of the double-buffered rebuild: an old row of zeros carries
nothing either way."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernel_cache import keyed
from ..neighbors import remap_history, restore_rows, touched_rows
from .layout import I_NBUILD, I_NEEDED, I_NPAIR, I_NWALL, I_WNEEDED
from .neighbors import build_pairs3, reverse_index, spatial_order3
from .wall_list import count_wall_entries, fill_wall_list


@njit(cache=True)
def _permute_1(a, order, seen):
    """a[:] = a[order] in place (1-D), cycle by cycle; ``seen``: n booleans of scratch."""
    seen[:] = False
    for s in range(order.shape[0]):
        if seen[s]:
            continue
        t = a[s]
        k = s
        while True:
            seen[k] = True
            j = order[k]
            if j == s:
                a[k] = t
                break
            a[k] = a[j]
            k = j


@njit(cache=True)
def _permute_blocks(a, order, width, seen):
    """Rows of a 2-D ``a`` in blocks of ``width`` rows, in place: block k <- block
    order[k], cycle by cycle with one block in hand; ``seen``: n booleans of scratch."""
    m = a.shape[1]
    t = np.empty((width, m), a.dtype)
    seen[:] = False
    for s in range(order.shape[0]):
        if seen[s]:
            continue
        for r in range(width):
            for c in range(m):
                t[r, c] = a[s * width + r, c]
        k = s
        while True:
            seen[k] = True
            j = order[k]
            if j == s:
                for r in range(width):
                    for c in range(m):
                        a[k * width + r, c] = t[r, c]
                break
            for r in range(width):
                for c in range(m):
                    a[k * width + r, c] = a[j * width + r, c]
            k = j


@keyed
@njit(cache=True)
def rebuild(x, v, q, omega, force, torque, fext, text, radius, mass, inertia, mat, dof, pid,
            xbuild, wall_p, wall_geo, wstart, wlist, wall_hist, wtravel, skin, start, partner,
            hist, pos_of_id, hist_flip, cell_start, rstart, rpair, info):
    """Sort the particles into cell order, rebuild the list and carry the history over.

    ``pos_of_id[id]``: the row of the current list of particle ``id`` (-1: none). Returns
    False on overflow (info[I_NEEDED] or, for the walls' list, info[I_WNEEDED]: the
    capacity needed); the current list is then the old one less its rows without history,
    which no step reads: the caller grows the list and rebuilds (the particles may be sorted
    already: the sort is canonical, so the retry finds the same order)."""
    order, nx, ny, nz = spatial_order3(x, radius, pid, skin, cell_start)
    seen = np.empty(order.shape[0], np.bool_)
    for a in (x, v, omega, force, torque, fext, text, q):
        _permute_blocks(a, order, 1, seen)
    for b in (radius, mass, inertia):
        _permute_1(b, order, seen)
    for c in (mat, dof, pid):
        _permute_1(c, order, seen)
    info[I_NEEDED] = 0
    info[I_WNEEDED] = 0
    if wall_p.shape[0]:
        mw = count_wall_entries(x, radius, wall_p, wall_geo, skin)
        if mw > wlist.shape[0]:  # before anything changed (the walls' list is by position)
            info[I_WNEEDED] = mw
            return False
    cstart, cpartner, chist = touched_rows(start, partner, hist)
    npair = build_pairs3(x, radius, skin, cell_start, nx, ny, nz, start, partner)
    if npair < 0:  # the old rows with history back in place: the list the retry reads
        info[I_NEEDED] = -npair
        restore_rows(cstart, cpartner, chist, start, partner, hist)
        return False
    n = x.shape[0]
    n_old = pos_of_id.shape[0]
    old_of_new = np.empty(n, np.int64)
    for a in range(n):
        old_of_new[a] = pos_of_id[pid[a]] if pid[a] < n_old else -1
    remap_history(old_of_new, cstart, cpartner, chist, hist_flip, start, partner, hist)
    reverse_index(start, partner, npair, rstart, rpair)
    info[I_NWALL] = fill_wall_list(x, radius, wall_p, wall_geo, skin, old_of_new, wstart,
                                   wlist, wall_hist)
    wtravel[:] = 0.0
    for a in range(n):
        pos_of_id[pid[a]] = a
    for a in range(n):
        for c in range(3):
            xbuild[a, c] = x[a, c]
    info[I_NPAIR] = npair
    info[I_NBUILD] += 1
    return True
