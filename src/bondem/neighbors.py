"""Neighbour search: cell list + half Verlet list with a skin, O(N) per rebuild.

At every rebuild the particles are reordered into cell order (column-major cells, ids inside a
cell), which keeps neighbours close in memory and makes the order canonical: it depends only
on the positions, never on the order the particles had before. The list is a compact CSR half
list: ``partner[start[i]:start[i+1]]`` holds the partners j > i of owner i, each pair once,
with its history row ``hist[k]`` aligned. Because cells are column-major, every partner lies in
the owner's column or the next one, which the parallel force loop relies on (see ``engine``).

History survives rebuilds by matching pairs through the stable particle ids; a history column
whose value changes sign when the two particles of a pair are swapped is flagged in
``hist_flip`` (the rolling moment: yes; the tangential force in 2D: no).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

NSTRIPS_MAX = 16  # fixed: the decomposition (hence summation order) never depends on threads


@njit(cache=True)
def cell_grid(x, radius, skin):
    """Cell size and grid covering the particles: (x0, y0, cs, nx, ny)."""
    n = x.shape[0]
    xmin = ymin = np.inf
    xmax = ymax = -np.inf
    rmax = 0.0
    for i in range(n):
        xmin = min(xmin, x[i, 0])
        xmax = max(xmax, x[i, 0])
        ymin = min(ymin, x[i, 1])
        ymax = max(ymax, x[i, 1])
        rmax = max(rmax, radius[i])
    cs = 2.0 * rmax + skin
    fx = (xmax - xmin) / cs
    fy = (ymax - ymin) / cs
    if n == 0:
        return 0.0, 0.0, cs, 1, 1
    if not (0.0 <= fx < 1e18 and 0.0 <= fy < 1e18):  # NaN, Inf, or too many cells for int64
        raise ValueError("cell_grid: particle coordinates are not finite or too far apart "
                         "for the cell grid (bondem validates positions before any kernel)")
    # a sparse cloud would need more cells than particles: coarsen (still O(N)); counted in
    # floats, so that nx * ny cannot overflow
    limit = 2 * n + 64
    while (math.floor(fx) + 1.0) * (math.floor(fy) + 1.0) > limit:
        cs *= 1.5
        fx = (xmax - xmin) / cs
        fy = (ymax - ymin) / cs
    return xmin, ymin, cs, int(fx) + 1, int(fy) + 1


@njit(cache=True)
def spatial_order(x, radius, pid, skin, cell_start):
    """Canonical cell order: returns (order, nx, ny) with order[new] = current index.

    ``cell_start`` (size >= nx*ny+1, see ``cell_capacity``) receives the CSR of cells in the
    new order. Inside a cell particles are sorted by id, so the result depends only on
    positions.
    """
    n = x.shape[0]
    x0, y0, cs, nx, ny = cell_grid(x, radius, skin)
    ncell = nx * ny
    cur_of_id = np.empty(n, np.int64)
    for i in range(n):
        cur_of_id[pid[i]] = i
    cell = np.empty(n, np.int64)
    cell_start[: ncell + 1] = 0
    for i in range(n):
        cx = int((x[i, 0] - x0) / cs)
        cy = int((x[i, 1] - y0) / cs)
        cx = min(cx, nx - 1)
        cy = min(cy, ny - 1)
        c = cx * ny + cy
        cell[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ncell].copy()
    order = np.empty(n, np.int64)
    for k in range(n):  # ids ascending: stable inside each cell
        i = cur_of_id[k]
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    return order, nx, ny


def cell_capacity(n: int) -> int:
    """Size of the ``cell_start`` buffer needed by ``spatial_order`` for n particles."""
    return 2 * n + 64 + 1


@njit(cache=True)
def build_pairs(x, radius, skin, cell_start, nx, ny, start, partner):
    """Fill the half Verlet list (pairs closer than r_i + r_j + skin) in cell order.

    Returns the number of pairs, or -(pairs needed) if ``partner`` is too small (the list is
    then incomplete and must be rebuilt after reallocation: contacts are never dropped).
    """
    n = x.shape[0]
    cap = partner.shape[0]
    npair = 0
    c = 0
    for cx in range(nx):
        for cy in range(ny):
            c = cx * ny + cy
            # same column: rest of this cell and the cell above (contiguous)
            hi_same = cell_start[min(c + 2, cx * ny + ny)]
            # next column: rows cy-1 .. cy+1 (contiguous)
            if cx + 1 < nx:
                lo_next = cell_start[(cx + 1) * ny + max(cy - 1, 0)]
                hi_next = cell_start[(cx + 1) * ny + min(cy + 1, ny - 1) + 1]
            else:
                lo_next = 0
                hi_next = 0
            for i in range(cell_start[c], cell_start[c + 1]):
                start[i] = npair
                xi = x[i, 0]
                yi = x[i, 1]
                ri = radius[i] + skin
                for j in range(i + 1, hi_same):
                    dx = xi - x[j, 0]
                    dy = yi - x[j, 1]
                    rc = ri + radius[j]
                    if dx * dx + dy * dy < rc * rc:
                        if npair < cap:
                            partner[npair] = j
                        npair += 1
                for j in range(lo_next, hi_next):
                    dx = xi - x[j, 0]
                    dy = yi - x[j, 1]
                    rc = ri + radius[j]
                    if dx * dx + dy * dy < rc * rc:
                        if npair < cap:
                            partner[npair] = j
                        npair += 1
    start[n] = npair
    if npair > cap:
        return -npair
    return npair


@njit(cache=True)
def remap_history(pid, pos_of_id_old, start_old, partner_old, hist_old, hist_flip,
                  start, partner, hist):
    """Carry each pair's history from the old list to the new one, matching by ids."""
    n = pid.shape[0]
    nh = hist.shape[1]
    n_old = start_old.shape[0] - 1
    for a in range(n):
        oa = pos_of_id_old[pid[a]]
        for k in range(start[a], start[a + 1]):
            for h in range(nh):
                hist[k, h] = 0.0
            if oa < 0 or oa >= n_old:
                continue
            ob = pos_of_id_old[pid[partner[k]]]
            if ob < 0 or ob >= n_old:
                continue
            if oa < ob:
                lo, hi, flip = oa, ob, False
            else:
                lo, hi, flip = ob, oa, True
            for q in range(start_old[lo], start_old[lo + 1]):
                if partner_old[q] == hi:
                    for h in range(nh):
                        hist[k, h] = hist_old[q, h] * (hist_flip[h] if flip else 1.0)
                    break


