"""numba's disk cache shared by several processes (``bondem.kernel_cache``): a race between
two writers may lose an entry, but never maps one kernel's key to another's machine code
(which once made every later Hertz run between walls load a periodic Linear kernel)."""

from __future__ import annotations

import itertools

import pytest

caching = pytest.importorskip("numba.core.caching")
from bondem.kernel_cache import KeyedDataFile  # noqa: E402

KEYS = {("hertz", "walls"): b"hertz machine code", ("linear", "periodic"): b"linear code"}


def _race(cls, folder, order):
    """Two writers that read the index before either wrote (a stale, empty view), their
    index and data writes interleaved in ``order``; returns what each key loads after."""
    folder.mkdir()
    writers = {k: cls(str(folder), "kernel", ("stamp",)) for k in KEYS}
    steps = []
    for key, w in writers.items():
        w._load_index = dict  # the view read before the other wrote
        name = w.data_name(key) if isinstance(w, KeyedDataFile) else w._data_name(1)
        steps.append(("index", key, w, name))
        steps.append(("data", key, w, name))
    for i in order:
        kind, key, w, name = steps[i]
        if kind == "data":
            w._save_data(name, KEYS[key])
        elif isinstance(w, KeyedDataFile):
            w.save(key, KEYS[key])
        else:
            w._save_index({key: name})
    reader = cls(str(folder), "kernel", ("stamp",))
    return {k: reader.load(k) for k in KEYS}


def _orders():
    """Interleavings in which each writer writes its index entry before its data (numba's
    order), the two writers' steps mixed."""
    for perm in itertools.permutations(range(4)):
        if perm.index(0) < perm.index(1) and perm.index(2) < perm.index(3):
            yield perm


def test_numbered_data_files_can_give_a_key_another_kernel(tmp_path):
    """The hazard, shown on numba's own scheme: some interleaving maps a key to the other
    writer's code."""
    wrong = False
    for n, order in enumerate(_orders()):
        loaded = _race(caching.IndexDataCacheFile, tmp_path / f"numbered{n}", order)
        wrong |= any(v is not None and v != KEYS[k] for k, v in loaded.items())
    assert wrong


def test_digest_named_data_files_never_give_a_key_another_kernel(tmp_path):
    """With data files named by the key's digest, every interleaving loads each key's own
    code, or nothing (an entry lost to the race is compiled again)."""
    for n, order in enumerate(_orders()):
        loaded = _race(KeyedDataFile, tmp_path / f"keyed{n}", order)
        for k, v in loaded.items():
            assert v is None or v == KEYS[k], (order, k)


def test_every_law_and_periodic_variant_of_an_engine_kernel_has_its_own_name():
    """numba names machine code by qualname and a per-process counter: two laws' closures
    of one name, compiled in two processes in the same order, get the same symbols, and a
    process that loads both binds one to the other (a Linear run after a Hertz one used
    Hertz's pair forces). ``keyed`` puts the law in the qualname."""
    from bondem.engine import KERNELS, PERIODIC_KERNELS

    names = [(d.py_func.__module__, d.py_func.__qualname__)
             for ks in (*KERNELS.values(), *PERIODIC_KERNELS.values())
             for d in vars(ks).values() if hasattr(d, "py_func")]
    assert len(names) > 6 and len(names) == len(set(names))


TOY = '''
import numpy as np
from numba import njit
from bondem.kernel_cache import keyed


def make(LAW):
    @njit(cache=True)
    def force(d, f):  # large enough for LLVM to keep it out of line: a linked-in symbol
        for i in range(d.shape[0]):
            x = d[i]
            y = 2.0 * x if LAW == 0 else x ** 1.5
            for k in range(8):
                y = y + np.sin(k * x) * 1e-300 + np.cos(k * y) * 1e-300 + np.exp(-k * x) * 1e-300
            f[i] = y
    keyed(force, LAW)

    @njit(cache=True)
    def run(d, f):
        force(d, f)
        force(d[::-1], f[::-1])
        force(d, f)
        return f[0]
    keyed(run, LAW)
    return run


RUN = {law: make(law) for law in (0, 1)}
'''


