"""The Verlet list of the walls: for each sphere, the walls it is within a skin of, with the
contact history of each such (sphere, wall) entry.

A compact CSR list as the pairs' (``spheres.neighbors``): ``wlist[wstart[a]:wstart[a+1]]``
are the walls (ascending) within ``skin`` of the sphere in row a of the internal order,
``wall_hist[k]`` the history of entry k. A sphere far from every wall has no entry, so the
wall history costs memory and time only near walls: a dense (spheres × walls) table was
320 B a sphere with five walls, and each step tested every sphere against every wall
(~50 ns a sphere in the settle3d pile, for 0.13 wall contacts a sphere).

The same bits as the dense table: a sphere's walls are visited in the same (ascending)
order, an entry apart adds nothing, and every (sphere, wall) pair that can touch is listed
(below), so its history is the dense table's row.

Validity. Entry (a, w) is listed when the gap of sphere a to wall w is below ``skin`` at the
list's build. The gap is 1-Lipschitz in the relative position (a plane, a sphere's
surface, a box's: ``forces.wall_gap``), so an unlisted pair cannot touch while the sphere's
displacement since the build plus the wall's travel since the build stays below ``skin``.
The sphere's displacement since the build is at most d_now + d_build, the largest
displacements from the pairs' build positions ``xbuild`` now and at the wall list's build
(the triangle inequality through ``xbuild``), and the wall's travel at most the sum of
|v_w| dt of its steps, both kept in ``wtravel`` (``W_DBUILD``, then one per wall). The pairs'
rebuild (at d_now > skin/2) rebuilds the wall list too (d_build = 0); between, the step
refreshes the wall list alone, without reordering the spheres (so the trajectory does not
depend on when it runs), once d_now + d_build + travel_w >= (1 - 1e-6) skin for a wall
(``wall_list_stale``; the 1e-6 covers the roundings of the gaps). Static walls never need
it: d_now <= skin/2.

History carried over by the stable ids, as the pairs' (``neighbors.touched_rows``): the old
entries holding history are compacted, the new list is written over the old one, and each
new entry takes the old one of the same sphere and wall.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernel_cache import keyed
from ..neighbors import find_row, touched_rows
from .forces import wall_gap
from .layout import I_NEEDED, I_NWALL, I_WNEEDED

W_DBUILD = 0  # ``wtravel``: d_build [m], then each wall's travel since the build [m]
STALE = 1.0 - 1e-6  # the fraction of the skin at which the list is refreshed (module doc)


@njit(cache=True)
def count_wall_entries(x, radius, wall_p, wall_geo, skin):
    """The number of (sphere, wall) pairs with a gap below ``skin``."""
    m = 0
    for a in range(x.shape[0]):
        for w in range(wall_p.shape[0]):
            if wall_gap(x, radius, wall_p, wall_geo, a, w)[3] > -skin:
                m += 1
    return m


@njit(cache=True)
def fill_wall_list(x, radius, wall_p, wall_geo, skin, old_of_new, wstart, wlist, wall_hist):
    """Build the list of the spheres as they stand (``count_wall_entries`` entries: the
    caller checked the capacity), each entry's history from the old list's entry of the same
    sphere (``old_of_new[a]``: its old row, -1: none) and wall, else zero. Returns the
    number of entries."""
    cstart, cwall, chist = touched_rows(wstart, wlist, wall_hist)
    n_old = cstart.shape[0] - 1
    nh = wall_hist.shape[1]
    n = x.shape[0]
    m = 0
    for a in range(n):
        wstart[a] = m
        oa = old_of_new[a]
        for w in range(wall_p.shape[0]):
            if wall_gap(x, radius, wall_p, wall_geo, a, w)[3] <= -skin:
                continue
            wlist[m] = w
            q = find_row(cstart, cwall, oa, w) if 0 <= oa < n_old else -1
            for c in range(nh):
                wall_hist[m, c] = chist[q, c] if q >= 0 else 0.0
            m += 1
    for a in range(n, wstart.shape[0]):
        wstart[a] = m  # rows beyond n (none, unless spheres were removed): empty
    return m


@keyed
@njit(cache=True)
def refresh_wall_list(x, radius, wall_p, wall_geo, skin, wstart, wlist, wall_hist, wtravel,
                      dmax, info):
    """The wall list rebuilt for the spheres as they stand, in the same order (no pair
    rebuild); ``dmax`` [m]: their largest displacement from ``xbuild`` now. Returns False
    if the list lacks the room (then nothing changed; info[I_WNEEDED]: the capacity
    needed)."""
    m = count_wall_entries(x, radius, wall_p, wall_geo, skin)
    if m > wlist.shape[0]:
        info[I_WNEEDED] = m
        info[I_NEEDED] = 0
        return False
    info[I_NWALL] = fill_wall_list(x, radius, wall_p, wall_geo, skin, np.arange(x.shape[0]),
                                   wstart, wlist, wall_hist)
    info[I_WNEEDED] = 0
    wtravel[:] = 0.0
    wtravel[W_DBUILD] = dmax
    return True


@njit(cache=True)
def largest_displacement(x, xbuild):
    """max_i |x_i - xbuild_i| [m] (the retry of a step whose walls' list overflowed)."""
    d2 = 0.0
    for i in range(x.shape[0]):
        dx = x[i, 0] - xbuild[i, 0]
        dy = x[i, 1] - xbuild[i, 1]
        dz = x[i, 2] - xbuild[i, 2]
        d2 = max(d2, dx * dx + dy * dy + dz * dz)
    return math.sqrt(d2)


@njit(cache=True, inline="always")
def wall_list_stale(wall_vt, dt, wtravel, dmax, skin):
    """Add this step's wall travel |v_w| dt to ``wtravel``; whether an unlisted sphere
    could now touch a wall (module doc)."""
    stale = False
    for w in range(wall_vt.shape[0]):
        vw = math.sqrt(wall_vt[w, 0] ** 2 + wall_vt[w, 1] ** 2 + wall_vt[w, 2] ** 2)
        wtravel[1 + w] += vw * dt
        if dmax + wtravel[W_DBUILD] + wtravel[1 + w] >= STALE * skin:
            stale = True
    return stale


wall_row = find_row  # wall_row(wstart, wlist, a, w): the entry of sphere row a and wall w,
# -1 if not listed


def dense_wall_list(n: int, nw: int) -> tuple[np.ndarray, np.ndarray]:
    """(wstart, wlist) listing every wall for every sphere: a valid list whatever the
    positions (the layout of a checkpoint written before the wall list, whose dense
    history rows it indexes as they are)."""
    return np.arange(n + 1, dtype=np.int64) * nw, np.tile(np.arange(nw, dtype=np.int64), n)
