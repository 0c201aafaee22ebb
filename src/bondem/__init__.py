"""bondem: Discrete Element Method for cohesive granular materials (2D disks).

Public API: ``Simulation``, ``Material``, ``contact.Linear`` / ``Hertz`` / ``Luding``,
``walls.Line``, ``bonds`` (models, criteria), ``generation`` (packings), ``measure``
(stress, porosity, coordination, elastic constants), ``io`` (checkpoints, VTK),
``scenarios`` (laboratory tests, scenario files). SI units throughout.
"""

from . import bonds, contact, generation, io, measure, walls
from .materials import Material
from .simulation import Simulation
from .state import FIX_ROT, FIX_X, FIX_Y
from .validation import BondemInputError

__version__ = "0.1.0"
__all__ = ["FIX_ROT", "FIX_X", "FIX_Y", "BondemInputError", "Material", "Simulation",
           "bonds", "contact", "generation", "io", "measure", "walls"]
