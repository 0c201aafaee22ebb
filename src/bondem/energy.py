"""Moved to ``bondem.measure.energy``; kept for old import paths.

The module now lives in ``bondem.measure.energy`` (issue 29: concepts as packages). This
file only re-exports its names, so that ``bondem.energy`` keeps working (``simulation``
imports from it).
"""

from .measure.energy import *  # noqa: F403
from .measure.energy import contact_table, energy_terms  # noqa: F401
