"""Walls: infinite lines (planes of the 2D model) with a unit normal pointing to the side
where the particles are. They use the simulation's contact model, as particle pairs do (the
wall acts as a particle of infinite mass and radius), and report the total force received.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .materials import Material
from .validation import BondemInputError, finite_array

Velocity = tuple[float, float] | Callable[[float], tuple[float, float]]
_FAST = (float, int, np.float64)  # element types of a velocity tuple taken without checks


class Line:
    """An infinite wall through ``point`` [m] with ``normal`` (normalised here).

    velocity: constant (vx, vy) [m/s] or a function of time t [s] returning (vx, vy); the
    wall translates with it (the motion of step k uses the velocity at its mid-time). The
    function is called once when the wall is added (at the simulation's time), then for every
    step; an exception it raises, or a value that is not two finite numbers, becomes a
    ``BondemInputError`` naming ``Line.velocity`` and the time.
    material: the wall's material for pair coefficients (default: the particle's own).
    After a run, ``force`` [N] is the total force the particles exert on the wall.
    A particle whose centre is on or behind the wall (not on the side the normal points to)
    is refused at the start of a run.
    """

    def __init__(self, point=(0.0, 0.0), normal=(0.0, 1.0), velocity: Velocity = (0.0, 0.0),
                 material: Material | None = None):
        self.point = finite_array("Line.point", [point], (2,))[0]
        n = finite_array("Line.normal", [normal], (2,))[0]
        scale = float(np.abs(n).max())  # scaled first: no overflow or underflow in hypot
        if scale == 0.0:
            raise BondemInputError(f"Line.normal={normal!r}: must be a non-zero vector")
        n = n / scale
        self.normal = n / float(np.hypot(*n))
        self.set_velocity(velocity)
        if material is not None and not isinstance(material, Material):
            raise BondemInputError(f"Line.material={material!r}: expected bondem.Material "
                                   "or None")
        self.material = material
        self.force = np.zeros(2)

    def set_velocity(self, velocity: Velocity) -> None:
        """Change the wall's motion (between runs): constant (vx, vy) [m/s] or f(t)."""
        if callable(velocity):
            self.velocity_of_time = velocity
            self._constant = None
        else:
            self._constant = finite_array("Line.velocity", [velocity], (2,))[0]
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
                raise BondemInputError(f"Line.velocity: the velocity function {f!r} raised "
                                       f"{type(e).__name__}: {e} at t={float(t)!r}") from e
            if (type(value) is tuple and len(value) == 2 and type(value[0]) in _FAST
                    and type(value[1]) in _FAST):
                out[k, 0], out[k, 1] = value  # the common case, checked for finiteness below
                continue
            try:
                out[k] = finite_array("Line.velocity", [value], (2,))[0]
            except BondemInputError as e:
                raise BondemInputError(f"Line.velocity: the velocity function {f!r} returned "
                                       f"{value!r:.80} at t={float(t)!r}; expected finite "
                                       f"(vx, vy) [m/s] ({e})") from None
        bad = ~np.isfinite(out).all(axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            raise BondemInputError(f"Line.velocity: the velocity function {f!r} returned "
                                   f"{tuple(out[k].tolist())} at t={float(t_mid[k])!r}; "
                                   "expected finite (vx, vy) [m/s] (no NaN or Inf)")
        return out

    def __repr__(self) -> str:
        return f"Line(point={self.point.tolist()}, normal={self.normal.tolist()})"
