"""The force of one interaction of the current state, as the measurements re-evaluate it:
inline kernels shared by ``measure._interaction_kernel`` and ``measure.particles._kernel``,
which keep only their own tests and sums.

Arguments are those of ``measure._interaction_kernel`` (arrays in id order; i, j rows; a the
list's particle, its row idx[a]; k the pair's row of the list; b the bond's row; w the
wall's index). Forces are on
particle i (or on the particle, for a wall), in the lab frame, repulsive-positive normal:
f = fn n + ft t with t = (-ny, nx). Tangential forces, rolling moments, Luding's δmax and
bond loads are the stored values of the last evaluation; the normal contact force is the
engine's own ``contact_force`` with dt = 0 at the current positions and velocities.
"""

from __future__ import annotations

import math

from numba import njit

from ..bonds import layout as BL
from ..bonds.conjugates import conjugate_loads, lever_factor
from ..contact.normal import LUDING
from ..contact.pair import H_BOND, H_DMAX, H_FT, H_MR, contact_force, contact_reach
from ..shapes import wall_gap


@njit(cache=True, inline="always")
def pair_touch(x, radius, hist, idx, partner, pshift, img, a, k, squared):
    """Pair k of the list, in the row of the list's particle a: (touching, i, j, dx, dy, d,
    ov), its particles' rows, branch (dx, dy) = x_i - x_j (j's periodic image included;
    ``img`` empty: no cell), its length and the overlap. Not touching: bonded (an intact
    bond carries the pair), or apart by the engine's test d² >= reach² (``squared``) or by
    ov = reach - d <= 0 (as ``energy._touching``)."""
    i = idx[a]
    j = idx[partner[k]]
    off = hist[k, H_BOND]
    if off < 0.0:
        return False, i, j, 0.0, 0.0, 0.0, 0.0
    dx = x[i, 0] - x[j, 0]
    dy = x[i, 1] - x[j, 1]
    if img.shape[0]:
        dx -= img[pshift[k], 0]
        dy -= img[pshift[k], 1]
    rc = contact_reach(radius[i], radius[j], off)
    if squared:
        d2 = dx * dx + dy * dy
        if d2 >= rc * rc:
            return False, i, j, dx, dy, 0.0, 0.0
        d = math.sqrt(d2)
        return True, i, j, dx, dy, d, rc - d
    d = math.sqrt(dx * dx + dy * dy)
    ov = rc - d
    return ov > 0.0, i, j, dx, dy, d, ov


@njit(cache=True, inline="always")
def pair_force(x, v, omega, radius, mass, mat, hist, idx, partner, pshift, img, law, coef,
               lgrad, a, k, squared):
    """Pair k (``pair_touch``): (touching, i, j, dx, dy, nx, ny, ai, aj, fn, ft, mr, fx, fy).

    When touching (zeros from nx on otherwise): the normal (nx, ny) (from j to i), the lever
    arms ai, aj from the centres to the contact point (the middle of the overlap: x_c = x_i -
    ai n = x_j + aj n), fn [N], the stored ft [N] and rolling moment mr [N m], and the force
    (fx, fy) on i (-f on j). The relative velocity has the affine part ``lgrad`` (L,
    row-major) times the branch.
    """
    touching, i, j, dx, dy, d, ov = pair_touch(x, radius, hist, idx, partner, pshift, img,
                                               a, k, squared)
    if not touching:
        return False, i, j, dx, dy, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    rs = radius[i] + radius[j]
    nx = dx / d
    ny = dy / d
    ai = radius[i] - 0.5 * (rs - d)
    aj = radius[j] - 0.5 * (rs - d)
    dvx = v[i, 0] - v[j, 0] + lgrad[0] * dx + lgrad[1] * dy
    dvy = v[i, 1] - v[j, 1] + lgrad[2] * dx + lgrad[3] * dy
    vn = dvx * nx + dvy * ny
    vt = -dvx * ny + dvy * nx - ai * omega[i] - aj * omega[j]
    mi = mass[i]
    mj = mass[j]
    mr = hist[k, H_MR] if hist.shape[1] > H_MR else 0.0
    fn = contact_force(law, coef[mat[i], mat[j]], ov, vn, vt, omega[i] - omega[j],
                       mi * mj / (mi + mj), radius[i] * radius[j] / rs,
                       hist[k, H_FT], mr, hist[k, H_DMAX] if law == LUDING else 0.0, 0.0,
                       0.0)[0]
    ft = hist[k, H_FT]
    return True, i, j, dx, dy, nx, ny, ai, aj, fn, ft, mr, fn * nx - ft * ny, fn * ny + ft * nx


