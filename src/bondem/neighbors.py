"""Neighbour search: cell list + half Verlet list with a skin, O(N) per rebuild.

At every rebuild the particles are reordered into cell order, which keeps neighbours close in
memory and makes the order canonical: it depends only on the positions, never on the order
the particles had before. Cells are grouped into tiles: vertical bands of ``tile_width(nx)``
cell columns; tiles come left to right, the cells of a tile row by row (left to right in a
row), ids ascending inside a cell. A particle's neighbours then sit a few cells away in
memory, not a whole column away (at 10^6 disks a column is ~1000 cells: the force loop would
re-read every particle from L2 instead of L1); narrow tiles keep enough of them for the
thread strips on small systems (width 1 there: plain column-major cells).

The list is a compact CSR half list: ``partner[start[i]:start[i+1]]`` holds the partners
j > i of owner i, each pair once, with its history row ``hist[k]`` aligned. Every partner lies
in the owner's tile or the next one, which the parallel force loop relies on (see
``engine``).

History survives rebuilds by matching pairs through the stable particle ids; a history column
whose value changes sign when the two particles of a pair are swapped is flagged in
``hist_flip`` (the rolling moment: yes; the tangential force in 2D: no).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

NSTRIPS_MAX = 16  # fixed: the decomposition (hence summation order) never depends on threads
TILE_MAX = 8  # widest tile [cell columns]
TILES_PER_STRIP = 4  # fewest tiles per thread strip wanted (granularity of the balancing)


@njit(cache=True, inline="always")
def tile_width(nx):
    """Cell columns per tile for a grid nx cells wide (a function of the grid only)."""
    return min(TILE_MAX, max(1, nx // (TILES_PER_STRIP * NSTRIPS_MAX)))


@njit(cache=True, inline="always")
def cell_index(cx, cy, nx, ny, tw):
    """Index of cell (cx, cy) in tile order (see the module doc)."""
    t = cx // tw
    width = min(tw, nx - t * tw)
    return t * tw * ny + cy * width + (cx - t * tw)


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
    """Canonical tile order: returns (order, nx, ny) with order[new] = current index.

    ``cell_start`` (size >= nx*ny+1, see ``cell_capacity``) receives the CSR of cells in the
    new order. Inside a cell particles are sorted by id, so the result depends only on
    positions. The particles are counted into cells in their current order (which, between
    rebuilds, is nearly the new one: the passes run almost sequentially through memory), then
    each cell, a handful of particles, is sorted by id.
    """
    n = x.shape[0]
    x0, y0, cs, nx, ny = cell_grid(x, radius, skin)
    tw = tile_width(nx)
    inv_cs = 1.0 / cs
    cell = np.empty(n, np.int64)
    for i in range(n):
        cx = min(int((x[i, 0] - x0) * inv_cs), nx - 1)
        cy = min(int((x[i, 1] - y0) * inv_cs), ny - 1)
        cell[i] = cell_index(cx, cy, nx, ny, tw)
    return sort_by_cell(cell, nx * ny, pid, cell_start), nx, ny


@njit(cache=True)
def sort_by_cell(cell, ncell, pid, cell_start):
    """The order (order[new] = current index) of particles in cells ``cell`` (tile order
    indices, < ncell), by id inside a cell; fills ``cell_start`` with the cells' CSR."""
    n = cell.shape[0]
    cell_start[: ncell + 1] = 0
    for i in range(n):
        cell_start[cell[i] + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ncell].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    for c in range(ncell):  # insertion sort by id inside each cell
        for q in range(cell_start[c] + 1, cell_start[c + 1]):
            i = order[q]
            key = pid[i]
            r = q - 1
            while r >= cell_start[c] and pid[order[r]] > key:
                order[r + 1] = order[r]
                r -= 1
            order[r + 1] = i
    return order


def cell_capacity(n: int) -> int:
    """Size of the ``cell_start`` buffer needed by ``spatial_order`` for n particles."""
    return 2 * n + 64 + 1


@njit(cache=True, inline="always")
def _scan(i, xi, yi, ri, lo, hi, x, radius, partner, npair, cap):
    """Append the j in [lo, hi) closer to particle i than r_i + r_j + skin (ri: r_i + skin)."""
    for j in range(lo, hi):
        dx = xi - x[j, 0]
        dy = yi - x[j, 1]
        rc = ri + radius[j]
        if dx * dx + dy * dy < rc * rc:
            if npair < cap:
                partner[npair] = j
            npair += 1
    return npair


