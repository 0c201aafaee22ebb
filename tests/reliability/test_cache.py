"""numba's disk cache shared by several processes (``bondem.engine.cache``): a race between
two writers may lose an entry, but never maps one kernel's key to another's machine code
(which once made every later Hertz run between walls load a periodic Linear kernel)."""

from __future__ import annotations

import itertools

import pytest

caching = pytest.importorskip("numba.core.caching")
from bondem.engine.cache import KeyedDataFile  # noqa: E402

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
