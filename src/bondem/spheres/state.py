"""Sphere state: a structure of float64 NumPy arrays, SI units, indexed by particle id
between runs (during ``Simulation.run`` they are sorted into cell order, and put back into id
order before a callback sees them and when the run returns)."""

from __future__ import annotations

import numpy as np

from ..state import Particles

# per-particle DOF control bits (``Simulation.prescribe``): velocity component held
FIX_X = 1
FIX_Y = 2
FIX_Z = 4
FIX_RX = 8
FIX_RY = 16
FIX_RZ = 32
FIX_BITS = (FIX_X, FIX_Y, FIX_Z, FIX_RX, FIX_RY, FIX_RZ)
DOF_NAMES = ("x", "y", "z", "rx", "ry", "rz")

FIELDS_3 = ("x", "v", "force", "ext_force", "omega", "torque", "ext_torque")
FIELDS_4 = ("q",)
FIELDS_1 = ("radius", "mass", "inertia")
FIELDS_INT = ("material", "dof", "id")


class Spheres(Particles):
    """Spheres (the 2D ``Particles`` store in 3D: ``n``, ``len``, ``append`` shared).

    x [m] (n, 3) centres; v [m/s] (n, 3); q (n, 4) unit quaternions, scalar first
    (``bondem.spheres.quaternion``); omega [rad/s] (n, 3) angular velocity in the world
    frame; force [N] and torque [N m] (n, 3): the net loads of the last step (contacts,
    walls, gravity, external; local damping excluded); radius [m]; mass [kg] = 4/3 π R³ ρ
    (or given); inertia [kg m²] = 2/5 m R² (isotropic: ω integrates in the world frame);
    material: index into ``Simulation.materials``; dof: bits FIX_X ... FIX_RZ of the
    velocity components held at their prescribed value; id: stable particle id;
    ext_force [N] / ext_torque [N m] (n, 3): constant external loads added every step.
    """

    def __init__(self):
        for f in FIELDS_3:
            setattr(self, f, np.zeros((0, 3)))
        self.q = np.zeros((0, 4))
        for f in FIELDS_1:
            setattr(self, f, np.zeros(0))
        for f in FIELDS_INT:
            setattr(self, f, np.zeros(0, np.int64))

    def arrays(self) -> dict[str, np.ndarray]:
        """Every per-particle array by name."""
        return {f: getattr(self, f) for f in FIELDS_3 + FIELDS_4 + FIELDS_1 + FIELDS_INT}

    def permute(self, order: np.ndarray) -> None:
        """Every array a <- a[order]."""
        for f, a in self.arrays().items():
            setattr(self, f, np.ascontiguousarray(np.take(a, order, axis=0)))


def sphere_masses(radius: np.ndarray, density, mass) -> tuple[np.ndarray, np.ndarray]:
    """(mass [kg], inertia [kg m²]) of uniform spheres: m = 4/3 π R³ ρ unless ``mass`` is
    given, I = 2/5 m R²."""
    m = 4.0 / 3.0 * np.pi * radius**3 * density if mass is None else np.asarray(mass, float)
    return m, 0.4 * m * radius**2
