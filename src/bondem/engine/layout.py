"""The layouts the step kernels share with ``Simulation``: the DOF flags, the block size of
the integration passes, the energy terms, the status words of the neighbour list, the return
codes of ``run_steps`` and the columns of the per-block partials ``eblock``."""

from __future__ import annotations

FIX_X = 1  # velocity component x held at its prescribed value
FIX_Y = 2
FIX_ROT = 4
BLOCK = 1024  # particles per block of the integration passes

# accumulated energy terms (index in the ``energy`` array) [J]
E_DAMP = 0  # dissipated by contact dashpots
E_SLIP = 1  # dissipated by Coulomb slip
E_ROLL = 2  # dissipated by rolling friction
E_LOCAL = 3  # dissipated by local (Cundall) damping
W_GRAV = 4  # work of gravity
W_EXT = 5  # work of external forces, moving walls and prescribed velocities
E_HYST = 6  # dissipated by plastic hysteresis of contacts (Luding)
W_CELL = 7  # work of the periodic cell's boundary (bondem.cell)
NENERGY = 8

# integer status words in ``nbr_info``
I_NPAIR = 0
I_NSTRIP = 1
I_NBUILD = 2
I_NEEDED = 3  # > 0: the pair list overflowed and needs this capacity
I_NX = 4
I_NY = 5
NINFO = 6

# return codes of run_steps
DONE = 0
OVERFLOW = 1
LOG_FULL = 2  # the break log needs flushing
BLOWUP = 3  # a displacement is NaN or absurd: stop before the cell grid sees it

# columns of the per-block partials ``eblock`` beyond the seven energy terms of a step: what
# the first half of the next step has already accumulated, and its largest squared
# displacement since the last rebuild
EB_NEXT_LOCAL = 7
EB_NEXT_EXT = 8
EB_DMAX = 9
EB_CELL = 10  # periodic cell: kinetic energy changed by the SLLOD factors of this step
EB_NEXT_CELL = 11  # ... and by the next step's first half
NEBLOCK = 12
