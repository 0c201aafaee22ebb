"""What a checkpoint does for a ``Simulation`` beyond its generic state: the coefficient
cache key re-bound to the loaded contact model, the break log packed into one array, the
contact history columns of versions 1 and 2 moved, the bond state of versions 1 to 3
widened, and the checks that the run can resume here."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..._version import __version__
from ...validation import BondemInputError

if TYPE_CHECKING:
    from ...simulation import Simulation


def sim_to_file(sim: Simulation, state: dict) -> dict:
    """The state of ``sim`` as written: the coefficient cache key (an ``id()``) as
    ``["contact", n_materials]``, the flushed break log rows as one array."""
    key = state.get("_coef_key")
    state["_coef_key"] = (["contact", key[1]]
                          if key is not None and key == (id(sim.contact), len(sim.materials))
                          else None)
    rows = state.get("_break_rows")
    if isinstance(rows, list) and len(rows) > 1:  # one array, not one per flushed chunk
        state["_break_rows"] = [np.vstack(rows)]
    return state


def sim_from_file(sim: Simulation) -> None:
    """The coefficient cache key re-bound to the loaded contact model."""
    key = sim.__dict__.get("_coef_key")
    if key is not None:
        if (not isinstance(key, list) or len(key) != 2 or key[0] != "contact"
                or not isinstance(key[1], int)):
            raise BondemInputError(f"_coef_key={key!r}: expected ['contact', n] or null")
        key = (id(sim.contact), key[1])
    sim._coef_key = key


TO_FILE = {"Simulation": sim_to_file}  # by registered class name: the state as written


def history_columns_from_version_1(sim: Simulation) -> None:
    """Version 1 kept (tangential force, rolling moment, bond flag[, δmax]) per contact;
    version 2 keeps (tangential force, bond flag, rolling moment[, δmax])."""
    for name in ("_hist", "_wall_hist", "_hist_flip"):
        a = getattr(sim, name, None)
        if isinstance(a, np.ndarray) and a.shape[-1] >= 3:
            cols = [0, 2, 1, *range(3, a.shape[-1])]
            setattr(sim, name, np.ascontiguousarray(a[..., cols]))


def history_columns_from_version_2(sim: Simulation) -> None:
    """Version 2 kept (tangential force, bond flag[, rolling moment[, δmax]]) per contact;
    version 3 adds the last dashpot force H_FD as the third column, 0 here (the first step
    after the resume books its dashpot with the end-of-step force alone; the trajectory
    does not depend on it)."""
    for name in ("_hist", "_wall_hist", "_hist_flip"):
        a = getattr(sim, name, None)
        if isinstance(a, np.ndarray) and a.shape[-1] >= 2:
            fill = 1.0 if name == "_hist_flip" else 0.0  # f_d is the same seen from j
            b = np.insert(a, 2, fill, axis=a.ndim - 1)
            setattr(sim, name, np.ascontiguousarray(b))
    if isinstance(getattr(sim, "_nhist", None), int):
        sim._nhist += 1


# the rebuild's second list, which checkpoints written before 2026-12-25 saved: the
# rebuild now writes the new list over the old one (``engine.rebuild``); no step read them
OLD_BUFFERS = ("_start2", "_partner2", "_hist2", "_pshift2")


def drop_old_buffers(sim: Simulation) -> None:
    """The second list of an older checkpoint dropped (``OLD_BUFFERS``)."""
    for name in OLD_BUFFERS:
        sim.__dict__.pop(name, None)


def upgrade_state(sim: Simulation) -> None:
    """Attributes a checkpoint written before the periodic cell lacks: no cell, no image
    codes, no controller, the cell's energy term 0."""
    from ... import engine

    if "_cellv" not in sim.__dict__:
        sim._cellv = np.zeros(0)
        sim._cell_control = None
        cap = sim._partner.shape[0]
        sim._pshift = np.zeros(cap, np.int8)
    e = sim._energy
    if e.shape[0] < engine.NENERGY:
        sim._energy = np.concatenate([e, np.zeros(engine.NENERGY - e.shape[0])])


def finish(path: Path, sim: Simulation, doc: dict) -> None:
    """Re-bind the coefficient cache; check no attribute of this bondem's Simulation is
    missing (a checkpoint of another bondem version); fit the thread count to this machine
    (trajectories do not depend on it)."""
    import numba

    sim_from_file(sim)
    drop_old_buffers(sim)
    if doc.get("version") in (1, 2):
        # a state saved as the last run left it stays so (its fingerprint is renewed in the
        # new layout): the next run reuses its neighbour list and continues bitwise
        left = sim._fingerprint is not None and sim._fingerprint == sim._fingerprint_now()
        if doc.get("version") == 1:
            history_columns_from_version_1(sim)
        history_columns_from_version_2(sim)
        if left:
            sim._fingerprint = sim._fingerprint_now()
    upgrade_state(sim)
    fresh = type(sim)(contact=sim.contact).__getstate__()
    missing = sorted(set(fresh) - set(sim.__dict__))
    if missing:
        raise BondemInputError(
            f"{path}: the checkpoint (bondem {doc.get('bondem')!r}) lacks the simulation "
            f"state {missing} of this bondem {__version__}: it cannot be resumed here")
    if sim.threads is not None and sim.threads > numba.config.NUMBA_NUM_THREADS:
        warnings.warn(f"{path}: saved with threads={sim.threads}; this machine has "
                      f"{numba.config.NUMBA_NUM_THREADS}: using all of them (the trajectory "
                      "does not depend on the thread count)", stacklevel=3)
        sim.threads = numba.config.NUMBA_NUM_THREADS

