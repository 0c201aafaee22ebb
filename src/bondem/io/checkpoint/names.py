"""How a checkpoint names things: its manifest entry, a location in the saved tree (array
keys, error messages) and a function, by ``module:qualname`` (a wall's velocity function, the
only code a checkpoint can name)."""

from __future__ import annotations

import importlib
import sys
import types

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
            "'module:qualname' and imported on load), not lambdas, closures, bound methods "
            "or functools.partial")
    return f"{mod}:{qn}"


def lookup(obj, qualname: str):
    for part in qualname.split("."):
        if obj is None:
            return None
        obj = getattr(obj, part, None)
    return obj


def plain_key(k) -> str | int:
    return k if type(k) in (str, int) else repr(k)


def import_function(ref, path):
    if not isinstance(ref, str) or ref.count(":") != 1:
        raise BondemInputError(f"{where(path)}: function reference {ref!r}: expected "
                               "'module:qualname'")
    mod, qn = ref.split(":")
    if "<" in qn:
        raise BondemInputError(f"{where(path)}: function reference {ref!r}: not importable")
    try:
        module = importlib.import_module(mod)
    except ImportError as e:
        raise BondemInputError(f"{where(path)}: the velocity function {ref!r} cannot be "
                               f"imported ({e}); make its module importable before loading"
                               ) from None
    f = lookup(module, qn)
    if not (isinstance(f, types.FunctionType) or hasattr(f, "py_func")):
        raise BondemInputError(f"{where(path)}: {ref!r} is {f!r}, not a Python function")
    return f

