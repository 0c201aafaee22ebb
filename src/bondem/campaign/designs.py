"""The blocks of a campaign's ``[[vary]]``: each expands into a list of assignments (dotted
scenario key -> value); the blocks of a campaign combine as a product.

=============================  =============================================================
block                          assignments
=============================  =============================================================
``grid = {k1 = [...], ...}``   the product of the lists (one key: a plain list)
``zip = {k1 = [...], ...}``    the lists taken together, element by element (equal lengths)
``cases = [{k1 = v, ...}]``    the tables as written: an explicit list of cases
``sobol = N, bounds = {...}``  N scrambled Sobol points (``scipy.stats.qmc``) in the bounds
``lhs = N, bounds = {...}``    N Latin-hypercube points in the bounds
=============================  =============================================================

With ``sobol`` / ``lhs``: ``bounds = {key = [low, high]}``; ``log = [key, ...]`` draws those
keys uniformly in ln(value) (bounds > 0); ``seed`` (default 0) seeds the scrambling, so a
campaign file always gives the same points (for one SciPy version); a key whose two bounds
are integers gets integers (rounded). Sobol's balance holds for N a power of two; other N
are allowed (SciPy's warning about it is not repeated).

Keys are dotted scenario keys (``bond.fn_c``); a nested table (``bond = {fn_c = [...]}``) is
read as the same dotted keys. Values are TOML values, checked by the scenario schema when
the case is resolved.
"""

from __future__ import annotations

import inspect
import itertools
import math
import warnings
from typing import Any

import numpy as np

from ..validation import BondemInputError

KINDS = ("grid", "zip", "cases", "sobol", "lhs")
DRAWS = ("sobol", "lhs")
DRAW_KEYS = ("bounds", "log", "seed")


def flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    """``{"bond": {"fn_c": 1}, "seed": 2}`` -> ``{"bond.fn_c": 1, "seed": 2}`` (tables only:
    a list value stays a value)."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(flatten(v, name + "."))
        else:
            out[name] = v
    return out


def size(block: Any, where: str) -> int:
    """The number of assignments of one ``[[vary]]`` block, from its lists' lengths and its
    counts, without expanding it (a block that ``expand`` would refuse is refused here when
    its size cannot be counted: a count that is not an integer >= 1, a value that is not a
    list)."""
    kind = _kind(block, where)
    if kind == "cases":
        cases = block["cases"]
        return len(cases) if isinstance(cases, list) else 1  # expand names the error
    if kind in DRAWS:
        return _count(block[kind], f"{where}.{kind}")
    lengths = [len(v) for v in _lists(block[kind], f"{where}.{kind}").values()]
    return math.prod(lengths) if kind == "grid" else max(lengths)


def _count(n: Any, where: str) -> int:
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise BondemInputError(f"{where}={n!r}: expected the number of points "
                               "(an integer >= 1)")
    return n


def _kind(block: Any, where: str) -> str:
    if not isinstance(block, dict):
        raise BondemInputError(f"{where}: expected a table with one of {', '.join(KINDS)}")
    kinds = [k for k in KINDS if k in block]
    if len(kinds) != 1:
        found = ", ".join(kinds) or "none"
        raise BondemInputError(f"{where}: give exactly one of {', '.join(KINDS)} (found: "
                               f"{found})")
    kind = kinds[0]
    allowed = {kind, *(DRAW_KEYS if kind in DRAWS else ())}
    extra = sorted(set(block) - allowed)
    if extra:
        raise BondemInputError(f"{where}: unknown key '{extra[0]}' in a '{kind}' block; "
                               f"allowed here: {', '.join(sorted(allowed))}")
    return kind


def expand(block: Any, where: str) -> list[dict[str, Any]]:
    """The assignments of one ``[[vary]]`` block (``where`` names it in messages)."""
    kind = _kind(block, where)
    if kind == "cases":
        return _cases(block["cases"], where)
    if kind in DRAWS:
        return _draws(kind, block, where)
    lists = _lists(block[kind], f"{where}.{kind}")
    keys = list(lists)
    if kind == "grid":
        return [dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*lists.values())]
    lengths = {k: len(v) for k, v in lists.items()}
    if len(set(lengths.values())) != 1:
        raise BondemInputError(f"{where}.zip: the lists must have one length; got "
                               + ", ".join(f"{k}: {n}" for k, n in lengths.items()))
    return [dict(zip(keys, combo, strict=True))
            for combo in zip(*lists.values(), strict=True)]


def _lists(table: Any, where: str) -> dict[str, list]:
    if not isinstance(table, dict) or not table:
        raise BondemInputError(f"{where}: expected a table of key = [values]")
    lists = flatten(table)
    for k, v in lists.items():
        if not isinstance(v, list) or not v:
            raise BondemInputError(f"{where}.{k}={v!r}: expected a non-empty list of values")
    return lists


def _cases(cases: Any, where: str) -> list[dict[str, Any]]:
    if not isinstance(cases, list) or not cases or not all(isinstance(c, dict) for c in cases):
        raise BondemInputError(f"{where}.cases: expected a non-empty list of tables "
                               "({key = value, ...})")
    return [flatten(c) for c in cases]


def _draws(kind: str, block: dict, where: str) -> list[dict[str, Any]]:
    n = _count(block[kind], f"{where}.{kind}")
    bounds = _bounds(block.get("bounds"), f"{where}.bounds")
    log = block.get("log", [])
    if not isinstance(log, list) or any(k not in bounds for k in log):
        raise BondemInputError(f"{where}.log={log!r}: expected a list of keys of bounds "
                               f"({', '.join(bounds)})")
    seed = block.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise BondemInputError(f"{where}.seed={seed!r}: expected an integer >= 0")
    keys = list(bounds)
    lo = np.array([bounds[k][0] for k in keys], float)
    hi = np.array([bounds[k][1] for k in keys], float)
    for j, k in enumerate(keys):
        if k in log:
            if lo[j] <= 0:
                raise BondemInputError(f"{where}.bounds.{k}={bounds[k]!r}: a log-uniform "
                                       "draw needs bounds > 0")
            lo[j], hi[j] = math.log(lo[j]), math.log(hi[j])
    unit = _unit_points(kind, len(keys), n, seed)
    pts = lo + unit * (hi - lo)
    out = []
    for row in pts:
        case = {}
        for j, k in enumerate(keys):
            v = float(math.exp(row[j])) if k in log else float(row[j])
            if all(isinstance(b, int) for b in bounds[k]):
                v = int(round(v))
            case[k] = v
        out.append(case)
    return out


def _bounds(table: Any, where: str) -> dict[str, list]:
    if not isinstance(table, dict) or not table:
        raise BondemInputError(f"{where}: expected a table of key = [low, high]")
    bounds = flatten(table)
    for k, b in bounds.items():
        ok = (isinstance(b, list) and len(b) == 2
              and all(isinstance(x, int | float) and not isinstance(x, bool) for x in b)
              and all(math.isfinite(x) for x in b) and b[0] < b[1])
        if not ok:
            raise BondemInputError(f"{where}.{k}={b!r}: expected [low, high] with finite "
                                   "numbers, low < high")
    return bounds


def _unit_points(kind: str, d: int, n: int, seed: int) -> np.ndarray:
    """n points in [0, 1)^d of the design ``kind``."""
    from scipy.stats import qmc

    cls = qmc.Sobol if kind == "sobol" else qmc.LatinHypercube
    # SciPy >= 1.15 names the generator ``rng``; older versions ``seed``
    arg = "rng" if "rng" in inspect.signature(cls.__init__).parameters else "seed"
    engine = cls(d, scramble=True, **{arg: seed})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # Sobol's "balance properties" note
        return engine.random(n)
