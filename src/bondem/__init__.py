"""bondem: Discrete Element Method for cohesive granular materials (2D disks).

Public API: ``Simulation``, ``Material``, ``contact.Linear`` / ``contact.Hertz``,
``walls.Line``. SI units throughout.
"""

from . import bonds, contact, walls
from .materials import Material
from .simulation import Simulation
from .state import FIX_ROT, FIX_X, FIX_Y
from .validation import BondemInputError

__version__ = "0.1.0"
__all__ = ["FIX_ROT", "FIX_X", "FIX_Y", "BondemInputError", "Material", "Simulation",
           "bonds", "contact", "walls"]
