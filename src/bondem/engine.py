"""The compiled time step: velocity Verlet with rotation, neighbour rebuilds, contact forces.

Everything between two Python callbacks runs in ``run_steps``. Threads: the pair loop runs
owners in x-strips of cell tiles (``neighbors.make_strips``); even strips first, then odd
strips. A pair's partner lies in its owner's tile or the next one, so two strips of the same
parity never touch the same particle: forces are added in place without buffers or atomics,
and every particle receives its contributions in an order fixed by the strips, which do not
depend on the number of threads. Energies and wall forces are summed per strip / per block
and reduced in a fixed order, so trajectories are bitwise identical for any thread count.
"""

from __future__ import annotations

import hashlib
import math
from types import SimpleNamespace

import numpy as np
from numba import njit, prange

try:  # numba's cache class (private API): without it, only the per-process cache is lost
    from numba.core.caching import FunctionCache
except ImportError:  # pragma: no cover - a numba that moved it
    FunctionCache = None

from .bonds.kernel import bond_pass, mark_bonds
from .contact.normal import HERTZ, LINEAR, LUDING
from .contact.pair import H_BOND, H_DMAX, H_FT, H_MR, contact_force, contact_reach
from .neighbors import build_pairs, make_strips, remap_history, spatial_order

FIX_X = 1  # velocity component x held at its prescribed value
FIX_Y = 2
FIX_ROT = 4
BLOCK = 1024  # particles per block of the integration passes

# accumulated energy terms (index in the ``energy`` array) [J]
E_DAMP = 0  # dissipated by contact dashpots
E_SLIP = 1  # dissipated by Coulomb slip
E_ROLL = 2  # dissipated by rolling friction
E_LOCAL = 3  # dissipated by local (Cundall) damping
W_GRAV = 4  # work of gravity
W_EXT = 5  # work of external forces, moving walls and prescribed velocities
E_HYST = 6  # dissipated by plastic hysteresis of contacts (Luding)
NENERGY = 7

# integer status words in ``nbr_info``
I_NPAIR = 0
I_NSTRIP = 1
I_NBUILD = 2
I_NEEDED = 3  # > 0: the pair list overflowed and needs this capacity
I_NX = 4
I_NY = 5
NINFO = 6

# return codes of run_steps
DONE = 0
OVERFLOW = 1
LOG_FULL = 2  # the break log needs flushing
BLOWUP = 3  # a displacement is NaN or absurd: stop before the cell grid sees it


@njit(cache=True)
def _permute2(a, order):
    a[:] = a[order]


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


@njit(cache=True)
def rebuild(x, v, theta, omega, force, torque, radius, mass, inertia, mat, pid, dof, fext,
            text, xbuild, wall_hist, wtouch, sparse, in_list_order, skin, start, partner, hist,
            start2, partner2, hist2, pos_of_id, hist_flip, cell_start, strips, info, bint, bref,
            bij):
    """Sort particles into cell order, rebuild the list and carry the history over.

    ``sparse``: ``wtouch`` flags every particle whose wall history is not zero (see
    ``wall_touch``); only those rows of ``wall_hist`` are moved, instead of the whole array.
    ``in_list_order``: the particles are in the order of the current list, so row i of the
    list is particle i (inside a run; not after a reorder to ids, nor on the retry after an
    overflow, which comes after the particles were sorted).

    Returns False on overflow (``info[I_NEEDED]`` then says the capacity to allocate); the
    current list and ``pos_of_id`` are left untouched so the history is not lost.
    """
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
    npair = build_pairs(x, radius, skin, cell_start, nx, ny, start2, partner2)
    if npair < 0:
        info[I_NEEDED] = -npair
        return False
    n_old = start.shape[0] - 1
    old_of_new = np.empty(n, np.int64)  # the old list's row of each particle
    if in_list_order:
        old_of_new[:] = order
    else:
        for a in range(n):
            o = pos_of_id[pid[a]]
            old_of_new[a] = o if o < n_old else -1
    remap_history(old_of_new, start, partner, hist, hist_flip, start2, partner2, hist2)
    start[: n + 1] = start2[: n + 1]
    partner[:npair] = partner2[:npair]
    hist[:npair] = hist2[:npair]
    for a in range(n):
        pos_of_id[pid[a]] = a
    mark_bonds(bint, bref, radius, pos_of_id, start, partner, hist, bij)
    xbuild[:] = x
    info[I_NPAIR] = npair
    info[I_NSTRIP] = make_strips(start[: n + 1], cell_start, nx, ny, strips)
    info[I_NBUILD] += 1
    info[I_NEEDED] = 0
    info[I_NX] = nx
    info[I_NY] = ny
    return True


