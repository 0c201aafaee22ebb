"""Moved to ``bondem.periodic_cell.view``; kept for old import paths.

The module now lives in ``bondem.periodic_cell.view`` (issue 29: concepts as packages). This
file only re-exports its names, so that ``bondem.periodic`` keeps working (``simulation``
imports ``PeriodicMixin`` from it).
"""

from .periodic_cell.view import *  # noqa: F403
from .periodic_cell.view import PeriodicMixin  # noqa: F401
