"""How a checkpoint names things: its manifest entry, a location in the saved tree (array
keys, error messages) and a function, by ``module:qualname`` (a wall's velocity function, the
only code a checkpoint can name; on load it is looked up, never imported)."""

from __future__ import annotations

import inspect
import sys
import types
from collections.abc import Mapping

from ...validation import BondemInputError

MANIFEST = "manifest"


def where(path: tuple) -> str:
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


def function_ref(f, path: tuple) -> str:
    at = where(path)
    kind = ("a lambda" if getattr(f, "__name__", "") == "<lambda>" else
            "a closure (a function defined inside a function)"
            if "<locals>" in getattr(f, "__qualname__", "") else None)
    mod, qn = getattr(f, "__module__", None), getattr(f, "__qualname__", None)
    if kind is None and not (isinstance(f, types.FunctionType) or hasattr(f, "py_func")):
        kind = f"a {type(f).__name__}, not a function"
    if kind is None and (not mod or not qn or lookup(sys.modules.get(mod), qn) is not f):
        kind = f"not reachable as {mod}:{qn}"
    if kind is not None:
        owner = at.rsplit(".", 1)[0] if at.endswith(".velocity_of_time") else at
        raise BondemInputError(
            f"checkpoint: {owner} moves with {f!r}, {kind}, which a checkpoint cannot store: "
            "wall velocity functions must be module-level functions (saved as "
            "'module:qualname' and found on load among the modules already imported), not "
            "lambdas, closures, bound methods or functools.partial")
    return f"{mod}:{qn}"


def lookup(obj, qualname: str):
    for part in qualname.split("."):
        if obj is None:
            return None
        obj = getattr(obj, part, None)
    return obj


def plain_key(k) -> str | int:
    return k if type(k) in (str, int) else repr(k)


def _static_lookup(obj, qualname: str):
    """``obj.a.b`` for ``qualname`` ``"a.b"`` without running code: attributes are read
    statically (no module ``__getattr__``, which may import, no properties, no descriptors;
    a ``staticmethod`` gives its function)."""
    for part in qualname.split("."):
        obj = inspect.getattr_static(obj, part, None)
        if obj is None:
            return None
        if isinstance(obj, staticmethod | classmethod):
            obj = obj.__func__
    return obj


def check_functions(functions) -> dict:
    """The ``functions=`` mapping of ``load``: ``"module:qualname"`` (or ``"qualname"``) to a
    callable; anything else is a ``BondemInputError`` naming the entry."""
    if functions is None:
        return {}
    if not isinstance(functions, Mapping):
        raise BondemInputError(f"functions={functions!r}: expected a mapping of "
                               "'module:qualname' to a function, or None")
    for k, f in functions.items():
        if not isinstance(k, str) or not k or k.count(":") > 1 or not callable(f):
            raise BondemInputError(f"functions[{k!r}]={f!r}: expected a 'module:qualname' "
                                   "(or bare 'qualname') string key and a callable value")
    return dict(functions)


def resolve_function(ref, path, functions: dict):
    """The function a checkpoint names by ``ref`` (``"module:qualname"``), found without
    importing anything: in ``functions`` (by ``ref``, then by its bare qualname), else in
    a module already in ``sys.modules``. An unknown name raises ``BondemInputError``."""
    if not isinstance(ref, str) or ref.count(":") != 1:
        raise BondemInputError(f"{where(path)}: function reference {ref!r}: expected "
                               "'module:qualname'")
    mod, qn = ref.split(":")
    if ref in functions:
        return functions[ref]
    if qn in functions:
        return functions[qn]
    if not (all(p.isidentifier() for p in mod.split("."))
            and all(p.isidentifier() for p in qn.split("."))):
        raise BondemInputError(f"{where(path)}: function reference {ref!r}: not a "
                               "'module:qualname' of Python names")
    module = sys.modules.get(mod)
    if module is None:
        raise BondemInputError(
            f"{where(path)}: the velocity function {ref!r} is in module {mod!r}, which is "
            "not imported, and loading a checkpoint never imports code: import "
            f"{mod} before loading, or pass functions={{{ref!r}: <function>}} to "
            f"bondem.io.checkpoint.load, or run `bondem resume --import {mod}`")
    f = _static_lookup(module, qn)
    if f is None:
        raise BondemInputError(
            f"{where(path)}: the velocity function {ref!r}: module {mod!r} has no {qn!r}; "
            f"pass functions={{{ref!r}: <function>}} to bondem.io.checkpoint.load")
    if not (isinstance(f, types.FunctionType)
            or inspect.getattr_static(f, "py_func", None) is not None):
        raise BondemInputError(f"{where(path)}: {ref!r} is {f!r}, not a Python function")
    return f
