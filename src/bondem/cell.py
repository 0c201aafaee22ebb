"""Moved to ``bondem.periodic_cell.cell``; kept for old import paths.

The module now lives in ``bondem.periodic_cell.cell`` (issue 29: concepts as packages). This
file only re-exports its names, so that ``bondem.cell`` keeps working (the kernels of
``engine`` and ``bonds.kernel`` and ``run_context`` import from it).
"""

from .periodic_cell.cell import *  # noqa: F403
from .periodic_cell.cell import (  # noqa: F401
    CV_A,
    CV_AFFINE,
    CV_E,
    CV_G,
    CV_H,
    CV_L,
    CV_S,
    CV_VIRB,
    CV_VIRC,
    CV_VIRP,
    NO_SHIFT,
    advance_cell,
    cell_images,
    expm2,
    half_skin2,
    image_code,
    remap_and_wrap,
    widths,
)
