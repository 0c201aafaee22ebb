"""Moved to ``bondem.periodic_cell.neighbors``; kept for old import paths.

The module now lives in ``bondem.periodic_cell.neighbors`` (issue 29: concepts as packages).
This file only re-exports its names, so that ``bondem.neighbors_periodic`` keeps working
(``engine.rebuild`` imports from it).
"""

from .periodic_cell.neighbors import *  # noqa: F403
from .periodic_cell.neighbors import build_pairs_periodic, periodic_order, periodic_pairs_within  # noqa: F401