@njit(cache=True)
def build_pairs(x, radius, skin, cell_start, nx, ny, start, partner):
    """Fill the half Verlet list (pairs closer than r_i + r_j + skin) in tile order.

    Each owner scans the cells after its own in memory order among its 8 neighbours: the
    rest of its cell and the next cell of its row in the tile, the three cells above it in
    the tile and, from a tile's last column, the three cells beside it in the next tile's
    first column. Every pair of neighbouring cells is scanned once.

    Returns the number of pairs, or -(pairs needed) if ``partner`` is too small (the list is
    then incomplete and must be rebuilt after reallocation: contacts are never dropped).
    """
    n = x.shape[0]
    cap = partner.shape[0]
    tw = tile_width(nx)
    npair = 0
    for t in range((nx + tw - 1) // tw):
        width = min(tw, nx - t * tw)
        base = t * tw * ny
        nbase = base + width * ny  # the next tile
        nwidth = min(tw, nx - (t + 1) * tw)  # its width (<= 0: none)
        for cy in range(ny):
            for u in range(width):
                c = base + cy * width + u
                # rest of this cell, then the next cell of the row (contiguous)
                hi_row = cell_start[c + 2] if u + 1 < width else cell_start[c + 1]
                if cy + 1 < ny:  # the row above: columns u-1 .. u+1 of the tile
                    lo_up = cell_start[base + (cy + 1) * width + max(u - 1, 0)]
                    hi_up = cell_start[base + (cy + 1) * width + min(u + 1, width - 1) + 1]
                else:
                    lo_up = hi_up = 0
                edge = u == width - 1 and nwidth > 0
                for i in range(cell_start[c], cell_start[c + 1]):
                    start[i] = npair
                    xi = x[i, 0]
                    yi = x[i, 1]
                    ri = radius[i] + skin
                    npair = _scan(i, xi, yi, ri, i + 1, hi_row, x, radius, partner, npair, cap)
                    npair = _scan(i, xi, yi, ri, lo_up, hi_up, x, radius, partner, npair, cap)
                    if edge:  # the next tile's first column, rows cy-1 .. cy+1
                        for r in range(max(cy - 1, 0), min(cy + 1, ny - 1) + 1):
                            cn = nbase + r * nwidth
                            npair = _scan(i, xi, yi, ri, cell_start[cn], cell_start[cn + 1],
                                          x, radius, partner, npair, cap)
    start[n] = npair
    if npair > cap:
        return -npair
    return npair


@njit(cache=True)
def remap_history(old_of_new, start_old, partner_old, hist_old, hist_flip, start, partner,
                  hist):
    """Carry each pair's history from the old list to the new one.

    ``old_of_new[a]``: the old list's row of the particle now at a (-1: it was not in the old
    list). Read through it, the old rows are visited almost in order."""
    n = old_of_new.shape[0]
    nh = hist.shape[1]
    for a in range(n):
        oa = old_of_new[a]
        for k in range(start[a], start[a + 1]):
            for h in range(nh):
                hist[k, h] = 0.0
            if oa < 0:
                continue
            ob = old_of_new[partner[k]]
            if ob < 0:
                continue
            # the pair sits in the row of the lower old index, or (across a periodic
            # boundary) of the higher: a pair stored the other way round is flipped
            lo, hi = (oa, ob) if oa < ob else (ob, oa)
            q = find_row(start_old, partner_old, lo, hi)
            if q >= 0:
                flip = lo != oa
            else:
                q = find_row(start_old, partner_old, hi, lo)
                flip = hi != oa
            if q >= 0:
                for h in range(nh):
                    hist[k, h] = hist_old[q, h] * (hist_flip[h] if flip else 1.0)


@njit(cache=True, inline="always")
def _holds_history(hist, k):
    """Whether row k of ``hist`` has any bit set (a -0.0 counts: the row is kept exactly)."""
    for c in range(hist.shape[1]):
        h = hist[k, c]
        if h != 0.0 or math.copysign(1.0, h) < 0.0:
            return True
    return False


@njit(cache=True)
def touched_rows(start, partner, hist):
    """The list ``start``, ``partner``, ``hist`` restricted to its rows that hold history
    (the contacts and bonds): (start, partner, hist) of that smaller list over the same
    owners, which ``remap_history`` reads as it reads the whole list, to the same
    trajectory (a row of zeros carries nothing; only the sign of the zeros of a pair apart
    whose labels swapped may differ: +0.0 where the whole list gave -0.0). A rebuild
    compacts the old list so, then writes the new one over it: no second list of the full
    capacity is kept (memory, issue 32)."""
    n = start.shape[0] - 1
    m = 0
    for a in range(n):
        for k in range(start[a], start[a + 1]):
            if _holds_history(hist, k):
                m += 1
    cstart = np.empty(n + 1, np.int64)
    cpartner = np.empty(m, np.int64)
    chist = np.empty((m, hist.shape[1]))
    m = 0
    for a in range(n):
        cstart[a] = m
        for k in range(start[a], start[a + 1]):
            if _holds_history(hist, k):
                cpartner[m] = partner[k]
                for c in range(hist.shape[1]):
                    chist[m, c] = hist[k, c]
                m += 1
    cstart[n] = m
    return cstart, cpartner, chist


@njit(cache=True)
def restore_rows(cstart, cpartner, chist, start, partner, hist):
    """The compacted list of ``touched_rows`` written back as the list (after an overflow
    of the new one: the retry's rebuild reads it; no step does)."""
    m = cpartner.shape[0]
    start[: cstart.shape[0]] = cstart
    partner[:m] = cpartner
    hist[:m] = chist


@njit(cache=True, inline="always")
def find_row(start, partner, a, b):
    """Row of the list holding partner b of owner a, -1 if none (of the pairs' list, or of
    the 3D walls' list, whose partners are walls: ``spheres.wall_list``)."""
    for q in range(start[a], start[a + 1]):
        if partner[q] == b:
            return q
    return -1


@njit(cache=True)
def make_strips(start, cell_start, nx, ny, strips, periodic):
    """Split owners into at most NSTRIPS_MAX x-strips of whole tiles, balanced by pair count.
    Writes particle bounds into ``strips`` and returns the number of strips. ``periodic``:
    the last tile's partners are in the first: an even number of strips (or one) keeps the
    first and the last strips out of the same phase."""
    tw = tile_width(nx)
    ntile = (nx + tw - 1) // tw
    ns = min(NSTRIPS_MAX, ntile)
    if periodic and ns > 1 and ns % 2 == 1:
        ns -= 1
    total = start[start.shape[0] - 1]
    t = 0
    strips[0] = 0
    for s in range(1, ns):
        target = total * s / ns
        t = max(t + 1, 1)
        while t < ntile - (ns - s) and start[cell_start[t * tw * ny]] < target:
            t += 1
        strips[s] = cell_start[t * tw * ny]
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
