"""Neighbour search in the periodic cell: the cell list of ``neighbors`` on a grid of the
cell's fractional coordinates, with the stencil wrapped around both directions.

The grid has nx x ny cells of the parallelogram (nx = perpendicular width across a1 over the
search reach 2 rmax + skin, at least 3 in each direction: two particles within the reach
are then in neighbouring cells, and a pair is reached through one image only), in the same
tile order as the walled search. The half stencil is that of ``neighbors.build_pairs``; a
scan that leaves the grid comes back on the other side, with the image shift s of the
partner (its position there is x_j + h s) stored per pair as ``cell.image_code``. Across the
wrap a partner can come before its owner in memory: the list holds each pair once, in
either particle's row (``neighbors.remap_history`` and ``bonds.table.mark_bonds`` look in
both). The last tile's partners are in the first tile: the strips then come in an even
number (``neighbors.make_strips``), which keeps the parallel force loop race-free.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..neighbors import _scan, cell_index, sort_by_cell, tile_width
from .cell import CV_H, CV_HBI


@njit(cache=True)
def periodic_grid(n, rmax, skin, cellv):
    """(nx, ny) of the search grid; (0, 0) if the cell is narrower than three reaches."""
    h00, h01, h10, h11 = cellv[CV_H], cellv[CV_H + 1], cellv[CV_H + 2], cellv[CV_H + 3]
    area = abs(h00 * h11 - h01 * h10)
    reach = 2.0 * rmax + skin
    fx = area / math.hypot(h01, h11) / reach
    fy = area / math.hypot(h00, h10) / reach
    if not (fx >= 3.0 and fy >= 3.0):
        return 0, 0
    nx = int(min(fx, 1e9))
    ny = int(min(fy, 1e9))
    limit = 2 * n + 64  # an empty cell costs a visit: no more cells than particles
    while nx * ny > limit and (nx > 3 or ny > 3):
        nx = max(3, int(nx / 1.5))
        ny = max(3, int(ny / 1.5))
    return nx, ny


@njit(cache=True)
def periodic_order(x, radius, pid, skin, cellv, cell_start):
    """Canonical tile order of particles already wrapped into the cell (see
    ``neighbors.spatial_order``): (order, nx, ny), nx = 0 if the cell is too small."""
    n = x.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, radius[i])
    nx, ny = periodic_grid(n, rmax, skin, cellv)
    if nx == 0:
        return np.arange(n), 0, 0
    tw = tile_width(nx)
    i00, i01 = cellv[CV_HBI], cellv[CV_HBI + 1]
    i10, i11 = cellv[CV_HBI + 2], cellv[CV_HBI + 3]
    cell = np.empty(n, np.int64)
    for i in range(n):
        u = i00 * x[i, 0] + i01 * x[i, 1]
        w = i10 * x[i, 0] + i11 * x[i, 1]
        cx = min(max(int(u * nx), 0), nx - 1)
        cy = min(max(int(w * ny), 0), ny - 1)
        cell[i] = cell_index(cx, cy, nx, ny, tw)
    return sort_by_cell(cell, nx * ny, pid, cell_start), nx, ny


@njit(cache=True, inline="always")
def _scan_image(i, xi, yi, ri, lo, hi, x, radius, partner, pshift, code, img, npair, cap):
    """``neighbors._scan`` against the images x_j + img[code]; records the code per pair."""
    k0 = npair
    npair = _scan(i, xi - img[code, 0], yi - img[code, 1], ri, lo, hi, x, radius, partner,
                  npair, cap)
    for k in range(k0, min(npair, cap)):
        pshift[k] = code
    return npair


@njit(cache=True)
def build_pairs_periodic(x, radius, skin, cell_start, nx, ny, start, partner, pshift, img):
    """The half Verlet list of the periodic cell (``neighbors.build_pairs``' stencil, wrapped).

    Within a tile: the rest of the cell and the next cell of the row (never across the
    wrap: a tile is at most the grid), the three cells of the row above (row 0 above the
    top row, shift (0, 1)); from a tile's last column, rows cy-1 .. cy+1 of the next tile's
    first column (the first tile after the last, shift (1, ·)). Returns the number of pairs,
    or -(pairs needed) when ``partner`` is too small."""
    n = x.shape[0]
    cap = partner.shape[0]
    tw = tile_width(nx)
    ntile = (nx + tw - 1) // tw
    npair = 0
    for t in range(ntile):
        width = min(tw, nx - t * tw)
        base = t * tw * ny
        last = t == ntile - 1
        tn = 0 if last else t + 1
        nbase = tn * tw * ny
        nwidth = min(tw, nx - tn * tw)
        sx = 1 if last else 0
        for cy in range(ny):
            top = cy == ny - 1
            up = 0 if top else cy + 1
            for u in range(width):
                c = base + cy * width + u
                hi_row = cell_start[c + 2] if u + 1 < width else cell_start[c + 1]
                lo_up = cell_start[base + up * width + max(u - 1, 0)]
                hi_up = cell_start[base + up * width + min(u + 1, width - 1) + 1]
                code_up = 4 + (1 if top else 0)  # (0 + 1) * 3 + (sy + 1)
                edge = u == width - 1
                for i in range(cell_start[c], cell_start[c + 1]):
                    start[i] = npair
                    xi = x[i, 0]
                    yi = x[i, 1]
                    ri = radius[i] + skin
                    npair = _scan_image(i, xi, yi, ri, i + 1, hi_row, x, radius, partner,
                                        pshift, 4, img, npair, cap)
                    npair = _scan_image(i, xi, yi, ri, lo_up, hi_up, x, radius, partner,
                                        pshift, code_up, img, npair, cap)
                    if edge:
                        for dr in range(-1, 2):
                            r = cy + dr
                            sy = 0
                            if r < 0:
                                r, sy = ny - 1, -1
                            elif r >= ny:
                                r, sy = 0, 1
                            cn = nbase + r * nwidth
                            npair = _scan_image(i, xi, yi, ri, cell_start[cn],
                                                cell_start[cn + 1], x, radius, partner,
                                                pshift, (sx + 1) * 3 + (sy + 1), img, npair,
                                                cap)
    start[n] = npair
    if npair > cap:
        return -npair
    return npair


def periodic_pairs_within(x, radius, gap: float, cellv: np.ndarray) -> tuple[np.ndarray,
                                                                            np.ndarray]:
    """All pairs (k, 2) of row indices of particles (inside the cell) whose nearest images
    are closer than r_i + r_j + gap, and the image code of the second's image."""
    from ..neighbors import cell_capacity
    from .cell import cell_images

    n = x.shape[0]
    cv = cellv.copy()
    hb = np.linalg.inv(cv[CV_H:CV_H + 4].reshape(2, 2))
    cv[CV_HBI:CV_HBI + 4] = hb.ravel()
    cell_start = np.zeros(cell_capacity(n), np.int64)
    order, nx, ny = periodic_order(x, radius, np.arange(n), gap, cv, cell_start)
    if nx == 0:
        raise ValueError("the cell is narrower than three times (2 rmax + gap)")
    xs, rs = np.ascontiguousarray(x[order]), np.ascontiguousarray(radius[order])
    img = np.zeros((9, 2))
    cell_images(cv, img)
    start = np.zeros(n + 1, np.int64)
    cap = 4 * n + 64
    while True:
        partner = np.zeros(cap, np.int64)
        pshift = np.zeros(cap, np.int8)
        npair = build_pairs_periodic(xs, rs, gap, cell_start, nx, ny, start, partner, pshift,
                                     img)
        if npair >= 0:
            break
        cap = -npair
    owner = np.repeat(np.arange(n), np.diff(start))
    return (np.column_stack([order[owner], order[partner[:npair]]]),
            pshift[:npair].copy())
