"""Paths read back from files are data: a name taken from a checkpoint, a ``case.json``, a
packing file or a results table names a file *inside* its folder, never a path.

``plain_name`` refuses anything but a plain file name (no separator, no ``..``, no NUL, not
absolute, not empty); ``inside`` resolves a path and refuses it unless it lies in the
folder (symbolic links resolved: a link out of the folder is refused too).
"""

from __future__ import annotations

import os
from pathlib import Path

from ..validation import BondemInputError


def plain_name(name: object, what: str) -> str:
    """``name`` if it is a plain file name (the module's text); else ``BondemInputError``
    naming ``what`` (where the name was read, e.g. ``"checkpoint: extra['pvd'][3]"``)."""
    if (not isinstance(name, str) or not name or name in (".", "..") or "\x00" in name
            or "/" in name or "\\" in name or os.sep in name
            or (os.altsep is not None and os.altsep in name)):
        raise BondemInputError(f"{what}: {name!r} is not a plain file name (a name read back "
                               "from a file must name a file inside its folder)")
    return name


def inside(folder: str | os.PathLike, path: str | os.PathLike, what: str) -> Path:
    """``path`` (relative to ``folder`` unless absolute), resolved, if it lies inside the
    resolved ``folder``; else ``BondemInputError`` naming ``what``."""
    root = Path(folder).resolve()
    p = Path(path)
    target = (p if p.is_absolute() else Path(folder) / p).resolve()
    if target != root and root not in target.parents:
        raise BondemInputError(f"{what}: {os.fspath(path)!r} leads to {target}, outside "
                               f"{root}; refused")
    return target


def no_link_out(folder: str | os.PathLike, sub: str | os.PathLike, what: str) -> Path:
    """``folder / sub``, refused when it is a symbolic link, or resolves outside ``folder``
    (a ``vtk/`` or case folder that a link points elsewhere)."""
    p = Path(folder) / sub
    if p.is_symlink():
        raise BondemInputError(f"{what}: {p} is a symbolic link ({os.readlink(p)!r}); "
                               "bondem writes only into real folders inside its output")
    return inside(folder, sub, what)
