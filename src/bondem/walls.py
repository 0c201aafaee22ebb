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


class Line:
    """An infinite wall through ``point`` [m] with ``normal`` (normalised here).

    velocity: constant (vx, vy) [m/s] or a function of time t [s] returning (vx, vy); the
    wall translates with it (the motion of step k uses the velocity at its mid-time).
    material: the wall's material for pair coefficients (default: the particle's own).
    After a run, ``force`` [N] is the total force the particles exert on the wall.
    """

    def __init__(self, point=(0.0, 0.0), normal=(0.0, 1.0), velocity: Velocity = (0.0, 0.0),
                 material: Material | None = None):
        self.point = finite_array("Line.point", [point], (2,))[0]
        n = finite_array("Line.normal", [normal], (2,))[0]
        norm = float(np.hypot(*n))
        if norm == 0.0:
            raise BondemInputError(f"Line.normal={normal!r}: must be a non-zero vector")
        self.normal = n / norm
        self.set_velocity(velocity)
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
        for k, t in enumerate(t_mid):
            out[k] = self.velocity_of_time(float(t))
        if not np.isfinite(out).all():
            raise BondemInputError("Line.velocity: the velocity function returned NaN or Inf")
        return out

    def __repr__(self) -> str:
        return f"Line(point={self.point.tolist()}, normal={self.normal.tolist()})"
