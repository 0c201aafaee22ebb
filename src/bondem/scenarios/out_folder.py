"""The output folder of a run: one process at a time, and cleared (``bondem run --force``)
of exactly what bondem wrote there.

* **Lock**: ``run_lock(out)`` holds ``fcntl.flock`` on ``out/.bondem-run.lock``
  (``bondem.io.lock``: released by the kernel when the process dies, so never stale) for
  the whole of ``bondem run`` (the clearing included), ``bondem resume`` and
  ``runner.run``; a second process on the folder is refused (``BondemInputError``: exit 2).
  A campaign's case lock (``.lock``) is another file: the two nest.
* **Manifest**: a run lists every file it writes in ``out/.bondem-manifest.json``
  (``bondem.io.atomic.recording``). ``--force`` removes the files listed there (each name
  checked: plain names, inside the folder, through no symbolic link), the temporaries of
  interrupted atomic writes (``.NAME.~bondem-XXXXXXXX.tmp``) and the folders left empty
  (the manifest is left, listing nothing), and nothing else: whatever else is in the
  folder (a user's notes, ``vtk/my_model.vtu``) is kept and named in a warning on stderr.
  A folder from a bondem without manifests: the names ``OUTPUTS`` at the top and, in
  ``vtk/``, only bondem's frame names (``particles_000012.vtu``, ``sample_particles.pvd``,
  ``initial_positions.npy``...), with a warning that says so.
* **Frames**: the frame names a checkpoint's run state lists (``extra["pvd"]``) are checked
  on restore (``frames``): plain frame names only, so thinning never deletes outside
  ``vtk/``; and ``vtk/`` must be a real folder inside ``out`` (``vtk_folder``).
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..io.atomic import MANIFEST, read_manifest, stale_temporaries, write_json
from ..io.lock import locked
from ..io.paths import inside, no_link_out, plain_name
from ..validation import BondemInputError
from . import preparation as P
from . import report
from .indentation import figures as indentation_figures

CHECKPOINT = "checkpoint.npz"
LOCK = ".bondem-run.lock"  # the run lock (a campaign's case lock is ".lock")
VTK = "vtk"
# what a run writes in its folder: the names --force clears in a folder without manifest
OUTPUTS = ("scenario.json", "history.csv", "breaks.csv", "columns.json", "summary.json",
           "run.log", CHECKPOINT, *(f"{f}.{x}" for f in dict.fromkeys((*report.FIGURES,
                                                        *indentation_figures.FIGURES))
                                    for x in ("png", "pdf")),
           VTK)
# bondem's names in vtk/ (io.vtk.write_frame, runner._vtk): a folder without manifest
_VTK_NAMES = re.compile(r"^(?:(?:particles|bonds|contacts|walls|bodies|cell)_\d+\.vtu"
                        r"|sample_(?:particles|bonds|contacts|walls|bodies|cell)\.pvd"
                        r"|initial_positions\.npy)$")
_FRAME = re.compile(r"^(?P<kind>[A-Za-z]+)_(?P<index>\d+)\.vtu$")  # as io.vtk's


def _count(x: object, least: int) -> bool:
    return type(x) is int and x >= least


@contextmanager
def run_lock(out: str | Path) -> Iterator[Path]:
    """Hold the run lock of folder ``out`` (created if needed) for the block; yields
    ``out``. Raises ``BondemInputError`` when another process (or thread) holds it or a
    file is in the way; ``OSError`` when the folder cannot be created or written (an I/O
    fault of the run: ``prepare_out`` checks a new run's folder first, as bad input)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise BondemInputError(f"--out {out}: a file is in the way; give a folder")
    with locked(out, LOCK) as ok:
        if not ok:
            raise BondemInputError(
                f"--out {out}: another bondem process is running in this folder (it holds "
                f"{out / LOCK}); wait for it to end, or give another folder")
        yield out


def _writable(out: Path) -> None:
    """A folder bondem can create and write, else ``BondemInputError``."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".bondem-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise BondemInputError(f"--out {out}: cannot create or write the folder "
                               f"({e.strerror or e})") from None


def vtk_folder(out: str | Path) -> Path:
    """``out/vtk``, refused (``BondemInputError``) when it is a symbolic link or leads out
    of ``out``."""
    no_link_out(out, VTK, f"--out {out}: {VTK}/")
    return Path(out) / VTK


def frames(pvd: object, what: str) -> list[list]:
    """The frame list of a run state (``[[step, time, [file names], period], ...]``), each
    file name checked to be a plain frame name (``particles_000003.vtu``); else
    ``BondemInputError`` naming ``what`` and the entry."""
    if not isinstance(pvd, list):
        raise BondemInputError(f"{what}: {type(pvd).__name__}, expected a list of frames")
    for i, e in enumerate(pvd):
        if not (isinstance(e, list) and 3 <= len(e) <= 4 and _count(e[0], 0)
                and type(e[1]) in (int, float) and isinstance(e[2], list) and e[2]
                and (len(e) == 3 or _count(e[3], 1))):
            raise BondemInputError(f"{what}[{i}]={e!r:.200}: expected [step, time, [file "
                                   "names], period]")
        for k, name in enumerate(e[2]):
            plain_name(name, f"{what}[{i}][2][{k}]")
            if not _FRAME.match(name):
                raise BondemInputError(f"{what}[{i}][2][{k}]={name!r}: not a frame name "
                                       "(KIND_NUMBER.vtu)")
    return pvd


def prepare_out(out: str | Path, force: bool = False) -> list[str]:
    """Check the output folder of a new run: refuse a file in the way, a folder that cannot
    be created or written, another process running in it, and a non-empty folder unless
    ``force``, which removes what an earlier run wrote (its manifest's files, the module's
    text) under the run lock. Returns the names (relative to ``out``) of what is left
    there, also named in a warning on stderr. Raises ``BondemInputError``."""
    out = Path(out)
    _refuse(out, force)
    _writable(out)
    with run_lock(out):
        if not _entries(out):
            return []
        if not force:
            raise _not_empty(out)
        return _clear(out)


@contextmanager
def prepared(out: str | Path, force: bool = False) -> Iterator[list[str]]:
    """``prepare_out(out, force)``, then the run lock held on for the block (the run that
    follows: no other process gets in between); yields what ``prepare_out`` kept."""
    out = Path(out)
    _refuse(out, force)
    _writable(out)
    with run_lock(out):
        yield prepare_out(out, force)


def _refuse(out: Path, force: bool) -> None:
    """The checks before the lock (so a refused folder does not get a lock file)."""
    if out.exists() and not out.is_dir():
        raise BondemInputError(f"--out {out}: a file is in the way; give a folder")
    if not force and _entries(out):
        raise _not_empty(out)


def _entries(out: Path) -> list[Path]:
    return [p for p in out.iterdir() if p.name != LOCK] if out.is_dir() else []


def _not_empty(out: Path) -> BondemInputError:
    return BondemInputError(
        f"--out {out}: the folder is not empty (an earlier run?); give a new or empty "
        "folder, `bondem resume` to continue that run, or --force to clear its outputs")


def _clear(out: Path) -> list[str]:
    """Remove what bondem wrote in ``out`` (the run lock is held); returns what is kept."""
    try:
        names = read_manifest(out)
    except ValueError as e:
        raise BondemInputError(f"--force: {e}: it cannot say which files bondem wrote; "
                               "clear the folder yourself or give another --out") from None
    legacy = names is None
    if legacy:  # an older bondem: its known names, and only bondem's frames in vtk/
        names = [n for n in OUTPUTS + P.OUTPUTS if n != VTK and (out / n).is_file()]
        if (out / VTK).is_dir() and not (out / VTK).is_symlink():
            names += [f"{VTK}/{p.name}" for p in sorted((out / VTK).iterdir())
                      if _VTK_NAMES.match(p.name)]
    paths = [_listed(out, n, f"{out / MANIFEST}: files[{i}]") for i, n in enumerate(names)]
    folders = {p.parent for p in paths} | {out} | ({out / VTK} if legacy else set())
    folders = {f for f in folders if f.is_dir() and not f.is_symlink()}
    for p in paths + [t for f in sorted(folders) for t in stale_temporaries(f)]:
        if p.is_symlink() or p.is_file():  # a folder at a listed name is not bondem's
            p.unlink()
    write_json(out / MANIFEST, {"files": []})  # nothing of bondem's left: none to clear
    for f in sorted(folders - {out}, key=lambda f: -len(f.parts)):
        if not any(f.iterdir()):
            f.rmdir()
    kept = _left(out)
    if legacy:
        print(f"bondem: warning: --force: {out} has no {MANIFEST} (a run of an older "
              f"bondem?): removed the outputs bondem names ({', '.join(OUTPUTS)}; in "
              f"{VTK}/ only its frame files)", file=sys.stderr)
    if kept:
        more = f" and {len(kept) - 20} more" if len(kept) > 20 else ""
        print(f"bondem: warning: --force kept {len(kept)} entries in {out} that bondem did "
              f"not write: {', '.join(kept[:20])}{more}", file=sys.stderr)
    return kept


def _listed(out: Path, name: str, what: str) -> Path:
    """``out / name`` for a manifest entry (``a/b``: plain names), its folder a real one
    inside ``out`` (no symbolic link on the way)."""
    parts = name.split("/") if isinstance(name, str) else [name]
    for part in parts:
        plain_name(part, what)
    for k in range(1, len(parts)):
        no_link_out(out, "/".join(parts[:k]), what)
    inside(out, "/".join(parts[:-1]) or ".", what)
    return out.joinpath(*parts)


def _left(out: Path) -> list[str]:
    """Everything under ``out`` but the run lock and the manifest: files, links, empty
    folders."""
    left = []
    for root, dirs, files in os.walk(out):
        rel = Path(root).relative_to(out)
        for d in list(dirs):
            if (Path(root) / d).is_symlink():
                files.append(d)
                dirs.remove(d)
        left += [n for n in ((rel / f).as_posix() for f in files)
                 if n not in (LOCK, MANIFEST)]
        if not dirs and not files and root != str(out):
            left.append(rel.as_posix() + "/")
    return sorted(left)
