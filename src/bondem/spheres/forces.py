"""The contact forces of spheres: the pair loop over the Verlet list and the wall contacts,
both through the one contact function ``spheres.pair.sphere_contact``, compiled once on
its own and called (``pair.sphere_contact_call``): numba's inlining of the whole law into
each parallel kernel cost more compile time than the rest of the engine, and a call per
contact costs nothing beside the law itself.

Parallel and bitwise reproducible: compute, then reduce. The pair pass runs owners in
blocks of ``BLOCK`` particles (``prange``); each pair writes its force on i and the torques
on i and j into its own rows of ``fpair``, ``tpi``, ``tpj`` (no two pairs share a row, so no
atomics and no races). The particle pass (``spheres.kick.finish_step``) then sums, for each
particle, its bond loads, the rows of the pairs where it is the partner (``rpair``, k
ascending) and then of the pairs it owns (k ascending), then its walls in their order, then
gravity and the loads. Every particle therefore receives its contributions in an order fixed
by the list alone, and the per-block energy partials are reduced in block order: the
trajectory is bitwise the same for any number of threads and any threading layer. On one
thread ``spheres.serial`` does the same sums in the same order in one sweep, adding each
pair's loads to its two particles at once (no rows written and read back).

Why not the 2D strip scheme (slabs of cells, even slabs then odd, forces added in place)?
In 3D a slab of cells along x must be at least one cell (2 r_max + skin) thick and its
partners reach into the next slab only; a small sample (the tests', a lab specimen of a few
thousand spheres) has few slabs, which caps the parallelism at half of them per phase, and
the balance of the slabs' pair counts depends on the packing. Compute-then-reduce has no
such limit (any block count), no phase barrier, and one simple invariant (each pair's rows
are its own); it costs 9 doubles of memory traffic per pair and step, less than the force
evaluation itself in 3D (a rotated tangential spring, rolling and twisting histories), and
one thread does without it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..kernel_cache import keyed
from .layout import BLOCK, EB_WALL, G_A, G_KIND, G_R, PLANE, SPHERE
from .pair import H3_BOND, forget_history
from .pair import sphere_contact_of as contact  # the law compiled once, called (below)


@njit(cache=True, inline="always")
def wall_gap(x, radius, wall_p, wall_geo, i, w):
    """Contact geometry of particle i with wall w: (n_x, n_y, n_z, overlap [m], l_i, l_j
    [m], R* [m]); n points from the centre toward the wall; overlap <= 0: no contact.

    Plane: n = -(outward normal), overlap R - d (d the signed distance of the centre);
    driven sphere of radius R_b: as a particle pair, R* = R R_b/(R + R_b); axis-aligned box
    (half extents h): n toward the closest point of the box, or, for a centre inside the
    box, toward the nearest face (overlap R + depth). l_i = R - overlap/2, R* = R on a plane
    or a box (a face, edge or corner: a flat or sharp shape)."""
    kind = int(wall_geo[w, G_KIND])
    ri = radius[i]
    rx = x[i, 0] - wall_p[w, 0]
    ry = x[i, 1] - wall_p[w, 1]
    rz = x[i, 2] - wall_p[w, 2]
    if kind == PLANE:
        ax = wall_geo[w, G_A]
        ay = wall_geo[w, G_A + 1]
        az = wall_geo[w, G_A + 2]
        ov = ri - (rx * ax + ry * ay + rz * az)
        return -ax, -ay, -az, ov, ri - 0.5 * ov, 0.0, ri
    if kind == SPHERE:
        rb = wall_geo[w, G_R]
        d = math.sqrt(rx * rx + ry * ry + rz * rz)
        ov = ri + rb - d
        if ov <= 0.0 or d == 0.0:
            return 0.0, 0.0, 1.0, min(ov, 0.0), ri, rb, ri
        inv = -1.0 / d
        return rx * inv, ry * inv, rz * inv, ov, ri - 0.5 * ov, rb - 0.5 * ov, \
            ri * rb / (ri + rb)
    # BOX: the closest point of the box
    hx = wall_geo[w, G_A]
    hy = wall_geo[w, G_A + 1]
    hz = wall_geo[w, G_A + 2]
    cx = min(max(rx, -hx), hx) - rx
    cy = min(max(ry, -hy), hy) - ry
    cz = min(max(rz, -hz), hz) - rz
    d2 = cx * cx + cy * cy + cz * cz
    if d2 > 0.0:
        d = math.sqrt(d2)
        ov = ri - d
        if ov <= 0.0:
            return 0.0, 0.0, 1.0, ov, ri, 0.0, ri
        inv = 1.0 / d
        return cx * inv, cy * inv, cz * inv, ov, ri - 0.5 * ov, 0.0, ri
    # centre inside: out through the nearest face
    gx = hx - abs(rx)
    gy = hy - abs(ry)
    gz = hz - abs(rz)
    if gx <= gy and gx <= gz:
        nx, ny, nz, depth = -math.copysign(1.0, rx), 0.0, 0.0, gx
    elif gy <= gz:
        nx, ny, nz, depth = 0.0, -math.copysign(1.0, ry), 0.0, gy
    else:
        nx, ny, nz, depth = 0.0, 0.0, -math.copysign(1.0, rz), gz
    ov = ri + depth
    return nx, ny, nz, ov, ri - 0.5 * ov, 0.0, ri


@keyed
@njit(cache=True)
def wall_overlaps(x, radius, wall_p, wall_geo):
    """Overlap [m] (n, nw) of every particle with every wall (<= 0: apart), for checks
    between runs."""
    out = np.empty((x.shape[0], wall_p.shape[0]))
    for i in range(x.shape[0]):
        for w in range(wall_p.shape[0]):
            out[i, w] = wall_gap(x, radius, wall_p, wall_geo, i, w)[3]
    return out


@njit(cache=True, inline="always")
def pair_row(law, k, i, j, xi, yi, zi, ri, mi, coef, ci, cj, x, v, omega, radius, mass, hist,
             pflag, dt, skip, reach):
    """The loads of listed pair k = (i, j) (i's position, radius and mass given; ``ci``,
    ``cj`` their rows of the coefficient table ``coef``: no view taken here), or
    touching = False for a pair apart (its history then cleared, unless ``skip`` shows it
    was apart at the last evaluation too: ``pair_forces``' doc) or bonded (``pflag[k]``
    set: the pair is under an intact bond, which carries it all; neither its partner nor
    its history row is read: ``bonds.table.refresh_bonds`` sets the flags). Returns
    (touching, force on i (3), torque on i (3), torque on j (3), dissipated by the dashpot,
    slip, rolling, twisting, hysteresis). One function for the parallel pass
    (``pair_forces``) and the serial one (``spheres.serial``)."""
    if pflag[k] != 0:  # bonded
        return (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    dx = x[j, 0] - xi
    dy = x[j, 1] - yi
    dz = x[j, 2] - zi
    rj = radius[j]
    rs = ri + rj
    d2 = dx * dx + dy * dy + dz * dz
    if skip:
        far = (rs + reach) * (1.0 + 1e-12)  # 1e-12: the rounding of d2, rs
        if d2 >= far * far:  # apart now and at the last evaluation
            return (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                    0.0)
    off = hist[k, H3_BOND]
    rc = rs - off  # the reach: R_i + R_j less a broken bond's reference overlap
    if off < 0.0 or d2 >= rc * rc:  # apart, or bonded (flagged above already)
        if off >= 0.0:
            forget_history(hist, k)
        return (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    d = math.sqrt(d2)
    inv = 1.0 / d
    ov = rc - d
    half = 0.5 * (rs - d)  # lever arms to the middle of the geometric overlap
    mj = mass[j]
    (fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, fn, ed, es, er, et, eh
     ) = contact(
        law, coef, ci, cj, hist, k, ov, dx * inv, dy * inv, dz * inv, ri - half, rj - half,
        v[i, 0], v[i, 1], v[i, 2], v[j, 0], v[j, 1], v[j, 2],
        omega[i, 0], omega[i, 1], omega[i, 2], omega[j, 0], omega[j, 1],
        omega[j, 2], mi * mj / (mi + mj), ri * rj / rs, dt)
    return True, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, ed, es, er, et, eh


@keyed
@njit(cache=True, parallel=True)
def pair_forces(law, x, v, omega, radius, mass, mat, start, partner, hist, pflag, coef, dt,
                step_disp, fpair, tpi, tpj, eblock):
    """Each listed pair's force on i and torques on i and j into its rows of ``fpair``,
    ``tpi``, ``tpj`` (zero for a pair not touching, whose history is then cleared); the
    energies dissipated this step per block of owners into eblock[b, 0:5] (dashpot, slip,
    rolling, twisting, hysteresis). ``dt`` = 0: a probe (nothing advances).

    ``step_disp`` [m]: the largest displacement of a particle over this step (< 0: unknown,
    as in a probe). A pair farther apart than R_i + R_j + 2 step_disp was apart at the last
    evaluation too, so its history is clear already (cleared then, or known clear by the
    same argument, down to an evaluation that checked every row): it is skipped without
    reading its history row, the stream of the listed pairs' histories being most of the
    memory traffic of a step."""
    n = x.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    single = coef.shape[0] == 1
    skip = step_disp >= 0.0
    reach = 2.0 * step_disp
    for b in prange(nb):
        e_damp = 0.0
        e_slip = 0.0
        e_roll = 0.0
        e_twist = 0.0
        e_hyst = 0.0
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            xi = x[i, 0]
            yi = x[i, 1]
            zi = x[i, 2]
            ri = radius[i]
            mi = mass[i]
            mati = 0 if single else mat[i]
            for k in range(start[i], start[i + 1]):
                j = partner[k]
                (touch, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, ed, es, er, et, eh
                 ) = pair_row(law, k, i, j, xi, yi, zi, ri, mi,
                              coef, mati, 0 if single else mat[j], x, v, omega, radius,
                              mass, hist, pflag, dt, skip, reach)
                fpair[k, 0] = fx
                fpair[k, 1] = fy
                fpair[k, 2] = fz
                tpi[k, 0] = tix
                tpi[k, 1] = tiy
                tpi[k, 2] = tiz
                tpj[k, 0] = tjx
                tpj[k, 1] = tjy
                tpj[k, 2] = tjz
                if touch:
                    e_damp += ed
                    e_slip += es
                    e_roll += er
                    e_twist += et
                    e_hyst += eh
        eblock[b, 0] = e_damp
        eblock[b, 1] = e_slip
        eblock[b, 2] = e_roll
        eblock[b, 3] = e_twist
        eblock[b, 4] = e_hyst


@njit(cache=True, inline="always")
def wall_reach(wall_v, dt, step_disp):
    """Per wall, how far [m] a particle's gap to it can have changed over this step: the
    particle's largest displacement ``step_disp`` plus the wall's own step |v_w| dt, with a
    relative margin of 1e-9 for the roundings (the gap is 1-Lipschitz in the relative
    position). -1 when ``step_disp`` < 0 (unknown: every row is checked). Computed once a
    step, not per particle (``wall_contacts``)."""
    nw = wall_v.shape[0]
    out = np.empty(nw)
    for w in range(nw):
        vw = math.sqrt(wall_v[w, 0] ** 2 + wall_v[w, 1] ** 2 + wall_v[w, 2] ** 2)
        out[w] = (step_disp + vw * dt) * (1.0 + 1e-9) if step_disp >= 0.0 else -1.0
    return out


@njit(cache=True, inline="always")
def wall_contacts(law, i, b, x, v, omega, radius, mass, mat, wall_p, wall_geo, wall_v,
                  wall_mat, wstart, wlist, wall_hist, coef, dt, reach, wblock, eblock, fx, fy,
                  fz, tx, ty, tz):
    """Add the walls' forces and torques on particle i (its listed walls, in order:
    ``spheres.wall_list``) to (fx ... tz); the reactions into wblock[b, w], the walls'
    dissipation into eblock[b, EB_WALL:]. The history of particle i with wall
    w = wlist[k] is row k of ``wall_hist``. ``reach``
    (``wall_reach``): a particle whose gap to wall w exceeds reach[w] (>= 0) was apart at
    the last evaluation too and its row is clear already: not read (as ``pair_forces``);
    the margin 1e-15 |x| covers the rounding of the gap of a particle far from the origin."""
    slack = -1.0
    xi = x[i, 0]
    yi = x[i, 1]
    zi = x[i, 2]
    ri = radius[i]
    for row in range(wstart[i], wstart[i + 1]):
        w = wlist[row]
        if wall_geo[w, G_KIND] == PLANE:  # ``wall_gap``'s plane, on the particle's locals
            ax = wall_geo[w, G_A]
            ay = wall_geo[w, G_A + 1]
            az = wall_geo[w, G_A + 2]
            ov = ri - ((xi - wall_p[w, 0]) * ax + (yi - wall_p[w, 1]) * ay
                       + (zi - wall_p[w, 2]) * az)
            nx, ny, nz, li, lj, r_eff = -ax, -ay, -az, ri - 0.5 * ov, 0.0, ri
        else:
            nx, ny, nz, ov, li, lj, r_eff = wall_gap(x, radius, wall_p, wall_geo, i, w)
        if ov <= 0.0:
            if reach[w] >= 0.0:
                if slack < 0.0:
                    slack = 1e-15 * (abs(xi) + abs(yi) + abs(zi) + ri)
                if ov < -reach[w] - slack:
                    continue
            forget_history(wall_hist, row)
            continue
        wm = wall_mat[w] if wall_mat[w] >= 0 else mat[i]
        (cfx, cfy, cfz, tix, tiy, tiz, tjx, tjy, tjz, fn, ed, es, er, et, eh
         ) = contact(
            law, coef, mat[i], wm, wall_hist, row, ov, nx, ny, nz, li, lj,
            v[i, 0], v[i, 1], v[i, 2], wall_v[w, 0], wall_v[w, 1], wall_v[w, 2],
            omega[i, 0], omega[i, 1], omega[i, 2], 0.0, 0.0, 0.0, mass[i], r_eff, dt)
        fx += cfx
        fy += cfy
        fz += cfz
        tx += tix
        ty += tiy
        tz += tiz
        wblock[b, w, 0] -= cfx
        wblock[b, w, 1] -= cfy
        wblock[b, w, 2] -= cfz
        eblock[b, EB_WALL] += ed
        eblock[b, EB_WALL + 1] += es
        eblock[b, EB_WALL + 2] += er
        eblock[b, EB_WALL + 3] += et
        eblock[b, EB_WALL + 4] += eh
    return fx, fy, fz, tx, ty, tz