def test_two_laws_cached_by_two_processes_load_as_themselves_in_a_third(tmp_path):
    """Law 0 (2 d = 18 at d = 9) compiled by one process, law 1 (d^1.5 = 27) by another;
    a third loads both from the cache: each must compute its own law."""
    import os
    import subprocess
    import sys

    (tmp_path / "toymod.py").write_text(TOY)
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "NUMBA_NUM_THREADS": "1"}
    head = "import numpy as np; from toymod import RUN; d = np.full(4, 9.0); f = np.zeros(4)"

    def call(code: str) -> str:
        r = subprocess.run([sys.executable, "-c", f"{head}; {code}"], env=env, cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        return r.stdout.split()

    call("print(RUN[0](d, f))")
    call("print(RUN[1](d, f))")
    assert call("print(RUN[1](d, f), RUN[0](d, f))") == ["27.0", "18.0"]


def test_the_bond_kernels_are_keyed_on_the_package_sources():
    """``hot_table`` and ``mark_bonds`` compile in ``bonds.layout``'s columns (and the other
    kernels of ``bonds`` other files' code): numba's stamp of their own file would let an
    edit of the layout leave them reading old columns. Every cached kernel of ``bonds`` has
    the keyed cache, whose index key holds the digest of the sources."""
    from numba.core.registry import CPUDispatcher

    from bondem.bonds import conjugates, criteria, events, inelastic, kernel, table
    from bondem.kernel_cache import SOURCES_2D, KernelCache

    dispatchers = [d for m in (kernel, events, table, criteria, inelastic, conjugates)
                   for d in vars(m).values()
                   if isinstance(d, CPUDispatcher) and d.py_func.__module__ == m.__name__]
    names = {d.py_func.__name__ for d in dispatchers}
    assert {"hot_table", "mark_bonds", "incidence", "bond_pass", "add_bond_loads",
            "shared_part"} <= names
    for d in dispatchers:
        assert isinstance(d._cache, KernelCache), d.py_func.__name__

    class Codegen:  # what _index_key reads of numba's code generator
        @staticmethod
        def magic_tuple():
            return ("target",)

    key = table.hot_table._cache._index_key(("sig",), Codegen())
    assert SOURCES_2D in key[2]  # a 2D kernel: the digest of the files outside bondem.spheres


def _referenced(fn) -> list:
    """The objects a kernel's code names: its globals (by the names in its code objects,
    nested ones included) and its closure cells."""
    import types

    names, codes = set(), [fn.__code__]
    while codes:
        code = codes.pop()
        names.update(code.co_names)
        codes.extend(c for c in code.co_consts if isinstance(c, types.CodeType))
    out = [fn.__globals__[n] for n in names if n in fn.__globals__]
    out += [c.cell_contents for c in (fn.__closure__ or ())]
    return out


def _undigested(digest: set, planar: bool = False) -> list[str]:
    """What the keyed kernels compile in (followed through their calls) from files that are
    not in ``digest`` (``planar``: the kernels outside ``bondem.spheres`` only)."""
    import importlib
    import inspect
    import pkgutil
    import sys
    from pathlib import Path

    from numba.core.registry import CPUDispatcher

    import bondem
    from bondem import kernel_cache
    from bondem.engine import KERNELS, PERIODIC_KERNELS

    for info in pkgutil.walk_packages(bondem.__path__, "bondem."):
        if not info.name.startswith("bondem.campaign"):  # no kernel there (and Dask)
            importlib.import_module(info.name)
    keyed = [d for name, m in list(sys.modules.items()) if name.startswith("bondem")
             for d in vars(m).values()
             if isinstance(d, CPUDispatcher) and isinstance(d._cache, kernel_cache.KernelCache)]
    keyed += [d for table in (KERNELS, PERIODIC_KERNELS) for ns in table.values()
              for d in vars(ns).values() if isinstance(d, CPUDispatcher)]
    if planar:
        keyed = [d for d in keyed if not d.py_func.__module__.startswith("bondem.spheres")]
    assert len(keyed) > 20  # the engine's, the bonds', the measures', the cell's
    missing, seen, todo = [], set(), [d.py_func for d in keyed]
    while todo:
        fn = todo.pop()
        if fn in seen:
            continue
        seen.add(fn)
        path = Path(inspect.getfile(fn)).resolve()
        if "bondem" not in path.parts:
            continue
        if path not in digest:
            missing.append(f"{fn.__qualname__} ({path.name})")
        for obj in _referenced(fn):
            if isinstance(obj, CPUDispatcher):
                todo.append(obj.py_func)
            elif (inspect.ismodule(obj) and obj.__name__.startswith("bondem")
                  and Path(obj.__file__).resolve() not in digest):
                missing.append(f"{fn.__qualname__} reads {obj.__name__}")
    return missing


def test_every_file_a_keyed_kernel_compiles_in_is_in_the_digest():
    """The digest (``kernel_cache.sources()``) is derived from the imports, not listed by
    hand (issue 29, point 4): every keyed kernel of the package (the engine's with the
    contact laws' closures, the bonds', the measures', the cell's), every kernel it calls
    and every module it reads (``layout`` as ``L``...) come from files of the digest,
    followed through the calls. A module left out (as one moved behind a shim at its old
    path would be, in a hand-written list) is found: the check is shown to fail without
    the cell's file."""
    from pathlib import Path

    from bondem import kernel_cache

    digest = set(kernel_cache.sources())
    assert _undigested(digest) == []
    cell = Path(kernel_cache.__file__).resolve().parent / "periodic_cell" / "cell.py"
    assert any("cell" in m for m in _undigested(digest - {cell}))


def test_the_2d_kernels_key_holds_no_3d_file():
    """The kernels outside ``bondem.spheres`` are keyed on ``SOURCES_2D``, the digest of the
    files they compile in without the 3D package's (an edit of a 3D file must not recompile
    every 2D kernel): every file they compile in is in it, followed through their calls, and
    none of it is a file of ``spheres``; the 3D kernels are keyed on the whole digest."""
    from bondem import kernel_cache
    from bondem.spheres import forces

    planar = set(kernel_cache.sources(spheres=False))
    assert not [p for p in planar if "spheres" in p.parts]
    assert _undigested(planar, planar=True) == []
    assert planar < set(kernel_cache.sources())
    assert kernel_cache.digest_of(forces.__name__) == kernel_cache.SOURCES
    assert kernel_cache.digest_of("bondem.engine.step") == kernel_cache.SOURCES_2D
    assert kernel_cache.SOURCES != kernel_cache.SOURCES_2D
