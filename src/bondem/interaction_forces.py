"""Moved to ``bondem.measure.interaction_forces``; kept for old import paths.

The module now lives in ``bondem.measure.interaction_forces`` (issue 29: concepts as
packages). This file only re-exports its names, so that ``bondem.interaction_forces`` keeps
working.
"""

from .measure.interaction_forces import *  # noqa: F403
from .measure.interaction_forces import bond_loads, pair_force, pair_touch, wall_contact, wall_gap  # noqa: F401
