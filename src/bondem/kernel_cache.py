"""The disk cache of the compiled kernels: numba's, under a key that covers the files they
compile in.

numba keys a cached function on its bytecode and its closure cells, and checks the stamp of
the one file that defines it. A kernel compiles in code and constants of other files
(``engine.step.second_half`` inlines ``engine.walls.wall_chunk``, ``run_steps`` calls
``pair_forces``, every engine kernel reads ``engine.layout``, the bond kernels read
``bonds.layout``), which that stamp does not cover: the key therefore holds a digest of all
of them (``SOURCES``), so that editing any of them recompiles every keyed kernel. The
kernels outside the 3D package ``bondem.spheres`` hold the digest of their own files only
(``SOURCES_2D``: what they import never leads into ``spheres``), so that an edit of a 3D file
does not recompile the 2D kernels (minutes of a test run). The
digest covers the files ``sources()`` finds from the imports: every module that uses
``keyed`` and what it imports of the package at module level, transitively, and this one.
The kernels of ``engine`` and ``bonds`` are keyed (a kernel of ``bonds`` compiled from
Python, or as the callee of an engine kernel, loads its own cache entry: ``hot_table`` and
``mark_bonds`` compile in ``bonds.layout``'s columns, and numba's stamp of
``bonds/kernel.py`` alone would let an edit of the layout leave them reading the old ones).
The kernels of ``measure.energy``, ``measure``, ``measure.particles`` and
``periodic_cell.control`` compile in the history columns of
``contact.pair`` and the measures' inline functions, so they are ``keyed`` too (numba's own
stamp of their file missed an edit of those: a new history column once left
``sim.energy()`` reading the old layout).

This module sits outside ``engine`` and imports nothing of the package, so that ``bonds``
(which ``engine`` imports) can use it without an import cycle.

The contact-law closures (``engine.step.kernels``) need a key of their own anyway: the
cells of ``run_steps`` / ``probe_forces`` hold the law's dispatchers, whose pickles carry a
random per-process uuid, so every process missed the cache and added a new entry. Their
cells are fixed by the law (and the files of the package), so the key uses that.

Several processes share the cache (campaign workers, tests, a run beside them). numba names
a new entry's data file by the first free number in the index it has just read, so two
processes adding entries at once can pick the same number: the index then maps one kernel's
key (say Hertz between walls) to the file holding another (a periodic Linear one), and every
later run loads the wrong machine code. Here the data file is named by a digest of the key
instead, written before the index entry that points at it, and the index is updated under a
file lock: a race can at worst lose an entry (compiled again), never mismatch one.

The closures of each law (and their periodic variants) also get the law in their qualname
(``keyed``): numba names machine-code symbols by qualname and a per-process counter, and
two processes that compile two laws' closures in the same order give them the same names,
which one process then binds to whichever it loaded first.
"""

from __future__ import annotations

import contextlib
import hashlib
from pathlib import Path

try:  # numba's cache classes (private API): without them, only the per-process cache is lost
    from numba.core.caching import FunctionCache, IndexDataCacheFile
except ImportError:  # pragma: no cover - a numba that moved them
    FunctionCache = IndexDataCacheFile = None

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: the digest names alone prevent mismatches
    fcntl = None


