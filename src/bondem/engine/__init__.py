"""The compiled time step: velocity Verlet with rotation, neighbour rebuilds, contact forces.

Everything between two Python callbacks runs in ``run_steps``. Threads: the pair loop runs
owners in x-strips of cell tiles (``neighbors.make_strips``); even strips first, then odd
strips. A pair's partner lies in its owner's tile or the next one, so two strips of the same
parity never touch the same particle: forces are added in place without buffers or atomics,
and every particle receives its contributions in an order fixed by the strips, which do not
depend on the number of threads. Energies and wall forces are summed per strip / per block
and reduced in a fixed order, so trajectories are bitwise identical for any thread count.

One concept per module:

* ``layout``: the array layouts and codes shared with ``Simulation`` (energy terms, status
  words, return codes, block size, DOF flags);
* ``rebuild``: the sort into cell order and the neighbour-list rebuild;
* ``pairs``: the pair contact forces (strips);
* ``walls``: the wall contacts and their culling by chunks;
* ``particles``: the particle update (kicks, drift, local damping, loads, prescribed DOFs);
* ``step``: ``second_half``, ``run_steps``, ``probe_forces``: the kernels of one contact law
  (and of the periodic cell, ``bondem.cell``: ``PERIODIC_KERNELS``).

numba's disk cache of these kernels is keyed on the files they compile in
(``bondem.kernel_cache``, outside the package so that ``bonds`` can use it too).

``KERNELS[law]`` holds the compiled set of each contact law (``pair_forces``,
``second_half``, ``run_steps``, ``probe_forces``).
"""

from __future__ import annotations

from ..contact.normal import HERTZ, LINEAR, LUDING
from .layout import (
    BLOCK,
    BLOWUP,
    DONE,
    E_DAMP,
    E_HYST,
    E_LOCAL,
    E_ROLL,
    E_SLIP,
    EB_DMAX,
    EB_NEXT_EXT,
    EB_NEXT_LOCAL,
    FIX_ROT,
    FIX_X,
    FIX_Y,
    I_NBUILD,
    I_NEEDED,
    I_NPAIR,
    I_NSTRIP,
    I_NX,
    I_NY,
    LOG_FULL,
    NEBLOCK,
    NENERGY,
    NINFO,
    OVERFLOW,
    W_CELL,
    W_EXT,
    W_GRAV,
)
from .particles import first_half, is_plain
from .rebuild import rebuild
from .step import kernels
from .walls import (
    MAX_CULL_WALLS,
    WC_NCONTACT,
    WC_REACH,
    WC_XMAX,
    WC_XMIN,
    WC_YMAX,
    WC_YMIN,
    WCHUNK,
    chunk_bounds,
    chunk_shape,
    wall_touch,
)

# one set of kernels per contact law, compiled on first use
KERNELS = {law: kernels(law) for law in (LINEAR, HERTZ, LUDING)}
PERIODIC_KERNELS = {law: kernels(law, True) for law in (LINEAR, HERTZ, LUDING)}
# their one-thread twins, without parallel regions (``kernels``; ``parallel.serial_kernels``)
SERIAL_KERNELS = {law: kernels(law, False, True) for law in (LINEAR, HERTZ, LUDING)}
PERIODIC_SERIAL_KERNELS = {law: kernels(law, True, True) for law in (LINEAR, HERTZ, LUDING)}

__all__ = ["BLOCK", "BLOWUP", "DONE", "EB_DMAX", "EB_NEXT_EXT", "EB_NEXT_LOCAL", "E_DAMP",
           "E_HYST", "E_LOCAL", "E_ROLL", "E_SLIP", "FIX_ROT", "FIX_X", "FIX_Y", "I_NBUILD",
           "I_NEEDED", "I_NPAIR", "I_NSTRIP", "I_NX", "I_NY", "KERNELS", "LOG_FULL",
           "MAX_CULL_WALLS", "NEBLOCK", "NENERGY", "NINFO", "OVERFLOW", "PERIODIC_KERNELS",
           "PERIODIC_SERIAL_KERNELS", "SERIAL_KERNELS",
           "WCHUNK", "WC_NCONTACT", "WC_REACH", "WC_XMAX", "WC_XMIN", "WC_YMAX", "WC_YMIN",
           "W_CELL", "W_EXT", "W_GRAV",
           "chunk_bounds", "chunk_shape", "first_half", "is_plain", "kernels", "rebuild",
           "wall_touch"]
