"""Unit quaternions of the sphere orientations (numba helpers).

Convention (the one every part of ``bondem.spheres`` uses)
----------------------------------------------------------
* component order q = (w, x, y, z), the scalar FIRST (``scipy.spatial.transform.Rotation``
  writes scalar last: ``as_quat()[[3, 0, 1, 2]]`` converts);
* active rotation: a body vector v is seen in the world frame as v' = q v q* (the rotation
  matrix of q maps body axes to world axes);
* composition q_ab = q_a ⊗ q_b means "first b, then a" (scipy's ``Ra * Rb``);
* the drift of one time step with the world-frame angular velocity ω held constant over it
  is q <- exp(ω dt) ⊗ q, exp(ω dt) = [cos(|ω| dt/2), sin(|ω| dt/2) ω/|ω|] (the exact flow of
  dq/dt = ½ (0, ω) ⊗ q for constant ω), then renormalised to |q| = 1.

The scalar helpers (``qmul``, ``qrotate``, ``qexp``, ``qnormalize``) are inlined into the
kernels; the array helpers (``multiply``, ``rotate``, ``from_rotvec``, ``as_matrix``) are for
users and tests.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernel_cache import keyed


@njit(cache=True, inline="always")
def qmul(aw, ax, ay, az, bw, bx, by, bz):
    """The Hamilton product a ⊗ b (rotation b, then a) as (w, x, y, z)."""
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


@njit(cache=True, inline="always")
def qrotate(w, x, y, z, vx, vy, vz):
    """v' = q v q* for a unit quaternion q (active rotation of the vector v)."""
    # t = 2 q_v × v; v' = v + w t + q_v × t (two cross products, no matrix)
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


@njit(cache=True, inline="always")
def _qexp_series(wx, wy, wz, h2, dt):
    """``qexp``'s series for the half angle h = sqrt(h2) < 1e-3 (its doc)."""
    c = 1.0 - 0.5 * h2 * (1.0 - h2 / 12.0 * (1.0 - h2 / 30.0))
    k = 0.5 * dt * (1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0)))
    return c, k * wx, k * wy, k * wz


@njit(cache=True, inline="always")
def qexp(wx, wy, wz, dt):
    """exp(ω dt): the unit quaternion of the rotation by the angle |ω| dt [rad] about ω.

    For a half angle h = |ω| dt/2 below 1e-3 (a step's rotation is far smaller) cos h and
    sin(h)/|ω| are their series to h⁶, whose next terms h⁸/8! < 3e-29 and h⁸/9! are below
    an ulp: no square root, division or libm call a particle and step."""
    s2 = wx * wx + wy * wy + wz * wz
    if s2 == 0.0:
        return 1.0, 0.0, 0.0, 0.0
    h2 = 0.25 * s2 * dt * dt
    if h2 < 1e-6:
        return _qexp_series(wx, wy, wz, h2, dt)
    s = math.sqrt(s2)
    half = 0.5 * s * dt
    k = math.sin(half) / s
    return math.cos(half), k * wx, k * wy, k * wz


@njit(cache=True, inline="always")
def qnormalize(w, x, y, z):
    """q / |q| (the drift keeps |q| = 1 to round-off; this stops the drift of round-off).
    For |q|² = 1 + e with |e| < 1e-8 (always, bar a q set by hand) 1/|q| is the series
    1 - e/2 + 3e²/8, whose next term 5|e|³/16 < 4e-25 is below an ulp: no square root or
    division a particle and step."""
    n2 = w * w + x * x + y * y + z * z
    e = n2 - 1.0
    inv = _inv_norm(n2, e)
    return w * inv, x * inv, y * inv, z * inv


@njit(cache=True, inline="always", error_model="numpy")
def _inv_norm(n2, e):
    """1/|q| for |q|² = n2 = 1 + e (``qnormalize``'s doc): a select, not a branch, so that
    ``drift_lanes`` vectorises (both sides are cheap and have no side effect)."""
    return 1.0 - e * (0.5 - 0.375 * e) if abs(e) < 1e-8 else 1.0 / math.sqrt(n2)


@njit(cache=True, inline="always")
def drift_orientation(q, i, wx, wy, wz, dt):
    """q[i] <- exp(ω dt) ⊗ q[i], renormalised (the orientation drift of one step)."""
    ew, ex, ey, ez = qexp(wx, wy, wz, dt)
    nw, nx, ny, nz = qmul(ew, ex, ey, ez, q[i, 0], q[i, 1], q[i, 2], q[i, 3])
    nw, nx, ny, nz = qnormalize(nw, nx, ny, nz)
    q[i, 0] = nw
    q[i, 1] = nx
    q[i, 2] = ny
    q[i, 3] = nz


DRIFT_LANES = 64  # particles of one ``drift_block`` (a compile-time row length: with rows a
# run-time distance apart, LLVM cannot prove them apart and does not vectorise)
DRIFT_ROWS = 8  # rows of its scratch (q: 4, ω: 3, the exact-path flag)


