"""The neighbour-list rebuild of spheres: every per-particle array (and the wall history)
permuted into cell order, the half list rebuilt, the contact history carried over by the
stable ids (``bondem.neighbors.remap_history``, shared with 2D), the index of the pairs by
partner remade."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernel_cache import keyed
from ..neighbors import remap_history
from .layout import I_NBUILD, I_NEEDED, I_NPAIR
from .neighbors import build_pairs3, reverse_index, spatial_order3


@njit(cache=True)
def _permute_1(a, order):
    """a[:] = a[order] (1-D; element loops: no shape checks to compile)."""
    tmp = a.copy()
    for k in range(order.shape[0]):
        a[k] = tmp[order[k]]


@njit(cache=True)
def _permute_blocks(a, order, width):
    """Rows of a 2-D ``a`` in blocks of ``width`` rows: block k <- block order[k]."""
    tmp = a.copy()
    m = a.shape[1]
    for k in range(order.shape[0]):
        for r in range(width):
            for c in range(m):
                a[k * width + r, c] = tmp[order[k] * width + r, c]


@keyed
@njit(cache=True)
def rebuild(x, v, q, omega, force, torque, fext, text, radius, mass, inertia, mat, dof, pid,
            xbuild, wall_hist, nw, skin, start, partner, hist, start2, partner2, hist2,
            pos_of_id, hist_flip, cell_start, rstart, rpair, info):
    """Sort the particles into cell order, rebuild the list and carry the history over.

    ``pos_of_id[id]``: the row of the current list of particle ``id`` (-1: none). Returns
    False on overflow (info[I_NEEDED]: the capacity needed); the current list and
    ``pos_of_id`` are left as they were (the particles may be sorted already: the sort is
    canonical, so the retry finds the same order)."""
    order, nx, ny, nz = spatial_order3(x, radius, pid, skin, cell_start)
    for a in (x, v, omega, force, torque, fext, text, q):
        _permute_blocks(a, order, 1)
    for b in (radius, mass, inertia):
        _permute_1(b, order)
    for c in (mat, dof, pid):
        _permute_1(c, order)
    if nw > 0:
        _permute_blocks(wall_hist, order, nw)
    npair = build_pairs3(x, radius, skin, cell_start, nx, ny, nz, start2, partner2)
    if npair < 0:
        info[I_NEEDED] = -npair
        return False
    n = x.shape[0]
    n_old = pos_of_id.shape[0]
    old_of_new = np.empty(n, np.int64)
    for a in range(n):
        old_of_new[a] = pos_of_id[pid[a]] if pid[a] < n_old else -1
    remap_history(old_of_new, start, partner, hist, hist_flip, start2, partner2, hist2)
    for a in range(n + 1):
        start[a] = start2[a]
    for k in range(npair):
        partner[k] = partner2[k]
        for c in range(hist.shape[1]):
            hist[k, c] = hist2[k, c]
    reverse_index(start, partner, npair, rstart, rpair)
    for a in range(n):
        pos_of_id[pid[a]] = a
    for a in range(n):
        for c in range(3):
            xbuild[a, c] = x[a, c]
    info[I_NPAIR] = npair
    info[I_NBUILD] += 1
    info[I_NEEDED] = 0
    return True