@njit(cache=True, inline="always")
def _local_damping(f, vel, alpha, dt):
    """Cundall's non-viscous local damping f - α|f| sign(v); returns (f', dissipated).

    Branch-free in the sign of v (selects, not jumps): velocity signs are random, and a
    mispredicted branch per DOF and half-step cost more than the rest of the update."""
    if alpha == 0.0:
        return f, 0.0
    fd = alpha * abs(f)
    sgn = np.float64(vel > 0.0) - np.float64(vel < 0.0)
    return f - fd * sgn, fd * abs(vel) * dt


@njit(cache=True, inline="always")
def _free_kick(vx, vy, wi, fx, fy, tq, h_m, h_i, alpha, h):
    """Half-kick of a particle without prescribed DOFs: the velocities after it and the
    local damping dissipation (the same operations as ``_kick_drift``'s)."""
    if alpha == 0.0:
        return vx + h_m * fx, vy + h_m * fy, wi + h_i * tq, 0.0
    fx2, ex = _local_damping(fx, vx, alpha, h)
    fy2, ey = _local_damping(fy, vy, alpha, h)
    tq2, ew = _local_damping(tq, wi, alpha, h)
    return vx + h_m * fx2, vy + h_m * fy2, wi + h_i * tq2, ex + ey + ew


# columns of the per-block partials ``eblock`` beyond the seven energy terms of a step: what
# the first half of the next step has already accumulated, and its largest squared
# displacement since the last rebuild
EB_NEXT_LOCAL = 7
EB_NEXT_EXT = 8
EB_DMAX = 9
NEBLOCK = 10


@njit(cache=True, inline="always")
def _kick_drift(i, x, v, theta, omega, force, torque, dof, fext, text, xbuild, fx, fy, tq,
                h_m, h_i, alpha, h, dt):
    """First half of a step for particle i: v += dt/2 F/m, x += dt v, forces zeroed.

    ``h_m`` = (dt/2)/m, ``h_i`` = (dt/2)/I. Returns (local damping dissipation, external
    work of the prescribed DOFs, squared displacement since the last rebuild). A prescribed
    DOF: the driver's work uses the trapezoid of the old and new reaction (this half, then
    the other half in the second half of the step)."""
    fl = dof[i]
    eloc = 0.0
    wext = 0.0
    if not fl & FIX_X:
        f2, e = _local_damping(fx, v[i, 0], alpha, h)
        eloc += e
        v[i, 0] += h_m * f2
    else:
        wext -= (fx - fext[i, 0]) * v[i, 0] * h
    if not fl & FIX_Y:
        f2, e = _local_damping(fy, v[i, 1], alpha, h)
        eloc += e
        v[i, 1] += h_m * f2
    else:
        wext -= (fy - fext[i, 1]) * v[i, 1] * h
    if not fl & FIX_ROT:
        t2, e = _local_damping(tq, omega[i], alpha, h)
        eloc += e
        omega[i] += h_i * t2
    else:
        wext -= (tq - text[i]) * omega[i] * h
    x[i, 0] += dt * v[i, 0]
    x[i, 1] += dt * v[i, 1]
    theta[i] += dt * omega[i]
    force[i, 0] = 0.0
    force[i, 1] = 0.0
    torque[i] = 0.0
    ddx = x[i, 0] - xbuild[i, 0]
    ddy = x[i, 1] - xbuild[i, 1]
    return eloc, wext, ddx * ddx + ddy * ddy


@njit(cache=True, parallel=True)
def first_half(x, v, theta, omega, force, torque, mass, inertia, dof, fext, text, xbuild,
               alpha, dt, eblock):
    """The first half of a step on its own (the first step of a call; later steps have it
    fused into the previous ``second_half``). Returns the largest squared displacement
    since the last rebuild."""
    n = x.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    h = 0.5 * dt
    for b in prange(nb):
        dm = 0.0
        eloc = 0.0
        wext = 0.0
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            el, we, d2 = _kick_drift(i, x, v, theta, omega, force, torque, dof, fext, text,
                                     xbuild, force[i, 0], force[i, 1], torque[i],
                                     h / mass[i], h / inertia[i], alpha, h, dt)
            eloc += el
            wext += we
            dm = max(dm, d2)
        eblock[b, EB_DMAX] = dm
        eblock[b, EB_NEXT_LOCAL] = eloc
        eblock[b, EB_NEXT_EXT] = wext
    return eblock[:nb, EB_DMAX].max()


