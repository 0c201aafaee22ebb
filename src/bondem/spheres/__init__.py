"""3D simulations of spheres: ``from bondem.spheres import Simulation``.

The package name is the explicit choice of dimension (the 2D ``bondem.Simulation`` of disks
is unchanged). Orientations are unit quaternions, scalar first (``quaternion``); walls are
``PlaneWall``, ``DrivenSphere`` and ``DrivenBox``; the contact models are the shared
``bondem.contact.Linear``, ``Hertz`` and ``Luding`` (with 3D twisting resistance).
"""

from .simulation import Simulation
from .walls import DrivenBox, DrivenSphere, PlaneWall

__all__ = ["DrivenBox", "DrivenSphere", "PlaneWall", "Simulation"]
