"""Moved to ``bondem.generation.compaction``; kept for old import paths.

The module now lives in ``bondem.generation.compaction`` (issue 29: concepts as packages).
This file only re-exports its names, so that ``bondem.compaction`` keeps working.
"""

from .generation.compaction import *  # noqa: F403
from .generation.compaction import (  # noqa: F401
    FAST_GROWTH,
    INITIAL_FRACTION,
    STAGE_STEPS,
    CellCompaction,
    Packing,
    WallCompaction,
)
