"""The deformable periodic cell: its state array, the image shifts and the compiled helpers
the step kernels call (YADE's ``Cell``, LAMMPS's triclinic box, HOOMD's ``Box``).

The cell is the parallelogram spanned by the columns a1, a2 of ``h`` (2x2) [m], with its
corner at the origin; it deforms with the velocity gradient L [1/s], dh/dt = L h. Space is
tiled by its images x + h s, s in Z².

Formulation: **SLLOD** (Evans & Morriss; YADE's homogeneous deformation of positions). The
particles' velocities ``v`` are fluctuations about the affine field L x:

    dx/dt = v + L x,    m dv/dt = F - m L v,    dθ/dt = ω (absolute),

so a pair (i, j) sees the relative velocity v_i - v_j + L (x_i - x_j - h s) and the
fluctuating momentum obeys dP/dt = -L P (the forces sum to zero). Discretised in velocity
Verlet with the exact flow of the -L v term once per step, between the first half kick and
the drift, v <- E (v + dt/2 F/m) with E = exp(-L dt) (a first-order split of that term,
whose error, dt² |L| |F|/m per step, is nil at quasi-static rates; one factor per step, not
one per half kick, as the particle update is a fifth of a step's cost), and the affine
drift x <- x + dt v + dt L x with h <- h + dt L h (a particle at rest stays at its
fractional coordinates). The work of the cell boundary is
booked as the kinetic energy the E factors change (exactly) plus the affine drift's work on
the static stress, dt (W_n + W_{n+1})/2 : L (trapezoid), W = Σ f_i ⊗ (x_j + h s - x_i) the
virial of the pair and bond forces: d(E_kin + U)/dt + dissipation = V (σ_static + σ_kin):L.

Images: a pair's shift s has components in {-1, 0, 1} (the cell is at least three search
cells wide, so a pair interacts through one image only), stored as the code
(s_x + 1) * 3 + (s_y + 1); ``img[code]`` = h s, recomputed every step. Particles are wrapped
into the cell at each neighbour-list rebuild (between rebuilds they stray at most the skin
out); at a rebuild a cell sheared by more than half a cell width is remapped to the
equivalent lattice basis a2 - m a1 (Lees–Edwards), which keeps the search O(N).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# the cell's float state ``cellv`` (one array: kernels and checkpoints); 2x2 matrices are
# stored row-major (m00, m01, m10, m11)
CV_H = 0  # h: columns are the cell vectors [m]
CV_HBI = 4  # inverse of h at the last neighbour-list rebuild [1/m]
CV_L = 8  # velocity gradient L [1/s]
CV_E = 12  # exp(-L dt): the SLLOD factor of a step (set per chunk)
CV_F = 16  # deformation gradient since the cell was set (unaffected by remaps) [-]
CV_G = 20  # h hb^-1 - I: the affine map since the last rebuild, less the identity [-]
CV_VIRC = 24  # virial Σ f ⊗ r of the contacts at the last force evaluation [N m]
CV_VIRB = 28  # the same of the bonds [N m]
CV_VIRP = 32  # the total at the evaluation before (the trapezoid of the boundary work)
CV_NREMAP = 36  # Lees–Edwards remaps so far
CV_S = 37  # E^T E - I (xx, xy, yy): the kinetic energy E changes is m vᵀ S v / 2 (per chunk)
CV_A = 40  # dt L: the affine drift of a step (per chunk) [-]
CV_AFFINE = 44  # 1 if L != 0 (per chunk): a cell at rest skips the affine terms
NCV = 45
NO_SHIFT = 4  # the image code of s = (0, 0)


def matrix(cellv: np.ndarray, at: int) -> np.ndarray:
    """The 2x2 matrix stored at ``at`` in ``cellv`` (a copy)."""
    return cellv[at:at + 4].reshape(2, 2).copy()


def new_state(h: np.ndarray) -> np.ndarray:
    """A fresh ``cellv`` for the cell ``h`` at rest (L = 0, F = I)."""
    c = np.zeros(NCV)
    c[CV_H:CV_H + 4] = h.ravel()
    c[CV_HBI:CV_HBI + 4] = np.linalg.inv(h).ravel()
    c[CV_E:CV_E + 4] = (1.0, 0.0, 0.0, 1.0)
    c[CV_F:CV_F + 4] = (1.0, 0.0, 0.0, 1.0)
    return c


def expm2(m: np.ndarray) -> np.ndarray:
    """exp(M) of a real 2x2 matrix in closed form (Cayley–Hamilton: exp(M) = e^{τ/2}
    (c I + s (M - τ/2 I)), τ = tr M, with c, s the cosh/sinh, or cos/sin, of the
    eigenvalues' half difference). scipy.linalg.expm would do it too; the core does not
    depend on scipy for one 2x2 formula."""
    m = np.asarray(m, float)
    tau = m[0, 0] + m[1, 1]
    b = m - 0.5 * tau * np.eye(2)
    q = -float(np.linalg.det(b))  # eigenvalues of b: ±sqrt(q)
    if q > 0.0:
        r = math.sqrt(q)
        c, s = math.cosh(r), math.sinh(r) / r
    elif q < 0.0:
        r = math.sqrt(-q)
        c, s = math.cos(r), math.sin(r) / r
    else:
        c, s = 1.0, 1.0
    return math.exp(0.5 * tau) * (c * np.eye(2) + s * b)


def set_step(cellv: np.ndarray, dt: float) -> None:
    """The SLLOD factor E = exp(-L dt) of the run's step ``dt`` [s], E^T E - I and dt L."""
    lg = matrix(cellv, CV_L)
    e = expm2(-dt * lg)
    cellv[CV_E:CV_E + 4] = e.ravel()
    s = e.T @ e - np.eye(2)
    cellv[CV_S:CV_S + 3] = (s[0, 0], s[0, 1], s[1, 1])
    cellv[CV_A:CV_A + 4] = (dt * lg).ravel()
    set_affine(cellv)


def set_affine(cellv: np.ndarray) -> None:
    """CV_AFFINE from L (a run's entry and a force probe set it)."""
    cellv[CV_AFFINE] = float(np.any(cellv[CV_L:CV_L + 4] != 0.0))


@njit(cache=True)
def cell_images(cellv, img):
    """img[code] = h s for the nine shifts s in {-1, 0, 1}²."""
    for sx in range(-1, 2):
        for sy in range(-1, 2):
            c = (sx + 1) * 3 + (sy + 1)
            img[c, 0] = cellv[CV_H] * sx + cellv[CV_H + 1] * sy
            img[c, 1] = cellv[CV_H + 2] * sx + cellv[CV_H + 3] * sy


@njit(cache=True, inline="always")
def _mat_left(cellv, at, dt):
    """M <- M + dt L M for the 2x2 matrix M at ``at`` (the explicit affine step)."""
    l00, l01 = cellv[CV_L], cellv[CV_L + 1]
    l10, l11 = cellv[CV_L + 2], cellv[CV_L + 3]
    m00, m01, m10, m11 = cellv[at], cellv[at + 1], cellv[at + 2], cellv[at + 3]
    cellv[at] = m00 + dt * (l00 * m00 + l01 * m10)
    cellv[at + 1] = m01 + dt * (l00 * m01 + l01 * m11)
    cellv[at + 2] = m10 + dt * (l10 * m00 + l11 * m10)
    cellv[at + 3] = m11 + dt * (l10 * m01 + l11 * m11)


@njit(cache=True)
def advance_cell(cellv, dt):
    """h and F one step on (h <- h + dt L h, the map the particles' affine drift applies),
    and G = h hb^-1 - I for the displacement check of that drift."""
    _mat_left(cellv, CV_H, dt)
    _mat_left(cellv, CV_F, dt)
    h00, h01, h10, h11 = cellv[CV_H], cellv[CV_H + 1], cellv[CV_H + 2], cellv[CV_H + 3]
    b00, b01, b10, b11 = (cellv[CV_HBI], cellv[CV_HBI + 1], cellv[CV_HBI + 2],
                          cellv[CV_HBI + 3])
    cellv[CV_G] = h00 * b00 + h01 * b10 - 1.0
    cellv[CV_G + 1] = h00 * b01 + h01 * b11
    cellv[CV_G + 2] = h10 * b00 + h11 * b10
    cellv[CV_G + 3] = h10 * b01 + h11 * b11 - 1.0


@njit(cache=True)
def half_skin2(cellv, skin, rmax):
    """Squared displacement (about the affine map since the last rebuild) up to which the
    list stays complete: a pair listed out at |r_b| >= R + skin is, after the affine map A
    and displacements of at most d, at |r| >= σ_min(A) (R + skin) - 2 d, which stays >= R
    (R <= 2 rmax) while d <= (skin - (1 - σ_min)(2 rmax + skin)) / 2. -1: rebuild now."""
    a00, a01 = cellv[CV_G] + 1.0, cellv[CV_G + 1]
    a10, a11 = cellv[CV_G + 2], cellv[CV_G + 3] + 1.0
    # smallest singular value of A: sqrt of the smallest eigenvalue of A^T A
    p = a00 * a00 + a10 * a10
    q = a01 * a01 + a11 * a11
    r = a00 * a01 + a10 * a11
    lam = 0.5 * (p + q) - math.sqrt(0.25 * (p - q) ** 2 + r * r)
    smin = math.sqrt(max(lam, 0.0))
    half = 0.5 * (skin - max(0.0, 1.0 - smin) * (2.0 * rmax + skin))
    return half * half if half > 0.0 else -1.0


@njit(cache=True)
def remap_and_wrap(cellv, x):
    """At a rebuild: remap a cell sheared beyond half a cell (a2 <- a2 - m a1, the same
    lattice), wrap the positions into the cell (x <- x - h floor(h^-1 x): particles inside
    are not touched), take h as the rebuild's reference (CV_HBI) and set G = 0."""
    h00, h01, h10, h11 = cellv[CV_H], cellv[CV_H + 1], cellv[CV_H + 2], cellv[CV_H + 3]
    m = math.floor((h01 * h00 + h11 * h10) / (h00 * h00 + h10 * h10) + 0.5)
    if m != 0.0:
        h01 -= m * h00
        h11 -= m * h10
        cellv[CV_H + 1] = h01
        cellv[CV_H + 3] = h11
        cellv[CV_NREMAP] += 1.0
    det = h00 * h11 - h01 * h10
    i00, i01, i10, i11 = h11 / det, -h01 / det, -h10 / det, h00 / det
    for i in range(x.shape[0]):
        u = math.floor(i00 * x[i, 0] + i01 * x[i, 1])
        w = math.floor(i10 * x[i, 0] + i11 * x[i, 1])
        if u != 0.0 or w != 0.0:
            x[i, 0] -= h00 * u + h01 * w
            x[i, 1] -= h10 * u + h11 * w
    cellv[CV_HBI] = i00
    cellv[CV_HBI + 1] = i01
    cellv[CV_HBI + 2] = i10
    cellv[CV_HBI + 3] = i11
    for c in range(4):
        cellv[CV_G + c] = 0.0


@njit(cache=True, inline="always")
def image_code(cellv, dx, dy):
    """Image code of the minimum image of a short vector d = x_i - x_j: the shift s with
    x_j + h s nearest x_i (round of the fractional components of d)."""
    h00, h01, h10, h11 = cellv[CV_H], cellv[CV_H + 1], cellv[CV_H + 2], cellv[CV_H + 3]
    det = h00 * h11 - h01 * h10
    sx = min(1, max(-1, int(math.floor((h11 * dx - h01 * dy) / det + 0.5))))
    sy = min(1, max(-1, int(math.floor((-h10 * dx + h00 * dy) / det + 0.5))))
    return (sx + 1) * 3 + (sy + 1)


def minimum_image(cellv: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Minimum images of vectors d (k, 2) = x_i - x_j [m]: d - h s (numpy, host side)."""
    h = matrix(cellv, CV_H)
    s = np.round(np.linalg.solve(h, d.T)).T
    return d - s @ h.T


def widths(h: np.ndarray) -> tuple[float, float]:
    """Perpendicular widths [m] of the cell across a1 (between the sides along a2) and
    across a2."""
    area = abs(float(np.linalg.det(h)))
    return area / float(np.hypot(*h[:, 1])), area / float(np.hypot(*h[:, 0]))


def wrap(cellv: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Positions (k, 2) [m] brought into the cell (a copy)."""
    h = matrix(cellv, CV_H)
    u = np.linalg.solve(h, np.asarray(x, float).T).T
    return (u - np.floor(u)) @ h.T