@njit(cache=True)
def make_strips(start, cell_start, nx, ny, strips):
    """Split owners into at most NSTRIPS_MAX x-strips of whole cell columns, balanced by
    pair count. Writes particle bounds into ``strips`` and returns the number of strips."""
    ns = min(NSTRIPS_MAX, nx)
    total = start[start.shape[0] - 1]
    col = 0
    strips[0] = 0
    for s in range(1, ns):
        target = total * s / ns
        col = max(col + 1, 1)
        while col < nx - (ns - s) and start[cell_start[col * ny]] < target:
            col += 1
        strips[s] = cell_start[col * ny]
    strips[ns] = start.shape[0] - 1
    return ns


@njit(cache=True)
def brute_force_pairs(x, radius, cutoff):
    """All pairs i < j with |x_i - x_j| < r_i + r_j + cutoff (O(N²), for tests)."""
    n = x.shape[0]
    out = []
    for i in range(n):
        for j in range(i + 1, n):
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            rc = radius[i] + radius[j] + cutoff
            if dx * dx + dy * dy < rc * rc:
                out.append((i, j))
    return out


def pairs_within(x, radius, gap: float) -> np.ndarray:
    """All pairs (k, 2) of row indices with |x_i - x_j| < r_i + r_j + gap, by cell list."""
    n = x.shape[0]
    pid = np.arange(n)
    cell_start = np.zeros(cell_capacity(n), np.int64)
    order, nx, ny = spatial_order(x, radius, pid, gap, cell_start)
    xs, rs = np.ascontiguousarray(x[order]), np.ascontiguousarray(radius[order])
    start = np.zeros(n + 1, np.int64)
    cap = 4 * n + 64
    while True:
        partner = np.zeros(cap, np.int64)
        npair = build_pairs(xs, rs, gap, cell_start, nx, ny, start, partner)
        if npair >= 0:
            break
        cap = -npair
    owner = np.repeat(np.arange(n), np.diff(start))
    return np.column_stack([order[owner], order[partner[:npair]]])


def suggested_capacity(n: int, pairs: int) -> int:
    """Pair-list capacity with head-room (reallocations are rare and logged)."""
    return int(max(64, math.ceil(1.3 * pairs)))
