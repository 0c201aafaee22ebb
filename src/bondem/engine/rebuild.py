"""The neighbour-list rebuild: particles sorted into cell order (every per-particle array
permuted, the wall history only where it is not zero), the pair list rebuilt, the contact
history carried over to the new list (written over the old one), bonds marked in it."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..bonds.table import mark_bonds
from ..kernel_cache import keyed
from ..neighbors import (
    build_pairs,
    make_strips,
    remap_history,
    restore_rows,
    spatial_order,
    touched_rows,
)
from ..periodic_cell.cell import cell_images, remap_and_wrap
from ..periodic_cell.neighbors import build_pairs_periodic, periodic_order
from .layout import I_NBUILD, I_NEEDED, I_NPAIR, I_NSTRIP, I_NX, I_NY


@keyed
@njit(cache=True)
def _permute2(a, order):
    a[:] = a[order]


@keyed
@njit(cache=True)
def _uniform(a):
    """True if every element of the 1-D ``a`` is bitwise the first (a reorder changes
    nothing: external loads and DOF flags are mostly all zero, one material gives all-zero
    indices; -0.0 is not 0.0 here). Stops at the first difference, so it costs nothing on
    the other arrays."""
    s0 = math.copysign(1.0, a[0]) if a.shape[0] else 1.0
    for k in range(1, a.shape[0]):
        if a[k] != a[0] or math.copysign(1.0, a[k]) != s0:
            return False
    return True


@keyed
@njit(cache=True)
def _permute_with(a, order, tmp):
    """a[:] = a[order] for a 1-D ``a`` through the scratch ``tmp`` (one buffer for all the
    arrays of a rebuild, not a fresh temporary each, whose pages the system must map and
    zero every time)."""
    if _uniform(a):
        return
    for k in range(order.shape[0]):
        tmp[k] = a[order[k]]
    a[:] = tmp


@keyed
@njit(cache=True)
def _permute_pairs_with(a, order, tmp):
    """``_permute_with`` for an (n, 2) array."""
    if _uniform(a[:, 0]) and _uniform(a[:, 1]):
        return
    for k in range(order.shape[0]):
        o = order[k]
        tmp[k, 0] = a[o, 0]
        tmp[k, 1] = a[o, 1]
    a[:] = tmp


@keyed
@njit(cache=True)
def _permute_touched(wall_hist, wtouch, order):
    """wall_hist[:] = wall_hist[order] where every row that is not zero has its ``wtouch``
    flag (already in the new order): the flagged rows move, the others stay zero."""
    n = wtouch.shape[0]
    m = 0
    for a in range(n):
        if wtouch[a] != 0:
            m += 1
    rows = np.empty((m, wall_hist.shape[1], wall_hist.shape[2]))
    target = np.empty(m, np.int64)
    k = 0
    for a in range(n):
        if wtouch[a] != 0:
            rows[k] = wall_hist[order[a]]
            target[k] = a
            k += 1
    for k in range(m):
        wall_hist[order[target[k]]] = 0.0
    for k in range(m):
        wall_hist[target[k]] = rows[k]


@keyed
@njit(cache=True)
def rebuild(x, v, theta, omega, force, torque, radius, mass, inertia, mat, pid, dof, fext,
            text, xbuild, wall_hist, wtouch, sparse, in_list_order, skin, start, partner, hist,
            pos_of_id, hist_flip, cell_start, strips, info, bint, brec, bij, boff, bperm,
            bslot, cellv, pshift, img):
    """Sort particles into cell order, rebuild the list and carry the history over.

    In a periodic cell (``cellv`` not empty) the cell is first remapped if sheared beyond
    half a cell and the particles wrapped into it (``cell.remap_and_wrap``); the list then
    holds the image code of each pair in ``pshift`` (``neighbors_periodic``). A cell
    narrower than three search reaches returns False with info[I_NEEDED] = -1.

    ``sparse``: ``wtouch`` flags every particle whose wall history is not zero (see
    ``wall_touch``); only those rows of ``wall_hist`` are moved, instead of the whole array.
    ``in_list_order``: the particles are in the order of the current list, so row i of the
    list is particle i (inside a run; not after a reorder to ids, nor on the retry after an
    overflow, which comes after the particles were sorted).

    The old list is compacted to its rows that hold history (``neighbors.touched_rows``)
    and the new one written over it: no second list of the full capacity is kept.

    Returns False on overflow (``info[I_NEEDED]`` then says the capacity to allocate); the
    current list is then the old one less its rows without history (no step reads it: the
    retry's rebuild does) and ``pos_of_id`` is untouched, so the history is not lost.
    """
    periodic = cellv.shape[0] > 0
    if periodic:
        remap_and_wrap(cellv, x)
        cell_images(cellv, img)
        order, nx, ny = periodic_order(x, radius, pid, skin, cellv, cell_start)
        if nx == 0:
            info[I_NEEDED] = -1
            return False
    else:
        order, nx, ny = spatial_order(x, radius, pid, skin, cell_start)
    # forces and torques are zero here (a step's first half cleared them; a probe clears them
    # after), and ``xbuild`` is set below: none of them is moved
    n = x.shape[0]
    tmp2 = np.empty((n, 2))
    for a in (x, v, fext):
        _permute_pairs_with(a, order, tmp2)
    tmp1 = np.empty(n)
    for b in (theta, omega, radius, mass, inertia, text):
        _permute_with(b, order, tmp1)
    tmpi = np.empty_like(order)
    for c in (mat, dof, pid, wtouch):
        _permute_with(c, order, tmpi)
    if sparse:
        _permute_touched(wall_hist, wtouch, order)
    else:
        _permute2(wall_hist, order)
    n_old = start.shape[0] - 1
    cstart, cpartner, chist = touched_rows(start, partner, hist)
    if periodic:
        npair = build_pairs_periodic(x, radius, skin, cell_start, nx, ny, start, partner,
                                     pshift, img)
    else:
        npair = build_pairs(x, radius, skin, cell_start, nx, ny, start, partner)
    if npair < 0:
        info[I_NEEDED] = -npair
        restore_rows(cstart, cpartner, chist, start, partner, hist)
        return False
    old_of_new = np.empty(n, np.int64)  # the old list's row of each particle
    if in_list_order:
        old_of_new[:] = order
    else:
        for a in range(n):
            o = pos_of_id[pid[a]]
            old_of_new[a] = o if o < n_old else -1
    remap_history(old_of_new, cstart, cpartner, chist, hist_flip, start, partner, hist)
    for a in range(n):
        pos_of_id[pid[a]] = a
    mark_bonds(bint, brec, radius, pos_of_id, start, partner, hist, bij, x, cellv, boff, bperm,
               bslot)
    xbuild[:] = x
    info[I_NPAIR] = npair
    info[I_NSTRIP] = make_strips(start[: n + 1], cell_start, nx, ny, strips, periodic)
    info[I_NBUILD] += 1
    info[I_NEEDED] = 0
    info[I_NX] = nx
    info[I_NY] = ny
    return True
