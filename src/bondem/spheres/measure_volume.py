"""Volumes of spheres cut by a box or a cylinder, and the porosities they give (re-exported by
``bondem.spheres.measure``).

Method: a sphere is integrated over its slices z = const; each slice is a disk of radius
ρ(z) whose area inside the box (a rectangle) is the 2D ``measure.disk_area_in_box``, exact,
and inside a cylinder a lens of two circles, exact. The θ range of z = zc + R sin θ is split
where the slice's form changes (a circle through a side, a corner, or tangent to the
cylinder), and each piece is integrated by Gauss–Legendre after a cosine map that makes the
square-root behaviour at the piece ends analytic: the error is at round-off level (the tests
check 1e-12 against the cap, octant and coaxial-cylinder closed forms). Spheres wholly
inside a box count 4/3 π R³, wholly outside 0, without slicing.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..measure import disk_area_in_box
from ..validation import BondemInputError, positive

if TYPE_CHECKING:
    from .simulation import Simulation

__all__ = ["cylinder_porosity", "porosity", "sphere_volume_in_box",
           "sphere_volume_in_cylinder"]


_S, _W = np.polynomial.legendre.leggauss(20)
_S, _W = 0.5 * (_S + 1.0), 0.5 * _W  # Gauss–Legendre on [0, 1]


def _sliced_volume(zc, r, z0, z1, critical, area) -> np.ndarray:
    """Σ-free volumes [m³] of spheres (centre heights ``zc``, radii ``r``) between z0 and z1
    from their slices: V = ∫ A(ρ) dz with z = zc + r sin θ, ρ = r cos θ. ``critical`` (n, m):
    the slice radii at which A(ρ) changes form (a circle through a side or a corner); the
    θ range is split there, and on each piece θ = a + (b - a)(1 - cos π s)/2 makes the
    square-root behaviour of A at the piece ends analytic in s, so the 20-point
    Gauss–Legendre rule converges geometrically (round-off level, see the tests).
    ``area(k, ρ)``: the slice areas of spheres ``k`` at radii ``ρ`` (flat arrays)."""
    lo = np.arcsin(np.clip((z0 - zc) / r, -1.0, 1.0))
    hi = np.arcsin(np.clip((z1 - zc) / r, -1.0, 1.0))
    t = np.arccos(np.clip(critical / r[:, None], 0.0, 1.0))
    cuts = np.concatenate([lo[:, None], hi[:, None], t, -t], axis=1)
    cuts = np.sort(np.clip(cuts, lo[:, None], hi[:, None]), axis=1)
    a, b = cuts[:, :-1, None], cuts[:, 1:, None]  # (n, pieces, 1)
    theta = a + (b - a) * 0.5 * (1.0 - np.cos(np.pi * _S))
    jac = (b - a) * 0.5 * np.pi * np.sin(np.pi * _S)
    rho = r[:, None, None] * np.cos(theta)
    k = np.broadcast_to(np.arange(len(r))[:, None, None], rho.shape)
    ok = rho > 0.0
    a_slice = np.zeros(rho.shape)
    a_slice[ok] = area(k[ok], rho[ok])
    return np.sum(a_slice * rho * jac * _W, axis=(1, 2))  # dz = r cos θ dθ = ρ dθ


def _centres(x: ArrayLike, radius: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, float).reshape(-1, 3)
    return x, np.ascontiguousarray(np.broadcast_to(np.asarray(radius, float), (len(x),)))


def sphere_volume_in_box(x: ArrayLike, radius: ArrayLike, box) -> np.ndarray:
    """Volume [m³] of each sphere (centres ``x`` (n, 3), ``radius`` [m]) inside the box
    (xmin, xmax, ymin, ymax, zmin, zmax) [m]: the exact slice areas of the 2D
    ``measure.disk_area_in_box`` integrated over z (``_sliced_volume``; relative error at
    round-off level, 1e-12 in the tests, against the caps' and the octants' closed forms).

    Parameters
    ----------
    x : array_like
        Centres [m], shape (n, 3).
    radius : array_like
        Radii [m], shape (n,) or a scalar.
    box : tuple of float
        (xmin, xmax, ymin, ymax, zmin, zmax) [m].

    Returns
    -------
    numpy.ndarray
        Volume [m³] of each sphere in the box, shape (n,).
    """
    x, r = _centres(x, radius)
    b = _check_box(box)
    lo, hi = np.array(b[0::2]), np.array(b[1::2])
    inside = ((x - r[:, None] >= lo) & (x + r[:, None] <= hi)).all(axis=1)
    outside = ((x + r[:, None] <= lo) | (x - r[:, None] >= hi)).any(axis=1)
    out = np.where(inside, 4.0 / 3.0 * np.pi * r**3, 0.0)
    cut = ~(inside | outside)  # only these are sliced
    if cut.any():
        out[cut] = _box_slices(x[cut], r[cut], b)
    return out


def _box_slices(x: np.ndarray, r: np.ndarray, b: tuple[float, ...]) -> np.ndarray:
    """``sphere_volume_in_box`` of spheres that the box's faces cut."""
    dx = np.abs(np.array(b[:2])[None, :] - x[:, :1])
    dy = np.abs(np.array(b[2:4])[None, :] - x[:, 1:2])
    corners = np.hypot(dx[:, :, None], dy[:, None, :]).reshape(len(x), 4)
    crit = np.concatenate([dx, dy, corners], axis=1)

    def area(k, rho):
        return disk_area_in_box(x[k, :2], rho, b[:4])

    return np.maximum(_sliced_volume(x[:, 2], r, b[4], b[5], crit, area), 0.0)


