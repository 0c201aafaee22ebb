"""The disk cache of the engine's kernels: numba's, under a key that covers every file of
this package.

numba keys a cached function on its bytecode and its closure cells, and checks the stamp of
the one file that defines it. A kernel here compiles in code and constants of the package's
other files (``second_half`` inlines ``walls.wall_chunk``, ``run_steps`` calls
``pair_forces``, every kernel reads ``layout``), which that stamp does not cover: the key
therefore holds a digest of all of them, so that editing any file of the engine recompiles
it all, as when the engine was one file. The files of the other modules the kernels compile
in (``contact``, ``bonds``, ``neighbors``, ``cell``, ``trig``) are in the digest too: an
edit there recompiles the engine as well.

The contact-law closures (``step.kernels``) need a key of their own anyway: the cells of
``run_steps`` / ``probe_forces`` hold the law's dispatchers, whose pickles carry a random
per-process uuid, so every process missed the cache and added a new entry. Their cells are
fixed by the law (and the files of the package), so the key uses that.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

try:  # numba's cache class (private API): without it, only the per-process cache is lost
    from numba.core.caching import FunctionCache
except ImportError:  # pragma: no cover - a numba that moved it
    FunctionCache = None


def _sources_digest() -> str:
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    pkg = here.parent
    files = [*here.glob("*.py"), *pkg.glob("contact/*.py"), *pkg.glob("bonds/*.py"),
             *pkg.glob("neighbors*.py"), pkg / "cell.py", pkg / "trig.py"]
    for path in sorted(files):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


SOURCES = _sources_digest()  # of every file of the engine package


class _EngineCache(FunctionCache or object):
    """numba's cache of one kernel, keyed on its bytecode, ``SOURCES`` and its contact law
    (None: a kernel of every law), not on its closure cells."""

    def __init__(self, py_func, law: int | None, periodic: bool):
        super().__init__(py_func)
        self._law = law
        self._periodic = periodic

    def _index_key(self, sig, codegen):
        code = hashlib.sha256(self._py_func.__code__.co_code).hexdigest()
        law = "" if self._law is None else f"contact law {self._law}"
        if self._periodic:
            law += " periodic"
        return (sig, codegen.magic_tuple(), (code, SOURCES, law))


def keyed(dispatcher, law: int | None = None, periodic: bool = False):
    """Give the ``njit(cache=True)`` ``dispatcher`` (not compiled yet) the cache above;
    returns it (a decorator, above ``@njit``, for the kernels of every law; ``periodic``:
    the periodic cell's variant of a closure)."""
    if FunctionCache is not None:
        dispatcher._cache = _EngineCache(dispatcher.py_func, law, periodic)
    return dispatcher
