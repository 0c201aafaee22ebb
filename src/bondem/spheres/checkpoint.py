"""Checkpoints of 3D simulations: bondem's checkpoint format, written and read by the shared
``bondem.io.checkpoint.save`` / ``load`` (one uncompressed ``.npz`` archive of the state
arrays and a JSON manifest, no pickle, nothing imported on load), with the manifest entry
``"dimension": 3``. A resumed run continues bitwise as if never stopped: the state saved is
the simulation's ``__getstate__`` (particles in id order, the Verlet list with its contact
history in the list's order, the walls' list with its history, the energy accumulators,
walls, time and step, and the fingerprint that lets the next run reuse the list), all
arrays stored with their exact bits. A checkpoint written before the walls' list (a dense
sphere × wall history) loads as a list of every wall for every sphere
(``Simulation.__setstate__``).

The classes a 3D checkpoint may hold are registered under stable names:
``spheres.Simulation`` (registered by ``spheres.simulation``, with its ``ENTRIES`` and
``loaded`` below as the class's checkpoint hooks), ``spheres.Spheres``,
``spheres.PlaneWall``, ``spheres.DrivenSphere``, ``spheres.DrivenBox`` (with the shared
``Material`` and contact models). A wall velocity function is stored as
``module:qualname`` and found on load in ``functions=`` or among the modules already
imported, never imported.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from .._version import __version__
from ..io.checkpoint import register
from ..validation import BondemInputError
from .bonds.store import Bonds
from .state import Spheres
from .walls import DrivenBox, DrivenSphere, PlaneWall

if TYPE_CHECKING:
    from .simulation import Simulation

DIMENSION = 3
ENTRIES = {"dimension": DIMENSION}  # the manifest's entries that mark a 3D checkpoint

for _name, _cls in (("spheres.Spheres", Spheres), ("spheres.Bonds", Bonds),
                    ("spheres.PlaneWall", PlaneWall), ("spheres.DrivenSphere", DrivenSphere),
                    ("spheres.DrivenBox", DrivenBox)):
    register(_name, _cls)


def loaded(path: Path, sim: Simulation, doc: dict) -> None:
    """The checks of a loaded 3D checkpoint (``bondem.io.checkpoint.load`` calls them
    through ``Simulation._checkpoint_loaded``).

    Parameters
    ----------
    path : path (pathlib.Path)
        The checkpoint file (for the messages).
    sim : Simulation
        The simulation read.
    doc : dict
        The checkpoint's manifest.

    Raises
    ------
    BondemInputError
        A manifest without ``"dimension": 3``, or a state lacking attributes of this
        bondem's 3D simulation (a checkpoint of another version).
    """
    if doc.get("dimension") != DIMENSION:
        raise BondemInputError(f"{path}: invalid 3D checkpoint: no 'dimension': 3 in the "
                               "manifest")
    fresh = type(sim)(contact=sim.contact).__getstate__()
    missing = sorted(set(fresh) - set(sim.__dict__))
    if missing:
        raise BondemInputError(f"{path}: the checkpoint lacks the simulation state "
                               f"{missing} of this bondem {__version__}")


__all__ = ["DIMENSION", "ENTRIES", "loaded"]