def _lens(s, rho, rc):
    """Area [m²] of a disk of radius ρ at distance s from the centre of a disk of radius
    rc inside it (the lens of two circles)."""
    out = np.where(s >= rho + rc, 0.0, np.pi * np.minimum(rho, rc) ** 2)
    part = (s > np.abs(rc - rho)) & (s < rho + rc)
    s, p, c = s[part], rho[part], np.broadcast_to(rc, rho.shape)[part]
    a1 = np.arccos(np.clip((s * s + p * p - c * c) / (2 * s * p), -1.0, 1.0))
    a2 = np.arccos(np.clip((s * s + c * c - p * p) / (2 * s * c), -1.0, 1.0))
    tri = np.sqrt(np.maximum((-s + p + c) * (s + p - c) * (s - p + c) * (s + p + c), 0.0))
    out[part] = p * p * a1 + c * c * a2 - 0.5 * tri
    return out


def sphere_volume_in_cylinder(x: ArrayLike, radius: ArrayLike, cylinder_radius: float,
                              bottom: float, top: float, center=(0.0, 0.0)) -> np.ndarray:
    """Volume [m³] of each sphere inside the cylinder of axis z through ``center`` (x, y)
    [m], of ``cylinder_radius`` [m], between ``bottom`` and ``top`` [m]: the exact lens
    areas of its slices integrated over z (``_sliced_volume``; round-off level).

    Parameters
    ----------
    x : array_like
        Centres [m], shape (n, 3).
    radius : array_like
        Radii [m], shape (n,) or a scalar.
    cylinder_radius : float
        The cylinder's radius [m], > 0.
    bottom, top : float
        Its end planes z [m], bottom < top.
    center : tuple of float, optional
        Its axis (x, y) [m]; default the z axis.

    Returns
    -------
    numpy.ndarray
        Volume [m³] of each sphere in the cylinder, shape (n,).
    """
    x, r = _centres(x, radius)
    rc = positive("cylinder_radius", cylinder_radius)
    if not float(bottom) < float(top):
        raise BondemInputError(f"bottom={bottom!r}, top={top!r}: need bottom < top [m]")
    z0, z1 = float(bottom), float(top)
    s = np.hypot(x[:, 0] - float(center[0]), x[:, 1] - float(center[1]))
    inside = (s + r <= rc) & (x[:, 2] - r >= z0) & (x[:, 2] + r <= z1)
    outside = (s - r >= rc) | (x[:, 2] + r <= z0) | (x[:, 2] - r >= z1)
    out = np.where(inside, 4.0 / 3.0 * np.pi * r**3, 0.0)
    cut = ~(inside | outside)  # only these are sliced
    if cut.any():
        sc, xc, rcut = s[cut], x[cut], r[cut]
        crit = np.stack([np.abs(rc - sc), rc + sc], axis=1)

        def area(k, rho):
            return _lens(sc[k], rho, rc)

        out[cut] = np.maximum(_sliced_volume(xc[:, 2], rcut, z0, z1, crit, area), 0.0)
    return out


