"""Writing: Python values to the manifest's JSON values and the arrays stored beside it (the
types of the format's table, in the package docstring)."""

from __future__ import annotations

import math
import struct

import numpy as np

from ...validation import BondemInputError
from .classes import NAMES, state_of
from .names import MANIFEST, function_ref, plain_key, where
from .run_state import TO_FILE


class Encoder:
    """One save: ``encode`` returns the JSON value of a Python value and collects its arrays
    in ``arrays`` (key -> array), one key per array object."""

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
                raise BondemInputError(f"checkpoint: {where(path)}: an array of Python "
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
                raise BondemInputError(f"checkpoint: {where(path)}: {v!r} cannot be stored")
            key = self._key(path)
            self.arrays[key] = a
            return {"$type": "scalar", "key": key}
        if isinstance(v, np.ndarray):
            raise BondemInputError(f"checkpoint: {where(path)}: a {t.__name__} (an ndarray "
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
                                                self.encode(x, (*path, plain_key(k)))]
                                               for k, x in v.items()]}
        if t is bytes:
            return {"$type": "bytes", "hex": v.hex()}
        if t in NAMES:
            return self._object(v, path)
        if callable(v) and not isinstance(v, type):
            return {"$type": "function", "ref": function_ref(v, path)}
        raise BondemInputError(
            f"checkpoint: {where(path)}: {t.__module__}.{t.__qualname__} objects cannot be "
            "stored (allowed: arrays, numbers, strings, None, lists, tuples, dicts and the "
            "classes registered with bondem.io.checkpoint.register)")

    def _object(self, v, path: tuple):
        ref = self._objects.get(id(v))
        if ref is not None:
            return {"$type": "ref", "ref": ref}
        ref = len(self._objects)
        self._objects[id(v)] = ref
        self._keep.append(v)
        state = state_of(v)
        hook = TO_FILE.get(NAMES[type(v)])
        if hook is not None:
            state = hook(v, state)
        for k in state:
            if type(k) is not str:
                raise BondemInputError(f"checkpoint: {where(path)}: attribute name {k!r} "
                                       "is not a string")
        return {"$type": "object", "class": NAMES[type(v)], "ref": ref,
                "state": {k: self.encode(x, (*path, k)) for k, x in state.items()}}
