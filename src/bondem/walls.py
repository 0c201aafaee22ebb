"""Walls and rigid bodies driven kinematically: infinite lines (planes of the 2D model) with
a unit normal pointing to the side where the particles are, rectangles (a flat punch) and
circles (a Brinell indenter). They use the simulation's contact model, as particle pairs do
(the shape acts as a particle of infinite mass; of infinite radius on a line, a face or a
sharp corner, of its own radius on a circle: ``bondem.shapes``), translate with a prescribed
velocity and report the total force received.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from . import shapes as S
from .materials import Material
from .validation import BondemInputError, finite_array

Velocity = tuple[float, float] | Callable[[float], tuple[float, float]]
_FAST = (float, int, np.float64)  # element types of a velocity tuple taken without checks


class Wall:
    """What every wall shape has: a reference ``point`` [m] that translates with
    ``velocity``, a ``material`` and, after a run, the total ``force`` [N] the particles
    exert on it.

    velocity: constant (vx, vy) [m/s] or a function of time t [s] returning (vx, vy); the
    wall translates with it (the motion of step k uses the velocity at its mid-time). The
    function is called once when the wall is added (at the simulation's time), then for every
    step; an exception it raises, or a value that is not two finite numbers, becomes a
    ``BondemInputError`` naming ``Line.velocity`` (``Box.velocity``...) and the time.
    material: the wall's material for pair coefficients (default: the particle's own).
    A particle whose centre is on or behind the wall (inside a rigid body) is refused at the
    start of a run.
    """

    def _init_motion(self, point, velocity: Velocity, material: Material | None) -> None:
        self.point = finite_array(f"{self._name}.point", [point], (2,))[0]
        self.set_velocity(velocity)
        if material is not None and not isinstance(material, Material):
            raise BondemInputError(f"{self._name}.material={material!r}: expected "
                                   "bondem.Material or None")
        self.material = material
        self.force = np.zeros(2)

    @property
    def _name(self) -> str:
        return type(self).__name__

    def geometry(self) -> np.ndarray:
        """The shape's row of the engine's ``wall_geo`` (columns ``shapes.G_*``)."""
        raise NotImplementedError

    def distance(self, x: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """Distances [m] of the centres ``x`` (n, 2) to the surface (< 0: behind a line,
        inside a body); a disk of radius r touches the wall where it is below r."""
        x = np.ascontiguousarray(x, float).reshape(-1, 2)
        radius = np.ascontiguousarray(radius, float).reshape(-1)
        return S.gaps(x, radius, self.point.reshape(1, 2), self.geometry().reshape(1, -1),
                      0)[1]

    def set_velocity(self, velocity: Velocity) -> None:
        """Change the wall's motion (between runs): constant (vx, vy) [m/s] or f(t)."""
        if callable(velocity):
            self.velocity_of_time = velocity
            self._constant = None
        else:
            self._constant = finite_array(f"{self._name}.velocity", [velocity],
                                          (2,))[0]
            self.velocity_of_time = None

    def velocities(self, t_mid: np.ndarray) -> np.ndarray:
        """Velocities [m/s] at the mid-times ``t_mid`` of a chunk of steps, shape (k, 2)."""
        if self._constant is not None:
            return np.broadcast_to(self._constant, (len(t_mid), 2))
        out = np.empty((len(t_mid), 2))
        f = self.velocity_of_time
        for k, t in enumerate(t_mid):
            try:
                value = f(float(t))
            except Exception as e:  # noqa: BLE001 - reported with the wall and the time
                raise BondemInputError(f"{self._name}.velocity: the velocity function {f!r} raised "
                                       f"{type(e).__name__}: {e} at t={float(t)!r}") from e
            if (type(value) is tuple and len(value) == 2 and type(value[0]) in _FAST
                    and type(value[1]) in _FAST):
                out[k, 0], out[k, 1] = value  # the common case, checked for finiteness below
                continue
            try:
                out[k] = finite_array(f"{self._name}.velocity", [value], (2,))[0]
            except BondemInputError as e:
                raise BondemInputError(f"{self._name}.velocity: the velocity function {f!r} "
                                       f"returned {value!r:.80} at t={float(t)!r}; expected finite "
                                       f"(vx, vy) [m/s] ({e})") from None
        bad = ~np.isfinite(out).all(axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            raise BondemInputError(f"{self._name}.velocity: the velocity function {f!r} returned "
                                   f"{tuple(out[k].tolist())} at t={float(t_mid[k])!r}; "
                                   "expected finite (vx, vy) [m/s] (no NaN or Inf)")
        return out


class Line(Wall):
    """An infinite wall through ``point`` [m] with ``normal`` (normalised here), one-sided:
    the particles are on the side the normal points to. Motion and material: ``Wall``.

    Parameters
    ----------
    point : tuple of float, optional
        A point of the line [m]; default (0, 0).
    normal : tuple of float, optional
        The normal [-], non-zero (normalised here), pointing to the particles' side;
        default (0, 1).
    velocity : tuple of float or callable, optional
        Constant (vx, vy) [m/s] or a function of time t [s] returning (vx, vy); default
        (0, 0).
    material : Material, optional
        The wall's material; default: the particle's own.
    """

    def __init__(self, point=(0.0, 0.0), normal=(0.0, 1.0), velocity: Velocity = (0.0, 0.0),
                 material: Material | None = None):
        n = finite_array("Line.normal", [normal], (2,))[0]
        scale = float(np.abs(n).max())  # scaled first: no overflow or underflow in hypot
        if scale == 0.0:
            raise BondemInputError(f"Line.normal={normal!r}: must be a non-zero vector")
        n = n / scale
        self.normal = n / float(np.hypot(*n))
        self._init_motion(point, velocity, material)

    def geometry(self) -> np.ndarray:
        g = np.zeros(S.NGEO)
        g[S.G_AX], g[S.G_AY], g[S.G_KIND] = self.normal[0], self.normal[1], S.LINE
        return g

    def __repr__(self) -> str:
        return f"Line(point={self.point.tolist()}, normal={self.normal.tolist()})"


def _positive(name: str, value, allow_zero: bool = False) -> float:
    v = float(finite_array(name, [value], ())[0]) if np.ndim(value) == 0 else math.nan
    if not (v >= 0.0 if allow_zero else v > 0.0):
        raise BondemInputError(f"{name}={value!r}: must be a finite number "
                               f"{'>= 0' if allow_zero else '> 0'} [m]")
    return v


class Box(Wall):
    """A rigid rectangle (a flat punch, a platen of finite width) centred at ``point`` [m],
    of ``size`` = (width, height) [m] along its axes (e1 at ``angle`` [rad] from x, e2
    normal to it), with its corners rounded by ``rounding`` [m] (0: sharp). Two-sided: a
    particle touches whichever face or corner is nearest. It translates and never rotates.
    Motion and material: ``Wall``.

    Parameters
    ----------
    point : tuple of float, optional
        The centre [m]; default (0, 0).
    size : tuple of float, optional
        (width, height) [m], both > 0; default (1, 1).
    angle : float, optional
        Angle of the width's axis e1 from x [rad]; default 0.
    rounding : float, optional
        Corner radius [m], >= 0 (0: sharp corners); default 0.
    velocity : tuple of float or callable, optional
        Constant (vx, vy) [m/s] or a function of time t [s] returning (vx, vy); default
        (0, 0).
    material : Material, optional
        The wall's material; default: the particle's own.
    """

    def __init__(self, point=(0.0, 0.0), size=(1.0, 1.0), angle: float = 0.0,
                 rounding: float = 0.0, velocity: Velocity = (0.0, 0.0),
                 material: Material | None = None):
        sz = finite_array("Box.size", [size], (2,))[0]
        if not (sz > 0.0).all():
            raise BondemInputError(f"Box.size={size!r}: (width, height) must be > 0 [m]")
        self.size = sz
        self.angle = float(finite_array("Box.angle", [angle], ())[0])
        self.rounding = _positive("Box.rounding", rounding, allow_zero=True)
        self._init_motion(point, velocity, material)

    def geometry(self) -> np.ndarray:
        g = np.zeros(S.NGEO)
        g[S.G_AX], g[S.G_AY] = math.cos(self.angle), math.sin(self.angle)
        g[S.G_KIND] = S.ROUNDED_BOX
        g[S.G_A], g[S.G_B] = 0.5 * self.size[0], 0.5 * self.size[1]
        g[S.G_ROUND] = self.rounding
        return g

    def outline(self, per_corner: int = 8) -> np.ndarray:
        """The boundary [m], counter-clockwise (k, 2); each rounded corner as
        ``per_corner`` points of its arc."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        e1, e2 = np.array([c, s]), np.array([-s, c])
        a, b = 0.5 * self.size
        pts = []
        for k, (sa, sb) in enumerate(((1, -1), (1, 1), (-1, 1), (-1, -1))):
            corner = self.point + sa * a * e1 + sb * b * e2
            if self.rounding == 0.0:
                pts.append(corner)
                continue
            for t in np.linspace(-0.5 * math.pi, 0.0, per_corner) + 0.5 * math.pi * k:
                pts.append(corner + self.rounding * (math.cos(t) * e1 + math.sin(t) * e2))
        return np.array(pts)

    def __repr__(self) -> str:
        return (f"Box(point={self.point.tolist()}, size={self.size.tolist()}, "
                f"angle={self.angle}, rounding={self.rounding})")


class Circle(Wall):
    """A rigid disk of ``radius`` R [m] centred at ``point`` [m] (a Brinell-like indenter):
    a particle of radius r meets it with the disk–disk contact law of effective radius
    R r / (R + r) and infinite mass. Motion and material: ``Wall``.

    Parameters
    ----------
    point : tuple of float, optional
        The centre [m]; default (0, 0).
    radius : float, optional
        The radius R [m], > 0; default 1.
    velocity : tuple of float or callable, optional
        Constant (vx, vy) [m/s] or a function of time t [s] returning (vx, vy); default
        (0, 0).
    material : Material, optional
        The wall's material; default: the particle's own.
    """

    def __init__(self, point=(0.0, 0.0), radius: float = 1.0, velocity: Velocity = (0.0, 0.0),
                 material: Material | None = None):
        self.radius = _positive("Circle.radius", radius)
        self._init_motion(point, velocity, material)

    def geometry(self) -> np.ndarray:
        g = np.zeros(S.NGEO)
        g[S.G_AX], g[S.G_KIND], g[S.G_ROUND] = 1.0, S.ROUNDED_BOX, self.radius
        return g

    def outline(self, points: int = 72) -> np.ndarray:
        """The boundary [m], counter-clockwise (``points``, 2)."""
        t = np.linspace(0.0, 2.0 * math.pi, points, endpoint=False)
        return self.point + self.radius * np.column_stack([np.cos(t), np.sin(t)])

    def __repr__(self) -> str:
        return f"Circle(point={self.point.tolist()}, radius={self.radius})"


__all__ = ["Box", "Circle", "Line", "Wall"]
