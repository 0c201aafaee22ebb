"""Atomic file writes. Every file bondem writes goes through here: write to a temporary file
in the same folder, fsync, then rename over the target (and fsync the folder), so a killed run
never leaves a corrupt or half-written file: the target is the old file or the new one.

A temporary is named ``.{target}.~bondem-{8 random characters}{suffix}`` (``suffix``:
``.tmp``, or that given to ``atomic_path``): ``stale_temporaries`` matches that marker only,
never a user's own dot file (``.config.settings.json``).

``recording(folder)``: while the block runs, every atomic write into ``folder`` (or a folder
below it) lists the file's name, relative to ``folder``, in its manifest
``folder/.bondem-manifest.json`` (``{"files": [sorted names]}``), rewritten atomically only
when a new name appears, just before that file is first written. So the manifest names
every file bondem wrote there (``bondem run --force`` clears those, and only those); it may
name a file a kill prevented (or a thinning removed), never miss one that is there.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import tempfile
import threading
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
    register(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{MARKER}",
                               suffix=suffix)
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
    register(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{MARKER}",
                               suffix=".tmp")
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


# the temporary names of atomic_file / atomic_path: "." + target name + "." + MARKER +
# mkstemp's 8 random characters + suffix (".tmp", or the suffix given to atomic_path)
MARKER = "~bondem-"
_TEMPORARY = re.compile(r"^\.(?P<target>.+)\." + re.escape(MARKER)
                        + r"[a-z0-9_]{8}(?P<suffix>\.[A-Za-z0-9]+)$")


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


# ------------------------------------------------------------------ the manifest
MANIFEST = ".bondem-manifest.json"
_RECORDERS: dict[str, dict] = {}  # folder (absolute) -> {"names": set, "depth": int}
_GUARD = threading.RLock()  # RLock: the manifest's own write passes through register


def read_manifest(folder: str | os.PathLike) -> list[str] | None:
    """The names listed in ``folder``'s manifest (relative, ``/``-separated, as written:
    check them before use, ``bondem.io.paths``); None when there is none. Raises
    ``ValueError`` when it is there but not a manifest."""
    path = Path(folder) / MANIFEST
    try:
        doc = json.loads(path.read_bytes())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: unreadable ({e})") from None
    files = doc.get("files") if isinstance(doc, dict) else None
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise ValueError(f"{path}: not a bondem manifest (expected {{\"files\": [names]}})")
    return files


@contextmanager
def recording(folder: str | os.PathLike) -> Iterator[set[str]]:
    """List in ``folder``'s manifest every file written atomically under ``folder`` while
    the block runs (see the module's text); the names an existing manifest lists are kept
    (a resumed run adds to them). Nested blocks on one folder share one record. Yields the
    set of names (read it, do not change it)."""
    root = os.path.abspath(folder)
    with _GUARD:
        rec = _RECORDERS.get(root)
        if rec is None:
            try:
                names = set(read_manifest(root) or ())
            except ValueError:  # an unreadable manifest: rewritten at the first new name
                names = set()
            rec = _RECORDERS[root] = {"names": names, "depth": 0}
        rec["depth"] += 1
    try:
        yield rec["names"]
    finally:
        with _GUARD:
            rec["depth"] -= 1
            if not rec["depth"]:
                del _RECORDERS[root]


def register(*paths: str | os.PathLike) -> None:
    """List ``paths`` in the manifest of every folder being recorded that contains them,
    with one rewrite of each manifest (a writer of several files, as a VTK frame, names
    them all first; each atomic write registers its own file anyway)."""
    if not _RECORDERS:  # the usual case: nothing recorded, no cost
        return
    targets = [os.path.abspath(p) for p in paths]
    with _GUARD:
        for root, rec in list(_RECORDERS.items()):
            new = {Path(os.path.relpath(t, root)).as_posix() for t in targets
                   if t.startswith(root + os.sep)} - rec["names"] - {MANIFEST}
            if new:
                atomic_write(Path(root) / MANIFEST, json.dumps(
                    {"files": sorted(rec["names"] | new)}, indent=0).encode())
                rec["names"] |= new  # once the manifest names them


__all__ = ["MANIFEST", "atomic_file", "atomic_path", "atomic_write", "read_manifest",
           "recording", "register", "remove_stale_temporaries", "stale_temporaries"]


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
