"""Particle state: a structure of NumPy arrays, SI units, indexed by particle id between runs.

During ``Simulation.run`` the arrays are reordered into cell order for speed; they are put
back into id order before any callback sees them and when the run returns.
"""

from __future__ import annotations

import numpy as np

# per-particle DOF control bits (see Simulation.prescribe)
FIX_X = 1
FIX_Y = 2
FIX_ROT = 4

FIELDS_2 = ("x", "v", "force", "ext_force")
FIELDS_1 = ("theta", "omega", "torque", "radius", "mass", "inertia", "ext_torque")
FIELDS_INT = ("material", "dof", "id")


class Particles:
    """Disks (cylinders of thickness ``thickness``).

    x [m] (n, 2) centres; v [m/s] (n, 2); theta [rad] rotation; omega [rad/s]; force [N] (n, 2)
    and torque [N m]: the net force and moment of the last step (contacts, walls, gravity,
    external; local damping excluded); radius [m]; mass [kg] = ρ π R² t; inertia [kg m²] =
    m R²/2; material: index into ``Simulation.materials``; dof: bits FIX_X | FIX_Y | FIX_ROT
    of velocity components held at their prescribed value; id: stable particle id;
    ext_force [N] / ext_torque [N m]: constant external loads added every step.
    """

    def __init__(self):
        for f in FIELDS_2:
            setattr(self, f, np.zeros((0, 2)))
        for f in FIELDS_1:
            setattr(self, f, np.zeros(0))
        self.material = np.zeros(0, np.int64)
        self.dof = np.zeros(0, np.int64)
        self.id = np.zeros(0, np.int64)

    @property
    def n(self) -> int:
        return int(self.radius.shape[0])

    def __len__(self) -> int:
        return self.n

    def arrays(self) -> dict[str, np.ndarray]:
        return {f: getattr(self, f) for f in FIELDS_2 + FIELDS_1 + FIELDS_INT}

    def append(self, **cols: np.ndarray) -> None:
        for f, a in self.arrays().items():
            setattr(self, f, np.ascontiguousarray(np.concatenate([a, cols[f]])))
