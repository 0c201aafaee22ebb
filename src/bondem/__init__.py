"""bondem: Discrete Element Method for cohesive granular materials (2D disks).

Public API: ``Simulation``, ``Material``, ``contact.Linear`` / ``Hertz`` / ``Luding``,
``walls.Line`` / ``Box`` / ``Circle``, ``bonds`` (models, criteria), ``generation``
(packings), ``measure`` (stress, porosity, coordination, elastic constants), ``io``
(checkpoints, VTK),
``scenarios`` (laboratory tests, scenario files). SI units throughout.
"""

# first, before numba is imported and before any parallel kernel runs: the threading layer
# and the thread count (see bondem.parallel)
from . import parallel

parallel.configure()

from . import bonds, contact, generation, io, measure, walls  # noqa: E402
from ._version import __version__ as __version__  # noqa: E402 (re-exported)
from .cell_control import StrainRate, Stress  # noqa: E402
from .materials import Material  # noqa: E402
from .simulation import Simulation  # noqa: E402
from .state import FIX_ROT, FIX_X, FIX_Y  # noqa: E402
from .validation import BondemInputError  # noqa: E402

__all__ = ["FIX_ROT", "FIX_X", "FIX_Y", "BondemInputError", "Material", "Simulation",
           "StrainRate", "Stress",
           "bonds", "contact", "generation", "io", "measure", "parallel", "walls"]