def _module_file(pkg: Path, name: str) -> Path | None:
    """The file of module ``name`` (dotted, below the package folder ``pkg``), or None."""
    base = pkg.joinpath(*name.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _imports(pkg: Path, path: Path) -> set[Path]:
    """The package's files that ``path`` imports at module level (``from .x import y``:
    the module ``x``, and ``y`` too where it is a module), read with ``ast``: nothing is
    imported. Imports inside functions are left out: a kernel compiles in the globals of
    its module, which module-level imports bind."""
    import ast

    here = list(path.relative_to(pkg).parts[:-1])  # the package a relative import starts in
    out = set()
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if not isinstance(node, ast.ImportFrom) or not node.level:
            continue
        parts = here[: len(here) - (node.level - 1)] if node.level > 1 else list(here)
        mod = ".".join(parts + ([node.module] if node.module else []))
        for name in [mod] + [f"{mod}.{a.name}" if mod else a.name for a in node.names]:
            f = _module_file(pkg, name) if name else None
            if f is not None:
                out.add(f)
    return out


SPHERES = "spheres"  # the 3D package: the 2D kernels never import it (tests/test_layout.py)


def sources(spheres: bool = True) -> list[Path]:
    """The files the keyed kernels compile in: every module that uses ``keyed``, and the
    package's modules they import at module level, transitively (derived from the imports,
    not listed: a module moved or added is covered as soon as a kernel's module imports it;
    a shim at an old path leads to the module it re-exports). Sorted.

    ``spheres=False``: those of the kernels outside ``bondem.spheres`` only (the 2D ones and
    the shared ones), which import nothing of the 3D package: an edit of a 3D file leaves
    their key, and their cache, as they were."""
    pkg = Path(__file__).resolve().parent
    seen: set[Path] = set()
    todo = [p for p in pkg.rglob("*.py")
            if (spheres or SPHERES not in p.relative_to(pkg).parts)
            and "kernel_cache import keyed" in p.read_text(encoding="utf-8")]
    todo.append(Path(__file__).resolve())
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        todo.extend(_imports(pkg, path) - seen)
    return sorted(seen)


def _sources_digest(spheres: bool = True) -> str:
    h = hashlib.sha256()
    pkg = Path(__file__).resolve().parent
    for path in sources(spheres):
        h.update(path.relative_to(pkg).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


SOURCES = _sources_digest()  # of every file the keyed kernels compile in (module doc)
SOURCES_2D = _sources_digest(False)  # of those the kernels outside bondem.spheres compile in


def digest_of(module: str) -> str:
    """The digest in the key of a kernel of ``module``: ``SOURCES`` for the 3D package's,
    ``SOURCES_2D`` for every other (they import nothing of it)."""
    return SOURCES if module.split(".")[:2] == ["bondem", SPHERES] else SOURCES_2D


@contextlib.contextmanager
def _locked(path: str):
    """An exclusive advisory lock on ``path`` (created if needed) while the block runs."""
    if fcntl is None:
        yield
        return
    with open(path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


class KeyedDataFile(IndexDataCacheFile or object):
    """numba's index + data files, with each data file named by a digest of its key (see the
    module doc): concurrent writers never give two keys one file."""

    def data_name(self, key) -> str:
        digest = hashlib.sha256(repr(key).encode()).hexdigest()[:20]
        return self._data_name_pattern.replace("{number:d}", digest)

    def save(self, key, data):
        name = self.data_name(key)
        self._save_data(name, data)  # first: an index entry never points at a missing file
        with _locked(self._index_path + ".lock"):
            overloads = self._load_index()  # read under the lock: no entry of another is lost
            if overloads.get(key) != name:
                overloads[key] = name
                self._save_index(overloads)


class KernelCache(FunctionCache or object):
    """numba's cache of one kernel, keyed on its bytecode, ``SOURCES`` and its contact law
    (None: a kernel of every law), not on its closure cells."""

    def __init__(self, py_func, law: int | None, periodic: bool, serial: bool = False):
        super().__init__(py_func)
        self._law = law
        self._periodic = periodic
        self._serial = serial
        old = self._cache_file
        self._cache_file = KeyedDataFile(
            cache_path=old._cache_path, filename_base=old._index_name[:-len(".nbi")],
            source_stamp=old._source_stamp)

    def _index_key(self, sig, codegen):
        code = hashlib.sha256(self._py_func.__code__.co_code).hexdigest()
        law = "" if self._law is None else f"contact law {self._law}"
        if self._periodic:
            law += " periodic"
        if self._serial:
            law += " serial"
        return (sig, codegen.magic_tuple(), (code, digest_of(self._py_func.__module__), law))


def keyed(dispatcher, law: int | None = None, periodic: bool = False, serial: bool = False):
    """Give the ``njit(cache=True)`` ``dispatcher`` (not compiled yet) the cache above;
    returns it (a decorator, above ``@njit``, for the kernels of every law; ``periodic``:
    the periodic cell's variant of a closure; ``serial``: a one-thread twin,
    ``serial_twin``)."""
    if law is not None or periodic or serial:
        # numba names a function's machine-code symbols by its qualname and a per-process
        # counter ("...pair_forces v2"): the closures of two laws compiled by two processes
        # in the same order get the same names, and once one is loaded the JIT binds the
        # (weak, linked-in) name of the other to it, so a Linear run after a Hertz one in
        # the same process ran Hertz's pair forces. The law in the qualname keeps each
        # variant's names (and index files) its own.
        tag = ("" if law is None else f"_law{law}") + ("_periodic" if periodic else "")
        py_func = dispatcher.py_func
        name = py_func.__qualname__.removesuffix("_serial")
        if not name.endswith(tag) or serial != py_func.__qualname__.endswith("_serial"):
            if dispatcher.overloads:
                raise RuntimeError("keyed() must be applied before the kernel compiles")
            py_func.__qualname__ = (name if name.endswith(tag) else name + tag) + (
                "_serial" if serial else "")
    if FunctionCache is not None:
        dispatcher._cache = KernelCache(dispatcher.py_func, law, periodic, serial)
    return dispatcher


_TWINS: dict[int, object] = {}


def serial_twin(dispatcher, calls: dict | None = None):
    """The one-thread twin of the parallel kernel ``dispatcher``: the same Python function
    compiled without ``parallel`` (each ``prange`` a plain loop, so the same operations in
    the same order: the same bits), cached under a key of its own; one twin per kernel.
    ``calls``: globals of its module replaced in the twin (name -> the twin of a kernel it
    calls), so that a driver's twin calls twins.

    Why: numba's workqueue layer hands every parallel region to its pool's threads and waits
    for them, twice (it first sets each thread's count), whatever the thread count: ~0.1 ms
    a region on a 2-core VM against ~1 µs under OpenMP, which made a 500-disk run on one
    thread 30× slower (305 against 10 µs a step, ``docs/guide/threads.md``). A one-thread
    run under any layer but OpenMP takes the twins (``parallel.serial_kernels``) and
    launches nothing."""
    import types

    from numba import njit

    twin = _TWINS.get(id(dispatcher))
    if twin is None:
        f = dispatcher.py_func
        scope = f.__globals__ if not calls else {**f.__globals__, **calls}
        g = types.FunctionType(f.__code__, scope, f.__name__, f.__defaults__, f.__closure__)
        g.__qualname__, g.__module__, g.__doc__ = f.__qualname__, f.__module__, f.__doc__
        g.__kwdefaults__ = f.__kwdefaults__
        options = {k: v for k, v in dispatcher.targetoptions.items()
                   if k not in ("parallel", "nopython")}  # (njit sets nopython itself)
        twin = keyed(njit(**options)(g), serial=True)
        _TWINS[id(dispatcher)] = twin
        twin._parallel_original = dispatcher  # (keeps id(dispatcher) from being reused)
    return twin
