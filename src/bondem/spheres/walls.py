"""Walls and rigid bodies of the 3D model, driven kinematically: infinite planes, spheres
(an indenter) and axis-aligned boxes (a platen, a punch). They use the simulation's contact
model through the same contact function as particle pairs (the body acts as a particle of
infinite mass: of infinite radius on a plane or a box, of its own radius on a sphere),
translate with a prescribed velocity (constant, or a function of time), do not rotate, and
report the total force [N] the particles exert on them (``force``, after a run)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..materials import Material
from ..validation import BondemInputError, finite_array, positive
from .layout import BOX, G_A, G_KIND, G_R, NGEO, PLANE, SPHERE

Velocity = tuple[float, float, float] | Callable[[float], tuple[float, float, float]]


class Wall3:
    """What every 3D wall has: a reference ``point`` [m] (a point of a plane, the centre of
    a body) translating with ``velocity``, a ``material`` (default: the particle's own) and
    ``force`` [N] (3,), the total force the particles exert on it at the end of the last
    step. velocity: constant (vx, vy, vz) [m/s] or a function of time t [s] returning one;
    the motion of a step uses the velocity at its mid-time. A function must be a
    module-level function for checkpoints (stored as ``module:qualname``, never imported)."""

    def _init_motion(self, point, velocity: Velocity, material: Material | None) -> None:
        self.point = finite_array(f"{self._name}.point", [point], (3,))[0]
        self.set_velocity(velocity)
        if material is not None and not isinstance(material, Material):
            raise BondemInputError(f"{self._name}.material={material!r}: expected "
                                   "bondem.Material or None")
        self.material = material
        self.force = np.zeros(3)

    @property
    def _name(self) -> str:
        return type(self).__name__

    def geometry(self) -> np.ndarray:
        """The shape's row of the kernels' wall geometry (columns ``layout.G_*``)."""
        raise NotImplementedError

    @staticmethod
    def _row(kind: int, a=None, r: float = 0.0) -> np.ndarray:
        """A geometry row: the shape ``kind``, its vector ``a`` (3,) and its radius ``r``."""
        g = np.zeros(NGEO)
        g[G_KIND] = kind
        if a is not None:
            g[G_A:G_A + 3] = a
        g[G_R] = r
        return g

    def distance(self, x: np.ndarray, radius=None) -> np.ndarray:
        """Signed distances [m] of the centres ``x`` (n, 3) to the surface (<= 0: on or
        behind a plane, inside a body: refused at a run); ``radius`` is not used (the 2D
        walls' signature)."""
        raise NotImplementedError

    def inside(self, x: np.ndarray) -> np.ndarray:
        """True for the centres ``x`` (n, 3) on or behind the surface (refused at a run)."""
        return ~(self.distance(x) > 0.0)

    def set_velocity(self, velocity: Velocity) -> None:
        """Change the motion (between runs): constant (vx, vy, vz) [m/s] or f(t)."""
        if callable(velocity):
            self.velocity_of_time = velocity
            self._constant = None
        else:
            self._constant = finite_array(f"{self._name}.velocity", [velocity], (3,))[0]
            self.velocity_of_time = None

    def velocities(self, t_mid: np.ndarray) -> np.ndarray:
        """Velocities [m/s] (k, 3) at the mid-times ``t_mid`` [s] of a chunk of steps."""
        if self._constant is not None:
            return np.broadcast_to(self._constant, (len(t_mid), 3))
        out = np.empty((len(t_mid), 3))
        f = self.velocity_of_time
        for k, t in enumerate(t_mid):
            try:
                value = f(float(t))
            except Exception as e:  # noqa: BLE001 - reported with the wall and the time
                raise BondemInputError(f"{self._name}.velocity: the velocity function {f!r} "
                                       f"raised {type(e).__name__}: {e} at t={float(t)!r}"
                                       ) from e
            try:
                out[k] = finite_array(f"{self._name}.velocity", [value], (3,))[0]
            except BondemInputError as e:
                raise BondemInputError(f"{self._name}.velocity: the velocity function {f!r} "
                                       f"returned {value!r:.80} at t={float(t)!r}; expected "
                                       f"finite (vx, vy, vz) [m/s] ({e})") from None
        return out


class PlaneWall(Wall3):
    """An infinite plane through ``point`` [m] with the unit ``normal`` (normalised here)
    pointing to the particles' side (one-sided).

    Parameters
    ----------
    point : tuple of float
        A point of the plane [m].
    normal : tuple of float
        Outward normal [-], non-zero, toward the particles.
    velocity : tuple of float or callable, optional
        (vx, vy, vz) [m/s] or f(t) returning it; default at rest.
    material : Material, optional
        The wall's material; default: the particle's own.
    """

    def __init__(self, point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
                 velocity: Velocity = (0.0, 0.0, 0.0), material: Material | None = None):
        n = finite_array("PlaneWall.normal", [normal], (3,))[0]
        scale = float(np.abs(n).max())
        if scale == 0.0:
            raise BondemInputError(f"PlaneWall.normal={normal!r}: must be a non-zero vector")
        n = n / scale
        self.normal = n / float(np.linalg.norm(n))
        self._init_motion(point, velocity, material)

    def geometry(self) -> np.ndarray:
        return self._row(PLANE, self.normal)

    def distance(self, x, radius=None):
        return (np.asarray(x) - self.point) @ self.normal

    def __repr__(self) -> str:
        return f"PlaneWall(point={self.point.tolist()}, normal={self.normal.tolist()})"


class DrivenSphere(Wall3):
    """A rigid sphere of ``radius`` [m] centred at ``center`` [m] (an indenter).

    Parameters
    ----------
    center : tuple of float
        Centre [m].
    radius : float
        Radius [m], > 0.
    velocity : tuple of float or callable, optional
        (vx, vy, vz) [m/s] or f(t) returning it; default at rest.
    material : Material, optional
        The body's material; default: the particle's own.
    """

    def __init__(self, center, radius: float, velocity: Velocity = (0.0, 0.0, 0.0),
                 material: Material | None = None):
        self.radius = positive("DrivenSphere.radius", radius)
        self._init_motion(center, velocity, material)

    def geometry(self) -> np.ndarray:
        return self._row(SPHERE, r=self.radius)

    def distance(self, x, radius=None):
        return np.linalg.norm(np.asarray(x) - self.point, axis=-1) - self.radius

    def __repr__(self) -> str:
        return f"DrivenSphere(center={self.point.tolist()}, radius={self.radius!r})"


class DrivenBox(Wall3):
    """A rigid axis-aligned box centred at ``center`` [m] with ``half_size`` [m] (hx, hy,
    hz) (a platen, a punch).

    Parameters
    ----------
    center : tuple of float
        Centre [m].
    half_size : tuple of float
        Half extents (hx, hy, hz) [m], each > 0.
    velocity : tuple of float or callable, optional
        (vx, vy, vz) [m/s] or f(t) returning it; default at rest.
    material : Material, optional
        The body's material; default: the particle's own.
    """

    def __init__(self, center, half_size, velocity: Velocity = (0.0, 0.0, 0.0),
                 material: Material | None = None):
        h = finite_array("DrivenBox.half_size", [half_size], (3,))[0]
        if (h <= 0).any():
            raise BondemInputError(f"DrivenBox.half_size={half_size!r}: each half extent "
                                   "must be > 0 [m]")
        self.half_size = h
        self._init_motion(center, velocity, material)

    def geometry(self) -> np.ndarray:
        return self._row(BOX, self.half_size)

    def distance(self, x, radius=None):
        d = np.abs(np.asarray(x) - self.point) - self.half_size  # > 0: outside that slab
        deepest = d.max(axis=-1)  # the signed distance inside; a lower bound outside
        out = np.linalg.norm(np.maximum(d, 0.0), axis=-1)
        return np.where(deepest > 0.0, np.maximum(out, deepest), deepest)

    def __repr__(self) -> str:
        return (f"DrivenBox(center={self.point.tolist()}, "
                f"half_size={self.half_size.tolist()})")


__all__ = ["DrivenBox", "DrivenSphere", "PlaneWall", "Wall3"]
