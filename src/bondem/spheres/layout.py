"""The layouts the sphere kernels share with the ``Simulation``: energy terms, status words,
return codes, block size, wall shape codes and columns."""

from __future__ import annotations

from ..engine.layout import (  # noqa: F401 - re-exported: the 2D books and codes
    BLOWUP,
    DONE,
    E_DAMP,
    E_HYST,
    E_LOCAL,
    E_ROLL,
    E_SLIP,
    I_NBUILD,
    I_NEEDED,
    I_NPAIR,
    NINFO,
    OVERFLOW,
    W_EXT,
    W_GRAV,
)
from .state import FIX_RX, FIX_RY, FIX_RZ, FIX_X, FIX_Y, FIX_Z  # noqa: F401 - re-exported

BLOCK = 64  # particles (owners) per block of the parallel passes: fixed, not per thread

# accumulated energy terms [J] (index in ``Simulation._energy``): the 2D books
# (``engine.layout``: E_DAMP, E_SLIP, E_ROLL, E_LOCAL, W_GRAV, W_EXT, E_HYST; W_CELL unused
# in 3D), then twisting friction and the walls' work
E_TWIST = 8  # dissipated by twisting friction
W_WALL = 9  # work of the walls and driven bodies
NENERGY = 10

# per-block partials ``eblock`` [J]: the five contact terms first (dashpot, slip, rolling,
# twisting, hysteresis: CONTACT_TERMS), then the particle terms
CONTACT_TERMS = (E_DAMP, E_SLIP, E_ROLL, E_TWIST, E_HYST)  # energy index of eblock[:, c]
EB_LOCAL = 5
EB_GRAV = 6
EB_EXT = 7
EB_DMAX = 8  # largest squared displacement since the last rebuild [m²]
EB_STEP = 9  # largest squared displacement of this step [m²] (``forces``: skipping)
EB_WALL = 10  # the walls' five contact terms (as CONTACT_TERMS), apart from the pairs' so that
# the serial and the parallel passes add them in the same order (``spheres.serial``)
NEBLOCK = 15

# integer status words ``info`` (I_NPAIR, I_NBUILD, I_NEEDED) and the return codes of
# run_steps (DONE, OVERFLOW, BLOWUP): those of 2D (``engine.layout``); then the walls' list
# (``spheres.wall_list``) in the two words 3D does not use (2D's cell counts I_NX, I_NY)
I_WNEEDED = 4  # > 0: the walls' list overflowed and needs this capacity
I_NWALL = 5  # entries of the walls' list
OVERFLOW_WALLS = 4  # run_steps: the walls' list overflowed in a step without a pair rebuild

# modes of run_steps
STEPS = 0
MID_STEP = 1  # the first step drifted already (the retry after an overflow)
MID_STEP_WALLS = 3  # the same, after an overflow of the walls' list alone: no pair rebuild
PROBE = 2  # forces of the current state, nothing advanced

# wall shapes (column G_KIND of a wall's geometry row)
PLANE = 0  # G_A: outward unit normal (toward the particles)
SPHERE = 1  # G_R: radius
BOX = 2  # G_A: half extents (axis-aligned)
G_KIND = 0
G_A = 1  # 3 columns
G_R = 4
NGEO = 5
