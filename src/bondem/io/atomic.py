"""Atomic file writes. Every file bondem writes goes through here: write to a temporary file
in the same folder, fsync, then rename over the target (and fsync the folder), so a killed run
never leaves a corrupt or half-written file: the target is the old file or the new one."""

from __future__ import annotations

import io
import json
import math
import os
import re
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

import numpy as np


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _fsync_folder(folder: Path) -> None:
    """Make the rename durable (POSIX); a no-op where folders cannot be opened (Windows)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path`` for a writer that takes a file name (meshio);
    on success it is fsynced and renamed over ``path``; on any exception it is removed and
    ``path`` is left as it was."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    tmp = Path(tmp)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # the permissions of a normally created file
        yield tmp
        fd = os.open(tmp, os.O_RDWR)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_folder(path.parent)


@contextmanager
def atomic_file(path: str | os.PathLike) -> Iterator[BinaryIO]:
    """Yield a binary file open for writing that replaces ``path`` atomically when the block
    ends without an exception (flushed and fsynced first); on an exception ``path`` is left
    as it was and the temporary file is removed."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_folder(path.parent)


def atomic_write(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_file(path) as f:
        f.write(data)


# the temporary names of atomic_file / atomic_path: "." + target name + "." + mkstemp's
# 8 random characters + suffix (".tmp", or the suffix given to atomic_path)
_TEMPORARY = re.compile(r"^\.(?P<target>.+)\.[a-z0-9_]{8}(?P<suffix>\.[A-Za-z0-9]+)$")


def stale_temporaries(folder: str | os.PathLike) -> list[Path]:
    """Temporary files of atomic writes in ``folder`` that were never renamed: a process
    killed outright (``kill -9``, power loss) mid-write leaves one; the target itself is
    intact (the previous version)."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.is_file() and _TEMPORARY.match(p.name))


def remove_stale_temporaries(folder: str | os.PathLike) -> list[Path]:
    """Remove ``stale_temporaries(folder)`` (call it only when no other process writes to
    ``folder``); returns what was removed."""
    stale = stale_temporaries(folder)
    for p in stale:
        p.unlink(missing_ok=True)
    return stale


__all__ = ["atomic_file", "atomic_path", "atomic_write", "remove_stale_temporaries",
           "stale_temporaries"]


def json_safe(x):
    """``x`` with NaN and ±inf as None and NumPy scalars as Python ones: strict JSON, readable
    by any parser."""
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [json_safe(v) for v in x]
    if isinstance(x, np.integer | np.bool_):
        return x.item()
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    return x


def write_json(path: str | os.PathLike, obj, indent: int = 1) -> dict:
    """Write ``json_safe(obj)`` atomically as strict JSON; returns what was written."""
    safe = json_safe(obj)
    atomic_write(path, json.dumps(safe, indent=indent, allow_nan=False).encode())
    return safe


# the least resolution of a PNG bondem writes (a figure fit for a paper) [dots per inch]
MIN_DPI = 200


def write_png(path: str | os.PathLike, fig, dpi: float = MIN_DPI, vector: str | None = "pdf",
              **savefig) -> list[Path]:
    """Save a matplotlib figure atomically as PNG at ``dpi`` (at least ``MIN_DPI``) and,
    unless ``vector`` is None, beside it as ``vector`` ("pdf" or "svg": the same name with
    that suffix), then close it. Returns the paths written."""
    import matplotlib.pyplot as plt

    path = Path(path)
    if vector not in (None, "pdf", "svg"):
        from ..validation import BondemInputError

        raise BondemInputError(f"write_png: vector={vector!r}; allowed: 'pdf', 'svg', None")
    written = []
    try:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=max(float(dpi), MIN_DPI), **savefig)
        atomic_write(path, buf.getvalue())
        written.append(path)
        if vector is not None:
            buf = io.BytesIO()  # no creation date: two runs write the same bytes
            meta = {"CreationDate": None} if vector == "pdf" else {"Date": None}
            fig.savefig(buf, format=vector, metadata=meta, **savefig)
            atomic_write(path.with_suffix(f".{vector}"), buf.getvalue())
            written.append(path.with_suffix(f".{vector}"))
    finally:
        plt.close(fig)
    return written
