"""Checkpoints: a run resumed from a checkpoint continues bitwise as if never stopped.

``save(path, sim, extra=None)`` writes one file, atomically; ``load(path)`` returns
``(sim, extra)``. ``extra`` is a dict that a caller (a scenario runner) stores beside the
simulation and gets back bitwise: NumPy arrays, numbers, strings, None, lists, tuples and
(nested) dicts.

File format (format name ``bondem-checkpoint``, version 2; version 1 is read too)
-----------------------------------------------------------
An uncompressed NumPy ``.npz`` archive (a zip of ``.npy`` files), written exactly at the path
given (no suffix is added; ``.npz`` is the convention). Its entries are

* ``manifest``: a uint8 array, the UTF-8 text of a JSON document;
* every state array, under a readable key such as ``sim/particles/x`` or
  ``sim/walls/3/point`` or ``extra/<key>``; dtype, shape and bytes are the
  simulation's own (``np.save``), so floats are exact.

The manifest is ``{"format": "bondem-checkpoint", "version": 2, "bondem": "<version>",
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
  function    ``{"ref": "module:qualname"}``: a wall's velocity function, imported on load
  ==========  ===============================================================================

Registered classes (stable names independent of the module layout): ``Simulation``,
``Particles``, ``Bonds``, ``Material``, ``walls.Line``, ``contact.Linear`` / ``Hertz`` /
``Luding``, and the bond model classes ``bonds.BondModel``, ``bonds.LinearElastic``,
``bonds.Damage``, ``bonds.Plasticity``, ``bonds.TensionOnly`` / ``Thresholds`` /
``Elliptic`` / ``Paraboloid`` / ``Unbreakable``. ``register(name, cls)`` adds one. Nothing
else is ever instantiated: the reader uses no pickle and no eval; the only code a checkpoint
can name is a wall velocity function (a module-level function, re-imported by
``module:qualname`` and called by the next run: load checkpoints whose velocity functions you
trust).

The simulation state is the object's ``__getstate__`` (its ``__dict__`` less scratch arrays):
particles in id order, the Verlet list (``_start``, ``_partner``) with the contact history
``_hist`` (tangential force, rolling moment, Luding's δmax), the wall history, bonds
(``int``, ``ref``, ``par``, ``state`` tables of ``bonds/layout.py``), the break log, the
energy accumulators, walls, time and step, and the fingerprint that decides whether the next
run may reuse the list. The contact-coefficient cache key (an ``id()``) is stored as
``["contact", n_materials]`` and re-bound to the loaded contact model.

Reading a checkpoint with plain NumPy::

    import json, numpy as np
    with np.load("ck.npz") as z:                       # allow_pickle stays False
        manifest = json.loads(z["manifest"].tobytes())
        x = z["sim/particles/x"]                       # particle centres, id order
        print(manifest["version"], manifest["simulation"]["state"]["time"])
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import os
import struct
import sys
import types
import warnings
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ..bonds.criteria import Elliptic, Paraboloid, TensionOnly, Thresholds, Unbreakable
from ..bonds.model import BondModel, Damage, LinearElastic, Plasticity
from ..bonds.store import Bonds
from ..contact.model import Hertz, Linear, Luding
from ..materials import Material
from ..simulation import Simulation
from ..state import Particles
from ..validation import BondemInputError
from ..walls import Line
from .atomic import atomic_file

FORMAT = "bondem-checkpoint"
# 2: contact history columns (tangential force, bond flag / reference overlap, rolling moment,
# Luding's δmax), the rolling moment only with rolling resistance; 1 had (tangential force,
# rolling moment, bond flag, δmax), read by moving its columns
VERSION = 2
READABLE = (1, 2)
MANIFEST = "manifest"

_CLASSES: dict[str, type] = {}
_NAMES: dict[type, str] = {}


def register(name: str, cls: type) -> None:
    """Allow instances of ``cls`` in checkpoints under the stable ``name`` (a new contact
    model, a scenario object): saved as their ``__getstate__`` / ``__dict__`` (dataclass
    fields for dataclasses), rebuilt without calling ``__init__`` (dataclasses: with it)."""
    if not isinstance(name, str) or not name:
        raise BondemInputError(f"register: name={name!r}: expected a non-empty string")
    if not isinstance(cls, type):
        raise BondemInputError(f"register: cls={cls!r}: expected a class")
    if _CLASSES.get(name, cls) is not cls or _NAMES.get(cls, name) != name:
        raise BondemInputError(f"register: {name!r} or {cls.__qualname__} is already "
                               "registered under another name")
    _CLASSES[name] = cls
    _NAMES[cls] = name


for _name, _cls in (("Simulation", Simulation), ("Particles", Particles), ("Bonds", Bonds),
                    ("Material", Material), ("walls.Line", Line),
                    ("contact.Linear", Linear), ("contact.Hertz", Hertz),
                    ("contact.Luding", Luding), ("bonds.BondModel", BondModel),
                    ("bonds.LinearElastic", LinearElastic), ("bonds.Damage", Damage),
                    ("bonds.Plasticity", Plasticity), ("bonds.TensionOnly", TensionOnly),
                    ("bonds.Thresholds", Thresholds), ("bonds.Elliptic", Elliptic),
                    ("bonds.Paraboloid", Paraboloid), ("bonds.Unbreakable", Unbreakable)):
    register(_name, _cls)


# ---------------------------------------------------------------------------- paths
def _where(path: tuple) -> str:
    """Human-readable location: sim.walls[3].velocity_of_time, extra['a'][0]."""
    out = path[0]
    for p in path[1:]:
        if isinstance(p, int):
            out += f"[{p}]"
        elif isinstance(p, str) and p.isidentifier() and not out.startswith("extra"):
            out += f".{p}"
        else:
            out += f"[{p!r}]"
    return out


def _function_ref(f, path: tuple) -> str:
    where = _where(path)
    kind = ("a lambda" if getattr(f, "__name__", "") == "<lambda>" else
            "a closure (a function defined inside a function)"
            if "<locals>" in getattr(f, "__qualname__", "") else None)
    mod, qn = getattr(f, "__module__", None), getattr(f, "__qualname__", None)
    if kind is None and not (isinstance(f, types.FunctionType) or hasattr(f, "py_func")):
        kind = f"a {type(f).__name__}, not a function"
    if kind is None and (not mod or not qn or _lookup(sys.modules.get(mod), qn) is not f):
        kind = f"not reachable as {mod}:{qn}"
    if kind is not None:
        owner = where.rsplit(".", 1)[0] if where.endswith(".velocity_of_time") else where
        raise BondemInputError(
            f"checkpoint: {owner} moves with {f!r}, {kind}, which a checkpoint cannot store: "
            "wall velocity functions must be module-level functions (saved as "
            "'module:qualname' and imported on load), not lambdas, closures, bound methods "
            "or functools.partial")
    return f"{mod}:{qn}"


def _lookup(obj, qualname: str):
    for part in qualname.split("."):
        if obj is None:
            return None
        obj = getattr(obj, part, None)
    return obj


def _state_of(obj) -> dict:
    cls = type(obj)
    if dataclasses.is_dataclass(cls):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(cls)}
    getstate = getattr(cls, "__getstate__", None)
    if getstate is not None and getstate is not getattr(object, "__getstate__", None):
        state = obj.__getstate__()
    else:
        state = vars(obj)
    if not isinstance(state, dict):
        raise BondemInputError(f"checkpoint: {cls.__qualname__}.__getstate__ must return a "
                               "dict")
    return dict(state)


# ---------------------------------------------------------------------------- hooks
def _sim_to_file(sim: Simulation, state: dict) -> dict:
    key = state.get("_coef_key")
    state["_coef_key"] = (["contact", key[1]]
                          if key is not None and key == (id(sim.contact), len(sim.materials))
                          else None)
    rows = state.get("_break_rows")
    if isinstance(rows, list) and len(rows) > 1:  # one array, not one per flushed chunk
        state["_break_rows"] = [np.vstack(rows)]
    return state


def _sim_from_file(sim: Simulation) -> None:
    key = sim.__dict__.get("_coef_key")
    if key is not None:
        if (not isinstance(key, list) or len(key) != 2 or key[0] != "contact"
                or not isinstance(key[1], int)):
            raise BondemInputError(f"_coef_key={key!r}: expected ['contact', n] or null")
        key = (id(sim.contact), key[1])
    sim._coef_key = key


_TO_FILE = {Simulation: _sim_to_file}


# ---------------------------------------------------------------------------- encoding
class _Encoder:
    def __init__(self):
        self.arrays: dict[str, np.ndarray] = {}
        self._array_key: dict[int, str] = {}
        self._objects: dict[int, int] = {}
        self._keep: list = []  # keeps encoded objects alive: their ids stay unique

    def _key(self, path: tuple) -> str:
        base = "/".join(str(p) for p in path)
        key, k = base, 1
        while key in self.arrays or key == MANIFEST:
            k += 1
            key = f"{base}~{k}"
        return key

    def encode(self, v, path: tuple):  # noqa: C901 - one branch per type of the format
        t = type(v)
        if v is None or t in (bool, int, str):
            return v
        if t is float:
            if math.isfinite(v):
                return v
            return {"$type": "float", "value": repr(v), "bits": struct.pack("<d", v).hex()}
        if t is np.ndarray:
            if v.dtype.hasobject:
                raise BondemInputError(f"checkpoint: {_where(path)}: an array of Python "
                                       "objects (dtype object) cannot be stored (no pickle)")
            key = self._array_key.get(id(v))
            if key is None:
                key = self._key(path)
                self.arrays[key] = v
                self._array_key[id(v)] = key
                self._keep.append(v)
            return {"$type": "ndarray", "key": key, "dtype": v.dtype.str,
                    "shape": list(v.shape)}
        if isinstance(v, np.generic):
            a = np.asarray(v)
            if a.dtype.hasobject:
                raise BondemInputError(f"checkpoint: {_where(path)}: {v!r} cannot be stored")
            key = self._key(path)
            self.arrays[key] = a
            return {"$type": "scalar", "key": key}
        if isinstance(v, np.ndarray):
            raise BondemInputError(f"checkpoint: {_where(path)}: a {t.__name__} (an ndarray "
                                   "subclass) cannot be stored; give np.asarray(...)")
        if t is list:
            return [self.encode(x, (*path, k)) for k, x in enumerate(v)]
        if t is tuple:
            return {"$type": "tuple", "items": [self.encode(x, (*path, k))
                                                for k, x in enumerate(v)]}
        if t is dict:
            if all(type(k) is str for k in v) and "$type" not in v:
                return {k: self.encode(x, (*path, k)) for k, x in v.items()}
            return {"$type": "dict", "items": [[self.encode(k, (*path, "key")),
                                                self.encode(x, (*path, _plain(k)))]
                                               for k, x in v.items()]}
        if t is bytes:
            return {"$type": "bytes", "hex": v.hex()}
        if t in _NAMES:
            return self._object(v, path)
        if callable(v) and not isinstance(v, type):
            return {"$type": "function", "ref": _function_ref(v, path)}
        raise BondemInputError(
            f"checkpoint: {_where(path)}: {t.__module__}.{t.__qualname__} objects cannot be "
            "stored (allowed: arrays, numbers, strings, None, lists, tuples, dicts and the "
            "classes registered with bondem.io.checkpoint.register)")

    def _object(self, v, path: tuple):
        ref = self._objects.get(id(v))
        if ref is not None:
            return {"$type": "ref", "ref": ref}
        ref = len(self._objects)
        self._objects[id(v)] = ref
        self._keep.append(v)
        state = _state_of(v)
        hook = _TO_FILE.get(type(v))
        if hook is not None:
            state = hook(v, state)
        for k in state:
            if type(k) is not str:
                raise BondemInputError(f"checkpoint: {_where(path)}: attribute name {k!r} "
                                       "is not a string")
        return {"$type": "object", "class": _NAMES[type(v)], "ref": ref,
                "state": {k: self.encode(x, (*path, k)) for k, x in state.items()}}


def _plain(k) -> str | int:
    return k if type(k) in (str, int) else repr(k)


# ---------------------------------------------------------------------------- decoding
class _Decoder:
    def __init__(self, npz):
        self.npz = npz
        self._arrays: dict[str, np.ndarray] = {}
        self._objects: dict[int, object] = {}

    def _array(self, key) -> np.ndarray:
        if not isinstance(key, str) or key == MANIFEST or key not in self.npz.files:
            raise BondemInputError(f"the manifest names an array {key!r} that the file lacks")
        a = self._arrays.get(key)
        if a is None:
            a = self.npz[key]
            self._arrays[key] = a
        return a

    def decode(self, j, path: tuple):  # noqa: C901 - one branch per type of the format
        if j is None or isinstance(j, bool | int | float | str):
            return j
        if isinstance(j, list):
            return [self.decode(x, (*path, k)) for k, x in enumerate(j)]
        if not isinstance(j, dict):
            raise BondemInputError(f"{_where(path)}: unexpected JSON value {j!r}")
        t = j.get("$type")
        if t is None:
            return {k: self.decode(x, (*path, k)) for k, x in j.items()}
        try:
            if t == "ndarray":
                a = self._array(j["key"])
                if a.dtype.str != j["dtype"] or list(a.shape) != j["shape"]:
                    raise BondemInputError(
                        f"{_where(path)}: array {j['key']!r} is {a.dtype.str} {a.shape}, the "
                        f"manifest says {j['dtype']} {tuple(j['shape'])}")
                return a
            if t == "scalar":
                a = self._array(j["key"])
                if a.ndim != 0:
                    raise BondemInputError(f"{_where(path)}: scalar {j['key']!r} is not 0-d")
                return a[()]
            if t == "float":
                bits = bytes.fromhex(j["bits"])
                if len(bits) != 8:
                    raise BondemInputError(f"{_where(path)}: float bits {j['bits']!r}")
                return struct.unpack("<d", bits)[0]
            if t == "tuple":
                return tuple(self.decode(x, (*path, k)) for k, x in enumerate(j["items"]))
            if t == "dict":
                out = {}
                for k, x in j["items"]:
                    key = self.decode(k, (*path, "key"))
                    out[key] = self.decode(x, (*path, _plain(key)))
                return out
            if t == "bytes":
                return bytes.fromhex(j["hex"])
            if t == "object":
                return self._object(j, path)
            if t == "ref":
                ref = j["ref"]
                if ref not in self._objects:
                    raise BondemInputError(f"{_where(path)}: reference to unknown object {ref}")
                return self._objects[ref]
            if t == "function":
                return _import_function(j["ref"], path)
        except (KeyError, TypeError, ValueError) as e:
            if isinstance(e, BondemInputError):
                raise
            raise BondemInputError(f"{_where(path)}: malformed {t!r} entry {j!r} "
                                   f"({type(e).__name__}: {e})") from None
        raise BondemInputError(f"{_where(path)}: unknown entry type $type={t!r}")

    def _object(self, j, path):
        name, ref, state = j["class"], j["ref"], j["state"]
        cls = _CLASSES.get(name)
        if cls is None:
            raise BondemInputError(f"{_where(path)}: class {name!r} is not allowed in a "
                                   f"checkpoint (registered: {sorted(_CLASSES)})")
        if not isinstance(ref, int) or ref in self._objects or not isinstance(state, dict):
            raise BondemInputError(f"{_where(path)}: malformed object entry (ref={ref!r})")
        if dataclasses.is_dataclass(cls):
            values = {k: self.decode(x, (*path, k)) for k, x in state.items()}
            fields = {f.name: f for f in dataclasses.fields(cls)}
            if set(values) != set(fields):
                raise BondemInputError(f"{_where(path)}: {name} fields {sorted(values)}, "
                                       f"expected {sorted(fields)}")
            obj = cls(**{k: v for k, v in values.items() if fields[k].init})
            for k, v in values.items():
                if not fields[k].init:
                    object.__setattr__(obj, k, v)
            self._objects[ref] = obj
            return obj
        obj = cls.__new__(cls)
        self._objects[ref] = obj  # before its state: references to it may appear inside
        values = {k: self.decode(x, (*path, k)) for k, x in state.items()}
        if hasattr(obj, "__setstate__"):
            obj.__setstate__(values)
        else:
            obj.__dict__.update(values)
        return obj


def _import_function(ref, path):
    if not isinstance(ref, str) or ref.count(":") != 1:
        raise BondemInputError(f"{_where(path)}: function reference {ref!r}: expected "
                               "'module:qualname'")
    mod, qn = ref.split(":")
    if "<" in qn:
        raise BondemInputError(f"{_where(path)}: function reference {ref!r}: not importable")
    try:
        module = importlib.import_module(mod)
    except ImportError as e:
        raise BondemInputError(f"{_where(path)}: the velocity function {ref!r} cannot be "
                               f"imported ({e}); make its module importable before loading"
                               ) from None
    f = _lookup(module, qn)
    if not (isinstance(f, types.FunctionType) or hasattr(f, "py_func")):
        raise BondemInputError(f"{_where(path)}: {ref!r} is {f!r}, not a Python function")
    return f


# ---------------------------------------------------------------------------- public API
def save(path: str | os.PathLike, sim: Simulation, extra: dict | None = None) -> Path:
    """Write ``sim`` (and ``extra``) to the checkpoint ``path``, atomically: the file is
    written to a temporary file in the same folder, fsynced and renamed, so an interrupted
    save leaves the previous checkpoint intact. The file is written at exactly ``path`` (no
    ``.npz`` is appended). Returns the path. See the module docstring for the format."""
    from .. import __version__

    if not isinstance(sim, Simulation):
        raise BondemInputError(f"sim={sim!r}: expected a bondem.Simulation")
    if extra is not None and not isinstance(extra, dict):
        raise BondemInputError(f"extra={extra!r}: expected a dict or None")
    path = Path(path)
    sim._flush_breaks()  # the break log rows still in the kernel's buffer
    enc = _Encoder()
    doc = {"format": FORMAT, "version": VERSION, "bondem": __version__,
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


def load(path: str | os.PathLike) -> tuple[Simulation, dict]:
    """Read a checkpoint written by ``save``: returns ``(sim, extra)`` (``extra`` is ``{}``
    if none was saved). A file that is not a bondem checkpoint, is corrupt or truncated, or
    has an unknown format version raises ``BondemInputError``."""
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
            dec = _Decoder(npz)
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
    if not isinstance(sim, Simulation) or not isinstance(extra, dict):
        raise BondemInputError(f"{path}: invalid bondem checkpoint: the manifest does not "
                               "hold a Simulation and an extra dict")
    _finish(path, sim, doc)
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


def _history_columns_from_version_1(sim: Simulation) -> None:
    """Version 1 kept (tangential force, rolling moment, bond flag[, δmax]) per contact;
    version 2 keeps (tangential force, bond flag, rolling moment[, δmax])."""
    for name in ("_hist", "_hist2", "_wall_hist", "_hist_flip"):
        a = getattr(sim, name, None)
        if isinstance(a, np.ndarray) and a.shape[-1] >= 3:
            cols = [0, 2, 1, *range(3, a.shape[-1])]
            setattr(sim, name, np.ascontiguousarray(a[..., cols]))


def _finish(path: Path, sim: Simulation, doc: dict) -> None:
    """Re-bind the coefficient cache; check no attribute of this bondem's Simulation is
    missing (a checkpoint of another bondem version); fit the thread count to this machine
    (trajectories do not depend on it)."""
    import numba

    from .. import __version__

    _sim_from_file(sim)
    if doc.get("version") == 1:
        _history_columns_from_version_1(sim)
    fresh = Simulation(contact=sim.contact).__getstate__()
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


__all__ = ["FORMAT", "VERSION", "load", "register", "save"]
