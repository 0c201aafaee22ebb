"""Reading: the manifest's JSON values and the archive's arrays back to Python values; only
registered classes are instantiated, no pickle, no eval, no import."""

from __future__ import annotations

import dataclasses
import struct

import numpy as np

from ...validation import BondemInputError
from .classes import CLASSES
from .names import MANIFEST, plain_key, resolve_function, where


class Decoder:
    """One load from the open archive ``npz``: ``decode`` returns the Python value of a JSON
    value (arrays read once per key, shared objects rebuilt once). A function entry is
    looked up in ``functions`` or in the modules already imported (``names.resolve_function``),
    never imported."""

    def __init__(self, npz, functions: dict | None = None):
        self.npz = npz
        self.functions = {} if functions is None else functions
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
            raise BondemInputError(f"{where(path)}: unexpected JSON value {j!r}")
        t = j.get("$type")
        if t is None:
            return {k: self.decode(x, (*path, k)) for k, x in j.items()}
        try:
            if t == "ndarray":
                a = self._array(j["key"])
                if a.dtype.str != j["dtype"] or list(a.shape) != j["shape"]:
                    raise BondemInputError(
                        f"{where(path)}: array {j['key']!r} is {a.dtype.str} {a.shape}, the "
                        f"manifest says {j['dtype']} {tuple(j['shape'])}")
                return a
            if t == "scalar":
                a = self._array(j["key"])
                if a.ndim != 0:
                    raise BondemInputError(f"{where(path)}: scalar {j['key']!r} is not 0-d")
                return a[()]
            if t == "float":
                bits = bytes.fromhex(j["bits"])
                if len(bits) != 8:
                    raise BondemInputError(f"{where(path)}: float bits {j['bits']!r}")
                return struct.unpack("<d", bits)[0]
            if t == "tuple":
                return tuple(self.decode(x, (*path, k)) for k, x in enumerate(j["items"]))
            if t == "dict":
                out = {}
                for k, x in j["items"]:
                    key = self.decode(k, (*path, "key"))
                    out[key] = self.decode(x, (*path, plain_key(key)))
                return out
            if t == "bytes":
                return bytes.fromhex(j["hex"])
            if t == "object":
                return self._object(j, path)
            if t == "ref":
                ref = j["ref"]
                if ref not in self._objects:
                    raise BondemInputError(f"{where(path)}: reference to unknown object {ref}")
                return self._objects[ref]
            if t == "function":
                return resolve_function(j["ref"], path, self.functions)
        except (KeyError, TypeError, ValueError) as e:
            if isinstance(e, BondemInputError):
                raise
            raise BondemInputError(f"{where(path)}: malformed {t!r} entry {j!r} "
                                   f"({type(e).__name__}: {e})") from None
        raise BondemInputError(f"{where(path)}: unknown entry type $type={t!r}")

    def _object(self, j, path):
        name, ref, state = j["class"], j["ref"], j["state"]
        cls = CLASSES.get(name)
        if cls is None:
            raise BondemInputError(f"{where(path)}: class {name!r} is not allowed in a "
                                   f"checkpoint (registered: {sorted(CLASSES)})")
        if not isinstance(ref, int) or ref in self._objects or not isinstance(state, dict):
            raise BondemInputError(f"{where(path)}: malformed object entry (ref={ref!r})")
        if dataclasses.is_dataclass(cls):
            values = {k: self.decode(x, (*path, k)) for k, x in state.items()}
            fields = {f.name: f for f in dataclasses.fields(cls)}
            if set(values) != set(fields):
                raise BondemInputError(f"{where(path)}: {name} fields {sorted(values)}, "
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