def _check_box(box) -> tuple[float, ...]:
    try:
        b = tuple(float(v) for v in box)
    except (TypeError, ValueError):
        raise BondemInputError(f"box={box!r}: expected (xmin, xmax, ymin, ymax, zmin, zmax)"
                               ) from None
    if (len(b) != 6 or not all(math.isfinite(v) for v in b)
            or not (b[0] < b[1] and b[2] < b[3] and b[4] < b[5])):
        raise BondemInputError(f"box={box!r}: expected finite (xmin, xmax, ymin, ymax, "
                               "zmin, zmax), each min < max [m]")
    return b


def _particles(sim: Simulation):
    if sim.particles.n == 0:
        raise BondemInputError("measure: the simulation has no particles")
    return sim.particles


def porosity(sim: Simulation, box=None) -> float:
    """Porosity [-] of the box (xmin, xmax, ymin, ymax, zmin, zmax) [m]: 1 - Σ |sphere ∩
    box| / |box| (``sphere_volume_in_box``; overlaps counted twice, as in every DEM
    porosity). Default box: the spheres' bounding box.

    Parameters
    ----------
    sim : Simulation
        The 3D simulation.
    box : tuple of float, optional
        (xmin, xmax, ymin, ymax, zmin, zmax) [m]; default the bounding box.

    Returns
    -------
    float
        Porosity [-].
    """
    p = _particles(sim)
    b = _bounding_box(sim) if box is None else _check_box(box)
    solid = float(np.sum(sphere_volume_in_box(p.x, p.radius, b)))
    return 1.0 - solid / ((b[1] - b[0]) * (b[3] - b[2]) * (b[5] - b[4]))


def cylinder_porosity(sim: Simulation, cylinder_radius: float, bottom: float, top: float,
                      center=(0.0, 0.0)) -> float:
    """Porosity [-] of a cylinder of axis z (``sphere_volume_in_cylinder``): 1 - Σ |sphere
    ∩ cylinder| / (π R² (top - bottom)).

    Parameters
    ----------
    sim : Simulation
        The 3D simulation.
    cylinder_radius : float
        Radius R [m], > 0.
    bottom, top : float
        End planes z [m], bottom < top.
    center : tuple of float, optional
        The axis (x, y) [m]; default the z axis.

    Returns
    -------
    float
        Porosity [-].
    """
    p = _particles(sim)
    v = sphere_volume_in_cylinder(p.x, p.radius, cylinder_radius, bottom, top, center)
    return 1.0 - float(np.sum(v)) / (math.pi * cylinder_radius**2 * (top - bottom))


def _bounding_box(sim: Simulation) -> tuple[float, ...]:
    """(x_lo, x_hi, y_lo, y_hi, z_lo, z_hi) [m] of the spheres' extent."""
    p = sim.particles
    lo = (p.x - p.radius[:, None]).min(axis=0)
    hi = (p.x + p.radius[:, None]).max(axis=0)
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2])