# wall culling: particles go through the walls in chunks of WCHUNK (a few cells of one column,
# in cell order); per chunk ``wchunk`` holds the box of the positions at the last rebuild, the
# reach (largest radius + half the skin: no particle is further than half the skin from its
# position at the rebuild when forces are evaluated) and, per wall, the contacts it had at the
# last evaluation (a chunk without contacts holds no wall history)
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


@njit(cache=True)
def is_plain(dof, fext, text):
    """True when no DOF is prescribed and no external load is set."""
    for i in range(dof.shape[0]):
        if dof[i] != 0 or fext[i, 0] != 0.0 or fext[i, 1] != 0.0 or text[i] != 0.0:
            return False
    return True


@njit(cache=True)
def _reduce(energy, estrip, nstrip, eblock, nb, wblock, wall_force, nw):
    """Fixed-order sums of the per-strip and per-block partials."""
    for b in range(nb):
        energy[E_LOCAL] += eblock[b, 0]
        energy[W_GRAV] += eblock[b, 1]
        energy[W_EXT] += eblock[b, 2]
        energy[E_DAMP] += eblock[b, 3]
        energy[E_SLIP] += eblock[b, 4]
        energy[E_ROLL] += eblock[b, 5]
        energy[E_HYST] += eblock[b, 6]
    for s in range(nstrip):
        energy[E_DAMP] += estrip[s, 0]
        energy[E_SLIP] += estrip[s, 1]
        energy[E_ROLL] += estrip[s, 2]
        energy[E_HYST] += estrip[s, 3]
    for w in range(nw):
        fxw = 0.0
        fyw = 0.0
        for b in range(nb):
            fxw += wblock[b, w, 0]
            fyw += wblock[b, w, 1]
            energy[W_EXT] += wblock[b, w, 2]
        wall_force[w, 0] = fxw
        wall_force[w, 1] = fyw


