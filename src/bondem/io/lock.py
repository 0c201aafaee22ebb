"""Folder locks: one process at a time in a folder (a run folder, a campaign's case).

``locked(folder, name)`` holds an exclusive ``fcntl.flock`` on the file ``name`` in
``folder`` for the block. The kernel releases it when the process dies (``kill -9``
included), so a lock is never stale and nothing has to be cleaned up; the lock file stays
(empty) in the folder. A lock held by another process, or by another thread of this one,
is not waited for unless ``wait``: the block gets ``False`` and must leave the folder alone.
The thread that holds a lock may take it again (nested blocks: the command line holds a run
folder's lock while it clears it and then runs into it, and the run takes it too).
Where ``fcntl`` is missing (not POSIX) nothing is locked and the block gets ``True``.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

_HELD: dict[tuple[str, int], int] = {}  # (lock file, thread) -> nesting depth
_GUARD = threading.Lock()


@contextmanager
def locked(folder: str | os.PathLike, name: str = ".lock", wait: bool = False
           ) -> Iterator[bool]:
    """Hold the lock ``folder / name`` (the folder is created if needed); yields ``True``
    while held, or ``False`` (holding nothing) when another process or thread holds it and
    ``wait`` is false; with ``wait`` it waits for it."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # not POSIX: no locking
        yield True
        return
    key = (os.path.realpath(folder / name), threading.get_ident())
    with _GUARD:
        depth = _HELD.get(key, 0)
        if depth:
            _HELD[key] = depth + 1
    if depth:  # this thread holds it already
        try:
            yield True
        finally:
            with _GUARD:
                _HELD[key] -= 1
        return
    fd = os.open(folder / name, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        with _GUARD:
            _HELD[key] = 1
        try:
            yield True
        finally:
            with _GUARD:
                del _HELD[key]
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


__all__ = ["locked"]