@njit(cache=True, inline="always")
def bond_loads(x, theta, bint, bref, bst, bond_off, b):
    """The intact bond b: its particles' rows i, j (j at x_j + bond_off[b]), branch (dx, dy) =
    x_i - x_j, length d and normal (nx, ny), and its stored loads (tension-positive N, T, M,
    dashpots included) through the conjugates of δn, δt, θ with the material points of now
    (``bonds/conjugates.py``): the force (fx, fy) on i (-f on j) and the moments tau1, tau2
    on i and j.
    """
    i = bint[b, BL.I_ID1]
    j = bint[b, BL.I_ID2]
    dx = x[i, 0] - x[j, 0] - bond_off[b, 0]
    dy = x[i, 1] - x[j, 1] - bond_off[b, 1]
    d = math.sqrt(dx * dx + dy * dy)
    nx = dx / d
    ny = dy / d
    c1, s1 = math.cos(theta[i]), math.sin(theta[i])
    c2, s2 = math.cos(theta[j]), math.sin(theta[j])
    r1x = c1 * bref[b, BL.R_B1X] - s1 * bref[b, BL.R_B1Y]
    r1y = s1 * bref[b, BL.R_B1X] + c1 * bref[b, BL.R_B1Y]
    r2x = c2 * bref[b, BL.R_B2X] - s2 * bref[b, BL.R_B2Y]
    r2y = s2 * bref[b, BL.R_B2X] + c2 * bref[b, BL.R_B2Y]
    g = lever_factor(nx, ny, d, r1x, r1y, r2x, r2y)
    fx, fy, tau1, tau2 = conjugate_loads(bst[b, BL.S_FN], bst[b, BL.S_FT], bst[b, BL.S_M],
                                         nx, ny, g, r1x, r1y, r2x, r2y)
    return i, j, dx, dy, d, nx, ny, fx, fy, tau1, tau2


@njit(cache=True, inline="always")
def wall_contact(x, v, omega, radius, mass, mat, law, coef, wall_p, wall_geo, wall_v, wall_mat,
                 wall_hist, i, w):
    """Particle i and wall w: (ov, nx, ny, dist) of ``shapes.wall_gap`` and, in contact
    (ov > 0; zeros otherwise), fn [N], the stored ft [N] and rolling moment mr [N m], and
    the force (fx, fy) on the particle."""
    nx, ny, dist, ov, r_eff = wall_gap(x, radius, wall_p, wall_geo, i, w)
    if ov <= 0.0:
        return ov, nx, ny, dist, 0.0, 0.0, 0.0, 0.0, 0.0
    dvx = v[i, 0] - wall_v[w, 0]
    dvy = v[i, 1] - wall_v[w, 1]
    vn = dvx * nx + dvy * ny
    vt = -dvx * ny + dvy * nx - dist * omega[i]
    wm = wall_mat[w] if wall_mat[w] >= 0 else mat[i]
    mr = wall_hist[i, w, H_MR] if wall_hist.shape[2] > H_MR else 0.0
    fn = contact_force(law, coef[mat[i], wm], ov, vn, vt, omega[i], mass[i], r_eff,
                       wall_hist[i, w, H_FT], mr,
                       wall_hist[i, w, H_DMAX] if law == LUDING else 0.0, 0.0, 0.0)[0]
    ft = wall_hist[i, w, H_FT]
    return ov, nx, ny, dist, fn, ft, mr, fn * nx - ft * ny, fn * ny + ft * nx
