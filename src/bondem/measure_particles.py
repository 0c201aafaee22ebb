"""Moved to ``bondem.measure.particles``; kept for old import paths.

The module now lives in ``bondem.measure.particles`` (issue 29: concepts as packages). This
file only re-exports its names, so that ``bondem.measure_particles`` keeps working.
"""

from .measure.particles import *  # noqa: F403
from .measure.particles import interactions, particle_stress  # noqa: F401
