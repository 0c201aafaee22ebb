"""The output folder of a new run: checked, and cleared of an earlier run's outputs only
with ``force`` (``bondem run --force``)."""

from __future__ import annotations

import shutil
from pathlib import Path

from ..io.atomic import stale_temporaries
from ..validation import BondemInputError
from . import preparation as P
from .runner import OUTPUTS


def prepare_out(out: str | Path, force: bool = False) -> None:
    """Check the output folder of a new run: refuse a file in the way, a folder that cannot
    be created or written, and a non-empty folder unless ``force``, which removes an earlier
    run's outputs (``OUTPUTS`` and the temporaries of interrupted writes; anything else is
    left where it is). Raises ``BondemInputError``."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise BondemInputError(f"--out {out}: a file is in the way; give a folder")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise BondemInputError(
                f"--out {out}: the folder is not empty (an earlier run?); give a new or "
                "empty folder, `bondem resume` to continue that run, or --force to clear "
                "its outputs")
        for p in stale_temporaries(out):
            p.unlink(missing_ok=True)
        for name in OUTPUTS + P.OUTPUTS:
            p = out / name
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            elif p.exists() or p.is_symlink():
                p.unlink()
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".bondem-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise BondemInputError(f"--out {out}: cannot create or write the folder "
                               f"({e.strerror or e})") from None
