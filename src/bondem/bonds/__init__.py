"""Cohesive bonds (section 3 of the seed): Lagrangian kinematics from a reference state
(eqs. 4-6), cohesion law ψ (eq. 7), failure criteria κ (eqs. 8-9), damage and plasticity.

Build a ``BondModel(law=LinearElastic(...), criterion=Paraboloid(...))`` and give it to
``Simulation.bond(pairs, model)`` or ``Simulation.bond_touching(model)``; ``Unbreakable()``
(or ``criterion=None``) is a bond that never fails. ``LinearSum`` and ``Beam`` (and a twist
strength ``mt_c``, a twisting stiffness ``ktw``) are for the 3D bond only.
"""

from .criteria import (
    Beam,
    Elliptic,
    LinearSum,
    Paraboloid,
    TensionOnly,
    Thresholds,
    Unbreakable,
)
from .model import BondModel, Damage, LinearElastic, Plasticity
from .store import Bonds

__all__ = ["Beam", "BondModel", "Bonds", "Damage", "Elliptic", "LinearElastic", "LinearSum",
           "Paraboloid", "Plasticity", "TensionOnly", "Thresholds", "Unbreakable"]
