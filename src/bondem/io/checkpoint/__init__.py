"""Checkpoints: a run resumed from a checkpoint continues bitwise as if never stopped.

``save(path, sim, extra=None)`` writes one file, atomically; ``load(path)`` returns
``(sim, extra)``. ``extra`` is a dict that a caller (a scenario runner) stores beside the
simulation and gets back bitwise: NumPy arrays, numbers, strings, None, lists, tuples and
(nested) dicts.

File format (format name ``bondem-checkpoint``, version 5; versions 1 to 4 are read too)
-----------------------------------------------------------------------------------------
An uncompressed NumPy ``.npz`` archive (a zip of ``.npy`` files), written exactly at the path
given (no suffix is added; ``.npz`` is the convention). Its entries are

* ``manifest``: a uint8 array, the UTF-8 text of a JSON document;
* every state array, under a readable key such as ``sim/particles/x`` or
  ``sim/walls/3/point`` or ``extra/<key>``; dtype, shape and bytes are the
  simulation's own (``np.save``), so floats are exact.

The manifest is ``{"format": "bondem-checkpoint", "version": 6, "bondem": "<version>",
"numpy": "<version>", "simulation": <value>, "extra": <value>}`` where a value is encoded as

* JSON ``null``, ``true``/``false``, an integer, a string, or a finite float (written with
  Python's ``repr``, which reads back to the same double);
* a JSON array for a Python list; a JSON object for a dict with string keys (none ``$type``);
* a tagged object ``{"$type": ...}`` for everything else:

  ==========  ===============================================================================
  ``$type``   meaning
  ==========  ===============================================================================
  ndarray     ``{"key", "dtype", "shape"}``: the array stored under ``key`` (one entry per
              array object: two references to one array read back as one array)
  scalar      ``{"key"}``: a NumPy scalar, stored as a 0-d array (its exact dtype and bits)
  float       ``{"value": "inf" | "-inf" | "nan", "bits"}``: a non-finite float, ``bits``
              the 16 hex digits of its IEEE 754 double (little-endian bytes)
  tuple       ``{"items": [...]}``
  dict        ``{"items": [[key, value], ...]}``: keys that are not all strings
  bytes       ``{"hex"}``
  object      ``{"class", "ref", "state"}``: an instance of a registered class (below),
              ``state`` its attributes; ``ref`` numbers it for later references
  ref         ``{"ref"}``: the same object as an earlier ``object`` (shared references,
              e.g. a wall's material and the same entry of ``materials``, stay shared)
  function    ``{"ref": "module:qualname"}``: a wall's velocity function (never imported)
  ==========  ===============================================================================

Registered classes (stable names independent of the module layout): ``Simulation``,
``Particles``, ``Bonds``, ``Material``, ``walls.Line``, ``contact.Linear`` / ``Hertz`` /
``Luding``, and the bond model classes ``bonds.BondModel``, ``bonds.LinearElastic``,
``bonds.Damage``, ``bonds.Plasticity``, ``bonds.TensionOnly`` / ``Thresholds`` /
``Elliptic`` / ``Paraboloid`` / ``Unbreakable`` (``Simulation`` registers itself, in
``bondem.simulation``: this package does not import it). ``register(name, cls)`` adds one. Nothing
else is ever instantiated: the reader uses no pickle and no eval; the only code a checkpoint
can name is a wall velocity function (a module-level function, saved as ``module:qualname``).
Loading never imports a module a file names: the function is found in ``load``'s
``functions={"module:qualname": f}`` mapping, or in a module already in ``sys.modules``
(import it before loading; ``bondem resume --import MODULE``); any other name is a
``BondemInputError`` naming it. The function found is called by the next run.

The simulation state is the object's ``__getstate__`` (its ``__dict__`` less scratch arrays):
particles in id order, the Verlet list (``_start``, ``_partner``) with the contact history
``_hist`` (tangential force, rolling moment, Luding's δmax), the wall history, bonds
(``Bonds.__getstate__``: ``int``, ``record`` — ref then par — and ``st``, the state
column-wise, of ``bonds/layout.py``; versions 1 to 4: ``int``, ``ref``, ``par`` and a
row-wise ``state``), the break log, the
energy accumulators, walls, time and step, and the fingerprint that decides whether the next
run may reuse the list. The contact-coefficient cache key (an ``id()``) is stored as
``["contact", n_materials]`` and re-bound to the loaded contact model.

The code, by part: ``classes`` (what may be stored, and as which state), ``encode`` /
``decode`` (values to and from the manifest and its arrays), ``names`` (locations, array
keys, function references), ``run_state`` (what a Simulation needs beyond its generic state:
the cache key, the break log, older versions' history and bond state columns, the checks
before a resume).

Reading a checkpoint with plain NumPy::

    import json, numpy as np
    with np.load("ck.npz") as z:                       # allow_pickle stays False
        manifest = json.loads(z["manifest"].tobytes())
        x = z["sim/particles/x"]                       # particle centres, id order
        print(manifest["version"], manifest["simulation"]["state"]["time"])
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

from ..._version import __version__
from ...validation import BondemInputError
from ..atomic import atomic_file
from .classes import check_kind, register, simulation_classes
from .decode import Decoder
from .encode import Encoder
from .names import MANIFEST, check_functions
from .run_state import finish

if TYPE_CHECKING:
    from ...simulation import Simulation

FORMAT = "bondem-checkpoint"
# 5: the bonds as their record (``Bonds.__getstate__``: ``int``, ``record`` = ref and par in
# one table, ``st`` = the state column-wise; bonds/layout.py); 1 to 4 had ``int``, ``ref``,
# ``par`` and a row-wise ``state``, read into it (``Bonds.__setstate__``).
# 4: the bond state has the last step's dashpot loads (bonds/layout.py S_FDN..S_FDM);
# 3 had not (read with them 0). 3: contact history columns (tangential force, bond flag /
# reference overlap, last dashpot force, rolling moment, Luding's δmax), the rolling moment
# only with rolling resistance; 2 had no dashpot column (read with it 0); 1 had (tangential
# force, rolling moment, bond flag, δmax), read by moving its columns
VERSION = 6  # 6: the 2D bonds' integer table int32 (int64 before; read and cast)
READABLE = (1, 2, 3, 4, 5, 6)


def save(path: str | os.PathLike, sim: Simulation, extra: dict | None = None) -> Path:
    """Write ``sim`` (and ``extra``) to the checkpoint ``path``, atomically: the file is
    written to a temporary file in the same folder, fsynced and renamed, so an interrupted
    save leaves the previous checkpoint intact. The file is written at exactly ``path`` (no
    ``.npz`` is appended). Returns the path. See the module docstring for the format.

    Parameters
    ----------
    path : str or os.PathLike
        The checkpoint file to write (replaced atomically if it exists).
    sim : Simulation
        The simulation to save.
    extra : dict, optional
        The caller's own data (JSON-like values and NumPy arrays), returned by ``load``.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    if not isinstance(sim, simulation_classes()):
        raise BondemInputError(f"sim={sim!r}: expected a bondem.Simulation")
    if extra is not None and not isinstance(extra, dict):
        raise BondemInputError(f"extra={extra!r}: expected a dict or None")
    path = Path(path)
    entries = getattr(type(sim), "CHECKPOINT_ENTRIES", None)  # another class's: its own
    if entries is None:
        sim._flush_breaks()  # the break log rows still in the kernel's buffer
    enc = Encoder()
    doc = {"format": FORMAT, "version": VERSION, **(entries or {}), "bondem": __version__,
           "numpy": np.__version__,
           "simulation": enc.encode(sim, ("sim",)),
           "extra": enc.encode({} if extra is None else extra, ("extra",))}
    text = json.dumps(doc, allow_nan=False, ensure_ascii=False, separators=(",", ":"))
    arrays = {MANIFEST: np.frombuffer(text.encode("utf-8"), np.uint8), **enc.arrays}
    with atomic_file(path) as f:
        np.savez(f, **arrays)  # a file object: numpy adds no suffix
    return path


