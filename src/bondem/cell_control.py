"""Moved to ``bondem.periodic_cell.control``; kept for old import paths.

The module now lives in ``bondem.periodic_cell.control`` (issue 29: concepts as packages).
This file only re-exports its names, so that ``bondem.cell_control`` keeps working
(``bondem.StrainRate`` and ``bondem.Stress`` are the same classes).
"""

from .periodic_cell.control import *  # noqa: F403
from .periodic_cell.control import QUASI_STATIC, CellControl, StrainRate, Stress, inertial_number  # noqa: F401
