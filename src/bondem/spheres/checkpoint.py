"""Checkpoints of 3D simulations: bondem's checkpoint format (``bondem.io.checkpoint``: one
uncompressed ``.npz`` archive of the state arrays and a JSON manifest, no pickle, nothing
imported on load), written by the same encoder and read by the same decoder, with the
manifest entry ``"dimension": 3``. A resumed run continues bitwise as if never stopped:
the state saved is the simulation's ``__getstate__`` (particles in id order, the Verlet
list with its contact history in the list's order, the wall history, the energy
accumulators, walls, time and step, and the fingerprint that lets the next run reuse the
list), all arrays stored with their exact bits.

The classes a 3D checkpoint may hold are registered under stable names:
``spheres.Simulation`` (registered by ``spheres.simulation``), ``spheres.Spheres``,
``spheres.PlaneWall``, ``spheres.DrivenSphere``, ``spheres.DrivenBox`` (with the shared
``Material`` and contact models). A wall velocity function is stored as
``module:qualname`` and found on load in ``functions=`` or among the modules already
imported, never imported.
"""

from __future__ import annotations

import json
import os
import struct
import zipfile
import zlib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._version import __version__
from ..io.atomic import atomic_file
from ..io.checkpoint import FORMAT, VERSION, _check_header, register
from ..io.checkpoint.classes import CLASSES
from ..io.checkpoint.decode import Decoder
from ..io.checkpoint.encode import Encoder
from ..io.checkpoint.names import MANIFEST, check_functions
from ..validation import BondemInputError
from .state import Spheres
from .walls import DrivenBox, DrivenSphere, PlaneWall

DIMENSION = 3


def _simulation_class() -> type:
    """``bondem.spheres.Simulation`` (it registers itself: this module does not import it)."""
    return CLASSES["spheres.Simulation"]

if TYPE_CHECKING:
    from .simulation import Simulation

for _name, _cls in (("spheres.Spheres", Spheres),
                    ("spheres.PlaneWall", PlaneWall), ("spheres.DrivenSphere", DrivenSphere),
                    ("spheres.DrivenBox", DrivenBox)):
    register(_name, _cls)


def save(path: str | os.PathLike, sim: Simulation, extra: dict | None = None) -> Path:
    """Write ``sim`` (and the caller's ``extra`` dict) to ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The checkpoint file (written at exactly this path; ``.npz`` by convention).
    sim : Simulation
        The 3D simulation.
    extra : dict, optional
        JSON-like values and NumPy arrays returned by ``load``.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    if not isinstance(sim, _simulation_class()):
        raise BondemInputError(f"sim={sim!r}: expected a bondem.spheres.Simulation")
    if extra is not None and not isinstance(extra, dict):
        raise BondemInputError(f"extra={extra!r}: expected a dict or None")
    path = Path(path)
    enc = Encoder()
    doc = {"format": FORMAT, "version": VERSION, "dimension": DIMENSION,
           "bondem": __version__, "numpy": np.__version__,
           "simulation": enc.encode(sim, ("sim",)),
           "extra": enc.encode({} if extra is None else extra, ("extra",))}
    text = json.dumps(doc, allow_nan=False, ensure_ascii=False, separators=(",", ":"))
    arrays = {MANIFEST: np.frombuffer(text.encode("utf-8"), np.uint8), **enc.arrays}
    with atomic_file(path) as f:
        np.savez(f, **arrays)
    return path


def _refuse_constant(name):
    raise ValueError(f"non-standard JSON constant {name}")


def load(path: str | os.PathLike, *, functions: Mapping[str, Callable] | None = None
         ) -> tuple[Simulation, dict]:
    """Read a 3D checkpoint written by ``save``.

    Parameters
    ----------
    path : str or os.PathLike
        The checkpoint file.
    functions : mapping of str to callable, optional
        Wall velocity functions by ``"module:qualname"`` or bare ``"qualname"``.

    Returns
    -------
    sim : Simulation
    extra : dict
    """
    fns = check_functions(functions)
    path = Path(path)
    with open(path, "rb") as f:
        head = f.read(4)
    if head[:2] != b"PK":
        raise BondemInputError(f"{path}: not a bondem checkpoint (.npz): not a zip archive")
    try:
        with np.load(path, allow_pickle=False) as npz:
            if not isinstance(npz, np.lib.npyio.NpzFile) or MANIFEST not in npz.files:
                raise BondemInputError(f"{path}: not a bondem checkpoint: no {MANIFEST!r}")
            raw = npz[MANIFEST]
            if raw.dtype != np.uint8 or raw.ndim != 1:
                raise BondemInputError(f"{path}: not a bondem checkpoint: {MANIFEST!r} is "
                                       f"{raw.dtype} {raw.shape}")
            doc = json.loads(raw.tobytes().decode("utf-8"), parse_constant=_refuse_constant)
            _check_header(path, doc)
            if doc.get("dimension") != DIMENSION:
                raise BondemInputError(f"{path}: a 2D checkpoint (no 'dimension': 3): read "
                                       "it with bondem.Simulation.load_checkpoint")
            dec = Decoder(npz, fns)
            sim = dec.decode(doc["simulation"], ("sim",))
            extra = dec.decode(doc["extra"], ("extra",))
    except BondemInputError as e:
        if str(e).startswith(str(path)):
            raise
        raise BondemInputError(f"{path}: invalid bondem checkpoint: {e}") from None
    except (zipfile.BadZipFile, zlib.error, struct.error, EOFError, OSError, ValueError,
            KeyError, NotImplementedError) as e:
        raise BondemInputError(f"{path}: corrupt or truncated bondem checkpoint "
                               f"({type(e).__name__}: {e})") from None
    if not isinstance(sim, _simulation_class()) or not isinstance(extra, dict):
        raise BondemInputError(f"{path}: invalid 3D checkpoint: the manifest does not hold "
                               "a bondem.spheres.Simulation and an extra dict")
    fresh = _simulation_class()(contact=sim.contact).__getstate__()
    missing = sorted(set(fresh) - set(sim.__dict__))
    if missing:
        raise BondemInputError(f"{path}: the checkpoint lacks the simulation state "
                               f"{missing} of this bondem {__version__}")
    return sim, extra


__all__ = ["DIMENSION", "load", "save"]