@keyed
@njit(cache=True, error_model="numpy")
def drift_lanes(w, m, dt):
    """``drift_orientation`` of m particles at once, in SIMD lanes: the scratch block ``w``
    holds their q (rows 0..3) and ω (rows 4..6), DRIFT_LANES apart; q is
    replaced by exp(ω dt) ⊗ q renormalised, by the very operations of ``qexp``'s series and
    ``qnormalize`` (the same bits), except where the half angle is beyond the series
    (h² >= 1e-6: a spin of over 2e-3 rad a step), which keeps its q and is flagged in row 7
    for ``drift_block`` to drift exactly. Branch-free (selects), and one flat block rather
    than the particles' arrays, so that LLVM vectorises the loop: a store into another array
    needs alias checks that numba's arrays defeat (as ``spheres.bonds.batch``)."""
    g = DRIFT_LANES
    for k in range(m):
        wx = w[4 * g + k]
        wy = w[5 * g + k]
        wz = w[6 * g + k]
        s2 = wx * wx + wy * wy + wz * wz
        h2 = 0.25 * s2 * dt * dt
        c, ex, ey, ez = _qexp_series(wx, wy, wz, h2, dt)
        still = s2 == 0.0  # qexp's exact (1, 0, 0, 0): the series' k ω may be -0.0
        ew = 1.0 if still else c
        ex = 0.0 if still else ex
        ey = 0.0 if still else ey
        ez = 0.0 if still else ez
        bw = w[k]
        bx = w[g + k]
        by = w[2 * g + k]
        bz = w[3 * g + k]
        nw, nx, ny, nz = qmul(ew, ex, ey, ez, bw, bx, by, bz)
        n2 = nw * nw + nx * nx + ny * ny + nz * nz
        inv = _inv_norm(n2, n2 - 1.0)
        exact = h2 >= 1e-6
        w[7 * g + k] = 1.0 if exact else 0.0
        w[k] = bw if exact else nw * inv
        w[g + k] = bx if exact else nx * inv
        w[2 * g + k] = by if exact else ny * inv
        w[3 * g + k] = bz if exact else nz * inv


@njit(cache=True, inline="always")
def drift_block(q, omega, lo, m, dt, w):
    """``drift_orientation`` of particles lo .. lo + m - 1 (m <= DRIFT_LANES) through
    ``drift_lanes``: gathered into the scratch ``w`` (DRIFT_ROWS × DRIFT_LANES), drifted in
    SIMD lanes, written back; a particle beyond the series drifted exactly, alone. ~2.5
    times faster than one particle at a time (the settle3d pile: 6 against 16 ns a
    sphere), the same bits."""
    g = DRIFT_LANES
    for k in range(m):
        i = lo + k
        w[k] = q[i, 0]
        w[g + k] = q[i, 1]
        w[2 * g + k] = q[i, 2]
        w[3 * g + k] = q[i, 3]
        w[4 * g + k] = omega[i, 0]
        w[5 * g + k] = omega[i, 1]
        w[6 * g + k] = omega[i, 2]
    drift_lanes(w, m, dt)
    for k in range(m):
        i = lo + k
        if w[7 * g + k] != 0.0:
            drift_orientation(q, i, omega[i, 0], omega[i, 1], omega[i, 2], dt)
        else:
            q[i, 0] = w[k]
            q[i, 1] = w[g + k]
            q[i, 2] = w[2 * g + k]
            q[i, 3] = w[3 * g + k]


@keyed
@njit(cache=True)
def _multiply(a, b, out):
    for k in range(a.shape[0]):
        r = qmul(a[k, 0], a[k, 1], a[k, 2], a[k, 3], b[k, 0], b[k, 1], b[k, 2], b[k, 3])
        for c in range(4):
            out[k, c] = r[c]


@keyed
@njit(cache=True)
def _rotate(q, v, out):
    for k in range(q.shape[0]):
        r = qrotate(q[k, 0], q[k, 1], q[k, 2], q[k, 3], v[k, 0], v[k, 1], v[k, 2])
        for c in range(3):
            out[k, c] = r[c]


@keyed
@njit(cache=True)
def _from_rotvec(r, out):
    for k in range(r.shape[0]):
        e = qexp(r[k, 0], r[k, 1], r[k, 2], 1.0)
        for c in range(4):
            out[k, c] = e[c]


def _rows(a, width: int) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1, width))


def multiply(a, b) -> np.ndarray:
    """a ⊗ b of quaternions (n, 4) or (4,) [-], scalar first: rotation b, then a."""
    a2, b2 = np.broadcast_arrays(_rows(a, 4), _rows(b, 4))
    out = np.empty((a2.shape[0], 4))
    _multiply(np.ascontiguousarray(a2), np.ascontiguousarray(b2), out)
    return out.reshape(np.broadcast_shapes(np.shape(a), np.shape(b)))


def rotate(q, v) -> np.ndarray:
    """The vectors v (n, 3) rotated by the unit quaternions q (n, 4): q v q*."""
    q2, v2 = _rows(q, 4), _rows(v, 3)
    n = max(q2.shape[0], v2.shape[0])
    q2 = np.ascontiguousarray(np.broadcast_to(q2, (n, 4)))
    v2 = np.ascontiguousarray(np.broadcast_to(v2, (n, 3)))
    out = np.empty((n, 3))
    _rotate(q2, v2, out)
    return out.reshape(np.shape(v) if np.ndim(v) > 1 or np.ndim(q) == 1 else (n, 3))


def from_rotvec(r) -> np.ndarray:
    """The unit quaternions (n, 4) of rotation vectors r (n, 3) [rad]: exp(r)."""
    r2 = _rows(r, 3)
    out = np.empty((r2.shape[0], 4))
    _from_rotvec(r2, out)
    return out.reshape((*np.shape(r)[:-1], 4))


def as_matrix(q) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of unit quaternions q (n, 4): world = R @ body."""
    q2 = _rows(q, 4)
    cols = [rotate(q2, np.tile(e, (q2.shape[0], 1))) for e in np.eye(3)]
    return np.stack(cols, axis=-1).reshape((*np.shape(q)[:-1], 3, 3))


__all__ = ["as_matrix", "drift_orientation", "from_rotvec", "multiply", "qexp", "qmul",
           "qnormalize", "qrotate", "rotate"]