def _refuse_constant(name):
    raise ValueError(f"non-standard JSON constant {name}")


def load(path: str | os.PathLike, *, functions: Mapping[str, Callable] | None = None,
         kind: type | None = None) -> tuple[Simulation, dict]:
    """Read a checkpoint written by ``save``.

    Loading imports nothing: a wall velocity function, stored as ``"module:qualname"``, is
    taken from ``functions`` or from a module already imported (in ``sys.modules``).

    Parameters
    ----------
    path : str or os.PathLike
        The checkpoint file.
    functions : mapping of str to callable, optional
        Velocity functions by ``"module:qualname"`` (as the checkpoint names them) or by
        bare ``"qualname"`` (for any module), looked up before ``sys.modules``; e.g.
        ``{"mymod:ramp": ramp}``.
    kind : Simulation class, optional
        The simulation class expected (``bondem.Simulation``, ``bondem.spheres.Simulation``);
        default any: a checkpoint of another one is refused.

    Returns
    -------
    sim : Simulation
    extra : dict
        The caller's ``extra`` (``{}`` if none was saved).

    Raises
    ------
    BondemInputError
        A file that is not a bondem checkpoint, is corrupt or truncated, has an unknown
        format version, or names a velocity function that is neither in ``functions`` nor
        in an imported module (the message names it and how to make it resolvable).
    """
    fns = check_functions(functions)
    path = Path(path)
    with open(path, "rb") as f:
        head = f.read(4)
    if head[:2] != b"PK":
        what = ("a pickle (the checkpoints of bondem before format 1 were pickles, which "
                "bondem no longer reads)" if head[:1] == b"\x80" else
                "a .npy array" if head == b"\x93NUM" else "not a zip archive")
        raise BondemInputError(f"{path}: not a bondem checkpoint (.npz): {what}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            if not isinstance(npz, np.lib.npyio.NpzFile) or MANIFEST not in npz.files:
                raise BondemInputError(f"{path}: not a bondem checkpoint: an .npz archive "
                                       f"without a {MANIFEST!r} entry")
            raw = npz[MANIFEST]
            if raw.dtype != np.uint8 or raw.ndim != 1:
                raise BondemInputError(f"{path}: not a bondem checkpoint: {MANIFEST!r} is "
                                       f"{raw.dtype} {raw.shape}, not UTF-8 bytes")
            doc = json.loads(raw.tobytes().decode("utf-8"), parse_constant=_refuse_constant)
            _check_header(path, doc)
            check_kind(path, doc, kind)
            dec = Decoder(npz, fns)
            sim = dec.decode(doc["simulation"], ("sim",))
            extra = dec.decode(doc["extra"], ("extra",))
    except BondemInputError as e:
        if str(e).startswith(str(path)):
            raise
        raise BondemInputError(f"{path}: invalid bondem checkpoint: {e}") from None
    except (zipfile.BadZipFile, zlib.error, struct.error, EOFError, OSError, ValueError,
            KeyError, NotImplementedError) as e:  # UnicodeDecodeError, JSON errors: ValueError
        raise BondemInputError(f"{path}: corrupt or truncated bondem checkpoint "
                               f"({type(e).__name__}: {e})") from None
    if not isinstance(sim, simulation_classes()) or not isinstance(extra, dict):
        raise BondemInputError(f"{path}: invalid bondem checkpoint: the manifest does not "
                               "hold a Simulation and an extra dict")
    if hasattr(type(sim), "CHECKPOINT_ENTRIES"):
        sim._checkpoint_loaded(path, doc)  # another simulation class's own checks
    else:
        finish(path, sim, doc)
    return sim, extra


def _check_header(path: Path, doc) -> None:
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise BondemInputError(f"{path}: not a bondem checkpoint (format {got!r}, expected "
                               f"{FORMAT!r})")
    version = doc.get("version")
    if type(version) is not int or version not in READABLE:
        newer = type(version) is int and version > VERSION
        raise BondemInputError(
            f"{path}: checkpoint format version {version!r} "
            f"(written by bondem {doc.get('bondem')!r}) is not supported: this bondem reads "
            f"versions {READABLE}" + ("; upgrade bondem to read it" if newer else ""))
    for k in ("simulation", "extra"):
        if k not in doc:
            raise BondemInputError(f"{path}: invalid bondem checkpoint: no {k!r} entry")


__all__ = ["FORMAT", "VERSION", "load", "register", "save"]
