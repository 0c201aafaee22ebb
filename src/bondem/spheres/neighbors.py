"""Neighbour search of spheres: a 3D cell list and a half Verlet list with a skin, rebuilt
in O(N), with the particles sorted into cell order at every rebuild.

Cells are cubes of side 2 r_max + skin on the bounding box of the centres (coarsened when a
sparse cloud would need more cells than 2n + 64); their order is x slowest, z fastest, so a
particle's neighbours sit a few cells away in memory; inside a cell the particles are in id
order (``bondem.neighbors.sort_by_cell``, shared with 2D), so the order is canonical: it
depends on the positions only, never on the order before.

The list is a CSR half list: ``partner[start[i]:start[i+1]]`` holds the partners j > i (row
indices in the sorted order) of owner i closer than r_i + r_j + skin, ascending; its history
row ``hist[k]`` is aligned. ``reverse_index`` adds the CSR of the pairs by partner
(``rstart``, ``rpair``: the pairs k where particle j is the partner, k ascending), which the
force reduction reads (``spheres.forces``). The history survives rebuilds through the
stable ids (``bondem.neighbors.remap_history``, shared with 2D).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernel_cache import keyed
from ..neighbors import sort_by_cell


@njit(cache=True)
def cell_grid3(x, radius, skin):
    """(origin x0, y0, z0, cell size, nx, ny, nz) of the grid covering the centres."""
    n = x.shape[0]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    rmax = 0.0
    for i in range(n):
        for c in range(3):
            lo[c] = min(lo[c], x[i, c])
            hi[c] = max(hi[c], x[i, c])
        rmax = max(rmax, radius[i])
    cs = 2.0 * rmax + skin
    if n == 0:
        return 0.0, 0.0, 0.0, cs, 1, 1, 1
    f = (hi - lo) / cs
    for c in range(3):
        if not (0.0 <= f[c] < 1e12):
            raise ValueError("cell_grid3: coordinates not finite or too far apart (bondem "
                             "validates positions before any kernel)")
    limit = 2 * n + 64
    while (math.floor(f[0]) + 1.0) * (math.floor(f[1]) + 1.0) * (math.floor(f[2]) + 1.0) \
            > limit:
        cs *= 1.5
        f = (hi - lo) / cs
    return lo[0], lo[1], lo[2], cs, int(f[0]) + 1, int(f[1]) + 1, int(f[2]) + 1


@keyed
@njit(cache=True)
def spatial_order3(x, radius, pid, skin, cell_start):
    """Canonical cell order: (order, nx, ny, nz), order[new] = current index; fills
    ``cell_start`` (size >= 2n + 65) with the cells' CSR in the new order."""
    n = x.shape[0]
    x0, y0, z0, cs, nx, ny, nz = cell_grid3(x, radius, skin)
    inv = 1.0 / cs
    cell = np.empty(n, np.int64)
    for i in range(n):
        cx = min(int((x[i, 0] - x0) * inv), nx - 1)
        cy = min(int((x[i, 1] - y0) * inv), ny - 1)
        cz = min(int((x[i, 2] - z0) * inv), nz - 1)
        cell[i] = (cx * ny + cy) * nz + cz
    return sort_by_cell(cell, nx * ny * nz, pid, cell_start), nx, ny, nz


def cell_capacity3(n: int) -> int:
    """Size of the ``cell_start`` buffer ``spatial_order3`` needs for n particles."""
    return 2 * n + 64 + 1


@keyed
@njit(cache=True)
def build_pairs3(x, radius, skin, cell_start, nx, ny, nz, start, partner):
    """Fill the half list (pairs closer than r_i + r_j + skin, j > i) of particles in cell
    order: owner i scans the 27 cells around its own and keeps the partners after it. The
    partners of an owner come out ascending (cells ascending, then rows in a cell). Returns
    the number of pairs, or -(pairs needed) if ``partner`` is too small (the list is then
    incomplete: reallocate and rebuild; contacts are never dropped)."""
    n = x.shape[0]
    cap = partner.shape[0]
    npair = 0
    for cx in range(nx):
        for cy in range(ny):
            for cz in range(nz):
                c = (cx * ny + cy) * nz + cz
                for i in range(cell_start[c], cell_start[c + 1]):
                    start[i] = npair
                    xi = x[i, 0]
                    yi = x[i, 1]
                    zi = x[i, 2]
                    ri = radius[i] + skin
                    for ax in range(max(cx - 1, 0), min(cx + 2, nx)):
                        for ay in range(max(cy - 1, 0), min(cy + 2, ny)):
                            base = (ax * ny + ay) * nz
                            lo = cell_start[base + max(cz - 1, 0)]
                            hi = cell_start[base + min(cz + 2, nz)]
                            for j in range(max(lo, i + 1), hi):
                                dx = xi - x[j, 0]
                                dy = yi - x[j, 1]
                                dz = zi - x[j, 2]
                                rc = ri + radius[j]
                                if dx * dx + dy * dy + dz * dz < rc * rc:
                                    if npair < cap:
                                        partner[npair] = j
                                    npair += 1
    start[n] = npair
    if npair > cap:
        return -npair
    return npair


@keyed
@njit(cache=True)
def reverse_index(start, partner, npair, rstart, rpair):
    """The pairs by partner: rpair[rstart[j]:rstart[j+1]] are the k (ascending) with
    partner[k] = j (the counting sort of ``sort_by_cell``, the pairs' partners as cells)."""
    n = start.shape[0] - 1
    rpair[:npair] = sort_by_cell(partner[:npair], n, np.arange(npair), rstart)


def brute_force_pairs3(x: np.ndarray, radius: np.ndarray, cutoff: float) -> set:
    """All pairs (i, j), i < j, with |x_i - x_j| < r_i + r_j + cutoff (O(N²), for tests)."""
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    rc = radius[:, None] + radius[None, :] + cutoff
    i, j = np.nonzero(np.triu(d < rc, 1))
    return set(zip(i.tolist(), j.tolist(), strict=True))


def pairs_within3(x: np.ndarray, radius: np.ndarray, gap: float) -> np.ndarray:
    """All pairs (k, 2) of row indices, lower first, with |x_i - x_j| < r_i + r_j + gap, by
    the cell list (``build_pairs3``), sorted."""
    n = x.shape[0]
    cell_start = np.zeros(cell_capacity3(n), np.int64)
    order, nx, ny, nz = spatial_order3(x, radius, np.arange(n), gap, cell_start)
    xs, rs = np.ascontiguousarray(x[order]), np.ascontiguousarray(radius[order])
    start = np.zeros(n + 1, np.int64)
    cap = 8 * n + 64
    while True:
        partner = np.zeros(cap, np.int64)
        npair = build_pairs3(xs, rs, gap, cell_start, nx, ny, nz, start, partner)
        if npair >= 0:
            break
        cap = -npair
    owner = np.repeat(np.arange(n), np.diff(start))
    pairs = np.sort(np.column_stack([order[owner], order[partner[:npair]]]), axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
