"""The geometry of the walls and rigid bodies: their columns in the engine's ``wall_geo`` array
and the one gap function that the step, the energies and the measures share.

Two kinds of shape, both translated kinematically through their reference point ``wall_p``:

* ``LINE``: an infinite line through ``wall_p`` with unit normal (G_AX, G_AY) pointing to
  the particles' side; a centre behind it has a negative distance (one-sided).
* ``ROUNDED_BOX``: the set of points within G_ROUND of a rectangle centred at ``wall_p``,
  of half-sizes G_A along the unit axis e1 = (G_AX, G_AY) and G_B along e2 = (-G_AY, G_AX).
  A rectangle (a flat punch) has G_ROUND = 0; a circle of radius R (a Brinell indenter) has
  G_A = G_B = 0 and G_ROUND = R; a capsule, G_B = 0.

A particle touches a shape where the distance of its centre to the surface is below its
radius. The contact normal points from the surface's nearest point to the centre. The
effective radius R* that Hertz's law reads (eq. 2) is the particle's own on a flat face or
a sharp corner (a wall of infinite radius, as YADE and PFC treat facets and their edges) and
R r / (R + r) on a rounded corner of radius R (a circle: the disk–disk rule with the
indenter's radius).
"""

from __future__ import annotations

import math

from numba import njit

LINE = 0
ROUNDED_BOX = 1

# columns of a row of ``wall_geo``
G_AX = 0  # line: unit normal x; box: unit axis e1 x
G_AY = 1
G_KIND = 2
G_A = 3  # box: half-size along e1 [m]
G_B = 4  # box: half-size along e2 [m]
G_ROUND = 5  # box: rounding radius of the rectangle [m] (a circle's radius)
NGEO = 6


@njit(cache=True, inline="always")
def wall_gap(x, radius, wall_p, wall_geo, i, w):
    """Particle i and shape w: the contact normal (nx, ny) (from the surface to the centre),
    the centre's distance to the surface ``dist`` [m] (< 0: inside, or behind a line), the
    overlap ``radius[i] - dist`` (> 0: in contact; the contact point is x_i - dist n, on the
    surface) and the effective radius R* [m] of the contact (module docstring)."""
    ax = wall_geo[w, G_AX]
    ay = wall_geo[w, G_AY]
    dx = x[i, 0] - wall_p[w, 0]
    dy = x[i, 1] - wall_p[w, 1]
    r = radius[i]
    if wall_geo[w, G_KIND] == LINE:
        dist = dx * ax + dy * ay
        return ax, ay, dist, r - dist, r
    a = wall_geo[w, G_A]
    b = wall_geo[w, G_B]
    rho = wall_geo[w, G_ROUND]
    s = dx * ax + dy * ay  # local coordinates along e1, e2
    h = -dx * ay + dy * ax
    if abs(s) <= a and abs(h) <= b:  # the centre inside the rectangle: out by the nearer face
        if a - abs(s) < b - abs(h):
            sg = 1.0 if s >= 0.0 else -1.0
            dist = -(a - abs(s)) - rho
            return sg * ax, sg * ay, dist, r - dist, r
        sg = 1.0 if h >= 0.0 else -1.0
        dist = -(b - abs(h)) - rho
        return -sg * ay, sg * ax, dist, r - dist, r
    ds = s - min(max(s, -a), a)
    dh = h - min(max(h, -b), b)
    q = math.sqrt(ds * ds + dh * dh)  # > 0: the centre is outside the rectangle
    us = ds / q
    uh = dh / q
    dist = q - rho
    r_eff = r
    if rho > 0.0 and abs(s) >= a and abs(h) >= b:  # on a rounded corner
        r_eff = rho * r / (rho + r)
    return us * ax - uh * ay, us * ay + uh * ax, dist, r - dist, r_eff


@njit(cache=True, inline="always")
def box_near(wall_p, wall_geo, w, xmin, xmax, ymin, ymax):
    """A lower bound [m] of the distance from shape w to any point of the box
    [xmin, xmax] × [ymin, ymax] (the walls' culling of a chunk of particles)."""
    px = wall_p[w, 0]
    py = wall_p[w, 1]
    ax = wall_geo[w, G_AX]
    ay = wall_geo[w, G_AY]
    if wall_geo[w, G_KIND] == LINE:  # the box's nearest corner, along the normal
        return ((xmin if ax > 0.0 else xmax) - px) * ax + ((ymin if ay > 0.0 else ymax) - py) * ay
    gx = max(xmin - px, 0.0, px - xmax)
    gy = max(ymin - py, 0.0, py - ymax)
    extent = math.sqrt(wall_geo[w, G_A] ** 2 + wall_geo[w, G_B] ** 2) + wall_geo[w, G_ROUND]
    return math.sqrt(gx * gx + gy * gy) - extent


@njit(cache=True)
def gaps(x, radius, wall_p, wall_geo, w):
    """``wall_gap`` of every particle with shape w: arrays (normal (n, 2), dist, r_eff)."""
    n = x.shape[0]
    normal = x.copy()
    dist = radius.copy()
    r_eff = radius.copy()
    for i in range(n):
        nx, ny, d, _, re = wall_gap(x, radius, wall_p, wall_geo, i, w)
        normal[i, 0] = nx
        normal[i, 1] = ny
        dist[i] = d
        r_eff[i] = re
    return normal, dist, r_eff
