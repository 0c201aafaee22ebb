"""Wall contacts: the per-chunk pass of ``second_half`` over the walls, and its culling.

Particles go through the walls in chunks of WCHUNK (a few cells of one column,
in cell order); per chunk ``wchunk`` holds the box of the positions at the last rebuild, the
reach (largest radius + half the skin: no particle is further than half the skin from its
position at the rebuild when forces are evaluated) and, per wall, the contacts it had at the
last evaluation (a chunk without contacts holds no wall history).
"""

from __future__ import annotations

import math

from numba import njit, prange

from ..contact.normal import LUDING
from ..contact.pair import H_DMAX, H_FD, H_FT, H_MR, contact_force
from ..kernel_cache import keyed
from ..shapes import box_near, wall_gap

WCHUNK = 64
WC_XMIN = 0
WC_XMAX = 1
WC_YMIN = 2
WC_YMAX = 3
WC_REACH = 4
WC_NCONTACT = 5  # + wall index
MAX_CULL_WALLS = 63  # walls are culled (and their history moved sparsely) up to this many


def chunk_shape(n: int, nwall: int) -> tuple[int, int]:
    """Shape of the ``wchunk`` array for n particles and nwall walls."""
    return max((n + WCHUNK - 1) // WCHUNK, 1), WC_NCONTACT + nwall


@keyed
@njit(cache=True, parallel=True)
def wall_touch(wall_hist, wtouch):
    """wtouch[i]: bit w set where particle i's history with wall w is not zero (walls
    0..MAX_CULL_WALLS-1). The step then keeps the bits: set at a contact, cleared (with the
    history) when the contact opens."""
    for i in prange(wall_hist.shape[0]):
        bits = 0
        for w in range(wall_hist.shape[1]):
            for col in range(wall_hist.shape[2]):
                if wall_hist[i, w, col] != 0.0:
                    bits |= 1 << w
        wtouch[i] = bits


@njit(cache=True, parallel=True)
def chunk_bounds(xbuild, radius, wtouch, nw, skin, wchunk):
    """Fill ``wchunk`` (see WC_*) after a rebuild, from the rebuild positions and the wall
    contact flags ``wtouch`` (see ``wall_touch``)."""
    n = xbuild.shape[0]
    for c in prange((n + WCHUNK - 1) // WCHUNK):
        xmin = ymin = math.inf
        xmax = ymax = -math.inf
        rmax = 0.0
        for w in range(nw):
            wchunk[c, WC_NCONTACT + w] = 0.0
        for i in range(c * WCHUNK, min(n, (c + 1) * WCHUNK)):
            xmin = min(xmin, xbuild[i, 0])
            xmax = max(xmax, xbuild[i, 0])
            ymin = min(ymin, xbuild[i, 1])
            ymax = max(ymax, xbuild[i, 1])
            rmax = max(rmax, radius[i])
            bits = wtouch[i]
            if bits != 0:
                for w in range(nw):
                    if bits & (1 << w):
                        wchunk[c, WC_NCONTACT + w] += 1.0
        wchunk[c, WC_XMIN] = xmin
        wchunk[c, WC_XMAX] = xmax
        wchunk[c, WC_YMIN] = ymin
        wchunk[c, WC_YMAX] = ymax
        # rounding slack: the corner test and a particle's distance round differently
        slack = 1e-12 * (abs(xmin) + abs(xmax) + abs(ymin) + abs(ymax) + rmax + skin)
        wchunk[c, WC_REACH] = rmax + 0.5 * skin + slack


@njit(cache=True, inline="always")
def wall_chunk(LAW, cull, b, c, i0, i1, x, v, omega, force, torque, radius, mass, mat, wall_p,
               wall_geo, wall_v, wall_mat, wall_hist, coef, dt, wblock, wchunk, wtouch, e_damp,
               e_slip, e_roll, e_hyst):
    """The contacts of particles i0..i1-1 (chunk ``c`` of block ``b``) with the walls: forces
    added into ``force``/``torque``, the walls' reactions into ``wblock[b]`` (their work is
    booked from them, ``step._reduce``), the chunk's contact counts into ``wchunk``; with
    ``cull``, a wall the chunk cannot touch (and has no history with) is skipped and the
    flags ``wtouch`` are kept. Returns the
    dissipation sums (dashpot, slip, rolling, hysteresis), ``e_damp`` ... ``e_hyst`` added
    to in the contacts' order. Only Luding's law has the history column H_DMAX, and only a
    model with rolling resistance (or Luding's) the column H_MR.

    (Fewer than 30 arguments: CPython passes more as ``*args``, which numba cannot inline.)"""
    nw = wall_p.shape[0]
    luding = LAW == LUDING
    rolling = wall_hist.shape[2] > H_MR
    for w in range(nw):
        if cull and wchunk[c, WC_NCONTACT + w] == 0.0:
            # the shape's distance to the chunk's box, against its reach
            near = box_near(wall_p, wall_geo, w, wchunk[c, WC_XMIN], wchunk[c, WC_XMAX],
                            wchunk[c, WC_YMIN], wchunk[c, WC_YMAX])
            if near > wchunk[c, WC_REACH]:
                continue
        ncontact = 0
        bit = 1 << w
        for i in range(i0, i1):
            nx, ny, dist, ov, r_eff = wall_gap(x, radius, wall_p, wall_geo, i, w)
            if ov <= 0.0:
                if wall_hist[i, w, H_FT] != 0.0 or wall_hist[i, w, H_FD] != 0.0:
                    wall_hist[i, w, H_FT] = 0.0
                    wall_hist[i, w, H_FD] = 0.0
                if rolling and wall_hist[i, w, H_MR] != 0.0:
                    wall_hist[i, w, H_MR] = 0.0
                if luding:
                    wall_hist[i, w, H_DMAX] = 0.0
                if cull and wtouch[i] & bit:
                    wtouch[i] ^= bit
                continue
            ncontact += 1
            if cull:
                wtouch[i] |= bit
            dvx = v[i, 0] - wall_v[w, 0]
            dvy = v[i, 1] - wall_v[w, 1]
            vn = dvx * nx + dvy * ny
            vt = -dvx * ny + dvy * nx - dist * omega[i]
            wm = wall_mat[w] if wall_mat[w] >= 0 else mat[i]
            fn, ft, mr, dm, fd, ed, es, er, eh = contact_force(
                LAW, coef[mat[i], wm], ov, vn, vt, omega[i], mass[i], r_eff,
                wall_hist[i, w, H_FT], wall_hist[i, w, H_MR] if rolling else 0.0,
                wall_hist[i, w, H_DMAX] if luding else 0.0, wall_hist[i, w, H_FD], dt)
            wall_hist[i, w, H_FT] = ft
            wall_hist[i, w, H_FD] = fd
            if rolling:
                wall_hist[i, w, H_MR] = mr
            if luding:
                wall_hist[i, w, H_DMAX] = dm
            e_damp += ed
            e_slip += es
            e_roll += er
            e_hyst += eh
            wfx = fn * nx - ft * ny
            wfy = fn * ny + ft * nx
            force[i, 0] += wfx
            force[i, 1] += wfy
            torque[i] += mr - dist * ft
            wblock[b, w, 0] -= wfx
            wblock[b, w, 1] -= wfy
        wchunk[c, WC_NCONTACT + w] = ncontact
    return e_damp, e_slip, e_roll, e_hyst