def _kernels(LAW: int):
    """The step kernels of one contact law: ``LAW`` is a constant of the closure, so each law
    is compiled on its own, without the other laws' branches (and cached separately)."""

    @njit(cache=True, parallel=True)
    def pair_forces(x, v, omega, force, torque, radius, mass, mat, start, partner, hist, strips,
                    nstrip, coef, dt, estrip):
        """Add the pair contact forces into ``force``/``torque`` (strip scheme, see module doc).

        Only a law with a memory of the overlap (Luding) has the history column H_DMAX, and
        only a model with rolling resistance (or Luding's) the column H_MR."""
        luding = LAW == LUDING
        rolling = hist.shape[1] > H_MR
        single = coef.shape[0] == 1  # one material: no lookups of ``mat`` (memory traffic)
        for phase in range(2):
            nh = (nstrip - phase + 1) // 2
            for hs in prange(nh):
                s = 2 * hs + phase
                e_damp = 0.0
                e_slip = 0.0
                e_roll = 0.0
                e_hyst = 0.0
                for i in range(strips[s], strips[s + 1]):
                    xi = x[i, 0]
                    yi = x[i, 1]
                    vxi = v[i, 0]
                    vyi = v[i, 1]
                    wi = omega[i]
                    ri = radius[i]
                    mi = mass[i]
                    mati = 0 if single else mat[i]
                    fxi = 0.0
                    fyi = 0.0
                    ti = 0.0
                    for k in range(start[i], start[i + 1]):
                        off = hist[k, H_BOND]
                        if off < 0.0:
                            continue  # an intact bond carries the whole interaction
                        j = partner[k]
                        dx = xi - x[j, 0]
                        dy = yi - x[j, 1]
                        rj = radius[j]
                        rs = ri + rj
                        rc = contact_reach(ri, rj, off)
                        d2 = dx * dx + dy * dy
                        if d2 >= rc * rc:
                            if hist[k, H_FT] != 0.0:
                                hist[k, H_FT] = 0.0  # the contact opened: forget its history
                            if rolling and hist[k, H_MR] != 0.0:
                                hist[k, H_MR] = 0.0
                            if luding:
                                hist[k, H_DMAX] = 0.0
                            continue
                        d = math.sqrt(d2)
                        inv_d = 1.0 / d
                        nx = dx * inv_d
                        ny = dy * inv_d
                        ov = rc - d
                        # lever arms to the middle of the geometric overlap: a_i + a_j = d,
                        # so the pair conserves angular momentum
                        ai = ri - 0.5 * (rs - d)
                        aj = rj - 0.5 * (rs - d)
                        dvx = vxi - v[j, 0]
                        dvy = vyi - v[j, 1]
                        wj = omega[j]
                        vn = dvx * nx + dvy * ny
                        vt = -dvx * ny + dvy * nx - ai * wi - aj * wj
                        mj = mass[j]
                        fn, ft, mr, dm, ed, es, er, eh = contact_force(
                            LAW, coef[mati, 0 if single else mat[j]], ov, vn, vt, wi - wj,
                            mi * mj / (mi + mj),
                            ri * rj / rs, hist[k, H_FT], hist[k, H_MR] if rolling else 0.0,
                            hist[k, H_DMAX] if luding else 0.0, dt)
                        hist[k, H_FT] = ft
                        if rolling:
                            hist[k, H_MR] = mr
                        if luding:
                            hist[k, H_DMAX] = dm
                        e_damp += ed
                        e_slip += es
                        e_roll += er
                        e_hyst += eh
                        fx = fn * nx - ft * ny
                        fy = fn * ny + ft * nx
                        fxi += fx
                        fyi += fy
                        ti += mr - ai * ft
                        force[j, 0] -= fx
                        force[j, 1] -= fy
                        torque[j] -= mr + aj * ft
                    force[i, 0] += fxi
                    force[i, 1] += fyi
                    torque[i] += ti
                estrip[s, 0] = e_damp
                estrip[s, 1] = e_slip
                estrip[s, 2] = e_roll
                estrip[s, 3] = e_hyst


    @njit(cache=True, parallel=True)
    def second_half(x, v, theta, omega, force, torque, radius, mass, inertia, mat, dof, fext,
                    text, xbuild, wall_p, wall_n, wall_v, wall_mat, wall_hist, coef, gravity,
                    alpha, dt, kick, drift, plain, cull, eblock, wblock, wchunk, wtouch):
        """Wall contacts, gravity, external forces, then v += dt/2 F/m (if ``kick``), then
        (if ``drift``) the first half of the next step, fused in the same pass over the
        particles: the same operations per particle as ``first_half``, one memory pass less.

        ``dt`` = 0 is a probe: forces are evaluated, springs and energies are not advanced.
        eblock[b, :7] = (local damping, gravity work, external work, dashpot, slip, rolling,
        hysteresis) of this step; columns EB_* carry the next step's first half.

        Walls are evaluated per chunk of WCHUNK particles; with ``cull``, a wall is skipped
        for a chunk that cannot touch it and holds no history with it (``chunk_bounds``),
        and the wall contact flags ``wtouch`` are kept up to date.

        ``plain``: no DOF is prescribed and no external load is set (the common case, see
        ``is_plain``). The particle's update then skips those terms and their energy sums,
        and sums a particle's local damping terms before adding them to the block's: the
        same trajectory, with shorter dependent chains of additions.
        """
        n = x.shape[0]
        nw = wall_p.shape[0]
        nb = (n + BLOCK - 1) // BLOCK
        h = 0.5 * dt
        luding = LAW == LUDING
        rolling = wall_hist.shape[2] > H_MR
        cpb = BLOCK // WCHUNK
        nchunk = (n + WCHUNK - 1) // WCHUNK
        for b in prange(nb):
            eloc = eblock[b, EB_NEXT_LOCAL]
            wg = 0.0
            wext = eblock[b, EB_NEXT_EXT]
            eloc_next = 0.0
            wext_next = 0.0
            disp2 = 0.0  # largest squared displacement since the last rebuild
            e_damp = 0.0
            e_slip = 0.0
            e_roll = 0.0
            e_hyst = 0.0
            for w in range(nw):
                wblock[b, w, 0] = 0.0
                wblock[b, w, 1] = 0.0
                wblock[b, w, 2] = 0.0
            for c in range(b * cpb, min(nchunk, (b + 1) * cpb)):
                i0 = c * WCHUNK
                i1 = min(n, i0 + WCHUNK)
                for w in range(nw):
                    nx = wall_n[w, 0]
                    ny = wall_n[w, 1]
                    if cull and wchunk[c, WC_NCONTACT + w] == 0.0:
                        # the chunk's nearest corner to the wall, against its reach
                        near = ((wchunk[c, WC_XMIN] if nx > 0.0 else wchunk[c, WC_XMAX])
                                - wall_p[w, 0]) * nx \
                            + ((wchunk[c, WC_YMIN] if ny > 0.0 else wchunk[c, WC_YMAX])
                               - wall_p[w, 1]) * ny
                        if near > wchunk[c, WC_REACH]:
                            continue
                    ncontact = 0
                    bit = 1 << w
                    for i in range(i0, i1):
                        dist = (x[i, 0] - wall_p[w, 0]) * nx + (x[i, 1] - wall_p[w, 1]) * ny
                        ov = radius[i] - dist
                        if ov <= 0.0:
                            if wall_hist[i, w, H_FT] != 0.0:
                                wall_hist[i, w, H_FT] = 0.0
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
                        fn, ft, mr, dm, ed, es, er, eh = contact_force(
                            LAW, coef[mat[i], wm], ov, vn, vt, omega[i], mass[i], radius[i],
                            wall_hist[i, w, H_FT], wall_hist[i, w, H_MR] if rolling else 0.0,
                            wall_hist[i, w, H_DMAX] if luding else 0.0, dt)
                        wall_hist[i, w, H_FT] = ft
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
                        # power of the wall on the particle: its force times the wall's velocity
                        wblock[b, w, 2] += (wfx * wall_v[w, 0] + wfy * wall_v[w, 1]) * dt
                    wchunk[c, WC_NCONTACT + w] = ncontact
                for i in range(i0, i1):
                    fx = force[i, 0]
                    fy = force[i, 1]
                    tq = torque[i]
                    mi = mass[i]
                    if plain:
                        gx = mi * gravity[0]
                        gy = mi * gravity[1]
                        fx += gx
                        fy += gy
                        vx = v[i, 0]
                        vy = v[i, 1]
                        wi = omega[i]
                        wg += (gx * vx + gy * vy) * dt
                        if kick:
                            h_m = h / mi
                            h_i = h / inertia[i]
                            vx, vy, wi, e = _free_kick(vx, vy, wi, fx, fy, tq, h_m, h_i,
                                                       alpha, h)
                            if alpha != 0.0:  # (no chain of additions of zeros)
                                eloc += e
                            if drift:  # _kick_drift without prescribed DOFs
                                vx, vy, wi, e = _free_kick(vx, vy, wi, fx, fy, tq, h_m, h_i,
                                                           alpha, h)
                                if alpha != 0.0:
                                    eloc_next += e
                                xi = x[i, 0] + dt * vx
                                yi = x[i, 1] + dt * vy
                                x[i, 0] = xi
                                x[i, 1] = yi
                                theta[i] += dt * wi
                                fx = 0.0
                                fy = 0.0
                                tq = 0.0
                                ddx = xi - xbuild[i, 0]
                                ddy = yi - xbuild[i, 1]
                                disp2 = max(disp2, ddx * ddx + ddy * ddy)
                            v[i, 0] = vx
                            v[i, 1] = vy
                            omega[i] = wi
                        force[i, 0] = fx
                        force[i, 1] = fy
                        torque[i] = tq
                        continue
                    fl = dof[i]
                    if fl & FIX_X:
                        wext -= fx * v[i, 0] * h  # the driver supplies the reaction
                        fx += fext[i, 0]
                    else:
                        fx += mi * gravity[0] + fext[i, 0]
                        wg += mi * gravity[0] * v[i, 0] * dt
                        wext += fext[i, 0] * v[i, 0] * dt
                    if fl & FIX_Y:
                        wext -= fy * v[i, 1] * h
                        fy += fext[i, 1]
                    else:
                        fy += mi * gravity[1] + fext[i, 1]
                        wg += mi * gravity[1] * v[i, 1] * dt
                        wext += fext[i, 1] * v[i, 1] * dt
                    if fl & FIX_ROT:
                        wext -= tq * omega[i] * h
                        tq += text[i]
                    else:
                        tq += text[i]
                        wext += text[i] * omega[i] * dt
                    force[i, 0] = fx
                    force[i, 1] = fy
                    torque[i] = tq
                    if kick:
                        h_m = h / mi
                        h_i = h / inertia[i]
                        if not fl & FIX_X:
                            f2, e = _local_damping(fx, v[i, 0], alpha, h)
                            eloc += e
                            v[i, 0] += h_m * f2
                        if not fl & FIX_Y:
                            f2, e = _local_damping(fy, v[i, 1], alpha, h)
                            eloc += e
                            v[i, 1] += h_m * f2
                        if not fl & FIX_ROT:
                            t2, e = _local_damping(tq, omega[i], alpha, h)
                            eloc += e
                            omega[i] += h_i * t2
                        if drift:
                            el, we, d2 = _kick_drift(i, x, v, theta, omega, force, torque, dof,
                                                     fext, text, xbuild, fx, fy, tq, h_m, h_i,
                                                     alpha, h, dt)
                            eloc_next += el
                            wext_next += we
                            disp2 = max(disp2, d2)
            eblock[b, EB_NEXT_LOCAL] = eloc_next
            eblock[b, EB_NEXT_EXT] = wext_next
            eblock[b, EB_DMAX] = disp2
            eblock[b, 0] = eloc
            eblock[b, 1] = wg
            eblock[b, 2] = wext
            eblock[b, 3] = e_damp
            eblock[b, 4] = e_slip
            eblock[b, 5] = e_roll
            eblock[b, 6] = e_hyst


    @njit(cache=True)
    def run_steps(nsteps, mid_step, dt, x, v, theta, omega, force, torque, radius, mass, inertia,
                  mat, pid, dof, fext, text, xbuild, wall_hist, skin, start, partner, hist,
                  start2, partner2, hist2, pos_of_id, hist_flip, cell_start, strips, info,
                  coef, wall_p, wall_n, wall_vt, wall_mat, wall_force, gravity, alpha,
                  energy, estrip, eblock, wblock, bint, bref, bpar, bst, blog, blog_info,
                  benergy, bhot, bij, step0, cs, wchunk, wtouch):
        """Advance ``nsteps`` velocity-Verlet steps; ``wall_vt[k]``: wall velocities of step k.

        Returns (steps completed, status). On OVERFLOW the current step has drifted but has no
        forces yet; call again with ``mid_step=True`` after growing the list. On LOG_FULL the
        steps are complete; flush the break log and call again.
        """
        half_skin2 = 0.25 * skin * skin
        # since the last build a particle moves at most half the skin plus one step; a step
        # longer than two radii is a blow-up (contacts would be jumped over)
        rmax = 0.0
        for i in range(radius.shape[0]):
            rmax = max(rmax, radius[i])
        blowup2 = (0.5 * skin + 2.0 * rmax) ** 2
        nw = wall_p.shape[0]
        nb = eblock.shape[0]
        fused = False  # the previous step's second half already did this step's first half
        plain = is_plain(dof, fext, text)
        cull = nw <= MAX_CULL_WALLS
        if cull:
            wall_touch(wall_hist, wtouch)
            chunk_bounds(xbuild, radius, wtouch, nw, skin, wchunk)
        for k in range(nsteps):
            if not (mid_step and k == 0):
                if fused:
                    dmax2 = eblock[:nb, EB_DMAX].max()
                else:
                    dmax2 = first_half(x, v, theta, omega, force, torque, mass, inertia, dof,
                                       fext, text, xbuild, alpha, dt, eblock)
                for w in range(nw):
                    wall_p[w, 0] += dt * wall_vt[k, w, 0]
                    wall_p[w, 1] += dt * wall_vt[k, w, 1]
                if not dmax2 < blowup2:  # NaN compares false
                    return k, BLOWUP
                need = dmax2 > half_skin2
            else:
                need = True
            if need:
                # (the retry after an overflow comes after the particles were sorted)
                in_list_order = not mid_step or k > 0
                if not rebuild(x, v, theta, omega, force, torque, radius, mass, inertia, mat, pid,
                               dof, fext, text, xbuild, wall_hist, wtouch, cull, in_list_order,
                               skin, start,
                               partner, hist, start2, partner2, hist2, pos_of_id, hist_flip,
                               cell_start, strips, info, bint, bref, bij):
                    return k, OVERFLOW
                if cull:
                    chunk_bounds(xbuild, radius, wtouch, nw, skin, wchunk)
            bond_pass(x, v, theta, omega, force, torque, radius, bhot, bij, bint, bref, bpar, bst,
                      hist, dt, step0 + k + 1, blog, blog_info, benergy, cs, k == nsteps - 1,
                      LAW, coef, mat, True)
            pair_forces(x, v, omega, force, torque, radius, mass, mat, start, partner, hist,
                        strips, info[I_NSTRIP], coef, dt, estrip)
            log_full = blog_info[0] > blog.shape[0] - bint.shape[0]
            fused = k < nsteps - 1 and not log_full
            second_half(x, v, theta, omega, force, torque, radius, mass, inertia, mat, dof, fext,
                        text, xbuild, wall_p, wall_n, wall_vt[k], wall_mat, wall_hist, coef,
                        gravity, alpha, dt, True, fused, plain, cull, eblock, wblock, wchunk,
                        wtouch)
            _reduce(energy, estrip, info[I_NSTRIP], eblock, nb, wblock, wall_force, nw)
            if log_full:
                return k + 1, LOG_FULL
        return nsteps, DONE


    @njit(cache=True)
    def probe_forces(x, v, theta, omega, force, torque, radius, mass, inertia, mat, dof, fext, text,
                     wall_hist, start, partner, hist, strips, info, coef, wall_p, wall_n,
                     wall_v, wall_mat, wall_force, gravity, estrip, eblock, wblock, pos_of_id,
                     bint, bref, bpar, bst, blog, blog_info, benergy, bhot, bij, cs, wchunk,
                     wtouch, step, failure):
        """Forces of the current configuration without advancing time or springs; with
        ``failure``, bonds fail (logged at ``step``), damage and yield at this state."""
        n = x.shape[0]
        for i in range(n):
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            torque[i] = 0.0
        bond_pass(x, v, theta, omega, force, torque, radius, bhot, bij, bint, bref, bpar, bst,
                  hist, 0.0, step, blog, blog_info, benergy, cs, True, LAW, coef, mat, failure)
        pair_forces(x, v, omega, force, torque, radius, mass, mat, start, partner, hist, strips,
                    info[I_NSTRIP], coef, 0.0, estrip)
        eblock[:, EB_NEXT_LOCAL] = 0.0
        eblock[:, EB_NEXT_EXT] = 0.0
        second_half(x, v, theta, omega, force, torque, radius, mass, inertia, mat, dof, fext,
                    text, x, wall_p, wall_n, wall_v, wall_mat, wall_hist, coef, gravity,
                    0.0, 0.0, False, False, False, False, eblock, wblock, wchunk, wtouch)
        nw = wall_p.shape[0]
        for w in range(nw):
            fxw = 0.0
            fyw = 0.0
            for b in range(eblock.shape[0]):
                fxw += wblock[b, w, 0]
                fyw += wblock[b, w, 1]
            wall_force[w, 0] = fxw
            wall_force[w, 1] = fyw

    if FunctionCache is not None:
        for d in (run_steps, probe_forces):
            d._cache = _LawCache(d.py_func, LAW)
    return SimpleNamespace(pair_forces=pair_forces, second_half=second_half,
                           run_steps=run_steps, probe_forces=probe_forces)


class _LawCache(FunctionCache or object):
    """numba keys the cache of a closure on its pickled cell contents; the cells of
    ``run_steps`` / ``probe_forces`` hold the law's dispatchers, whose pickles carry a random
    per-process uuid, so every process missed the cache and added a new entry. Their cells
    are fixed by the law (and this file, whose stamp numba checks), so the key uses that."""

    def __init__(self, py_func, law: int):
        super().__init__(py_func)
        self._law = law

    def _index_key(self, sig, codegen):
        code = hashlib.sha256(self._py_func.__code__.co_code).hexdigest()
        return (sig, codegen.magic_tuple(), (code, f"contact law {self._law}"))


# one set of kernels per contact law, compiled on first use
KERNELS = {law: _kernels(law) for law in (LINEAR, HERTZ, LUDING)}
