"""bondem: Discrete Element Method for cohesive granular materials (2D disks).

Public API: ``Simulation``, ``Material``, ``contact.Linear`` / ``Hertz`` / ``Luding``,
``walls.Line`` / ``Box`` / ``Circle``, ``bonds`` (models, criteria), ``generation``
(packings), ``measure`` (stress, porosity, coordination, elastic constants), ``io``
(checkpoints, VTK),
``scenarios`` (laboratory tests, scenario files). SI units throughout.

Layout: one package per concept (``engine``, ``contact``, ``bonds``, ``periodic_cell``,
``measure``, ``generation``, ``scenarios``, ``campaign``, ``io``); at the root only the
facade (``simulation``), the shims that keep old import paths (``cell``, ``energy``, ...:
"Moved to ..." in their docstring) and pieces every layer uses. The code of today is 2D;
3D code goes into a ``spheres`` package beside it, mirroring its names, while the scalar
contact laws, the criteria, damage and plasticity laws, the host-side models, the scenario
schema, campaigns and ``io`` stay shared (docs/contributing/design.md, "The map of the
house").
"""

# first, before numba is imported and before any parallel kernel runs: the threading layer
# and the thread count (see bondem.parallel)
from . import parallel

parallel.configure()

from . import bonds, contact, generation, io, measure, walls  # noqa: E402
from ._version import __version__ as __version__  # noqa: E402 (re-exported)
from .materials import Material  # noqa: E402
from .periodic_cell.control import StrainRate, Stress  # noqa: E402
from .simulation import Simulation  # noqa: E402
from .state import FIX_ROT, FIX_X, FIX_Y  # noqa: E402
from .validation import BondemInputError  # noqa: E402

__all__ = ["FIX_ROT", "FIX_X", "FIX_Y", "BondemInputError", "Material", "Simulation",
           "StrainRate", "Stress",
           "bonds", "contact", "generation", "io", "measure", "parallel", "walls"]
