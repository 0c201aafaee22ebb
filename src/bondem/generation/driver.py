"""Running a compaction process (``generation.compaction``, ``spheres.generation``) to its end
with what a user watches and relies on, for any dimension: a progress bar (tqdm, on stderr:
the stage count and the pressure against its target), checkpoints every so many steps
(the caller's writer: a killed compaction resumed from one gives bitwise the same
packing), a stop request honoured after a stage, and the checks of a packing before use
(``check_packing``: porosity in (0, 1), largest overlap, unbalanced force)."""

from __future__ import annotations

import math
import sys
from collections.abc import Callable

from ..validation import BondemInputError
from .servo import MAX_UNBALANCED

# the linear and Hertz laws' small-overlap assumption; beyond a few % of the radius the
# overlapping volumes bias the porosity and the contact geometry by as much
MAX_OVERLAP = 0.05


def pressure_text(st: dict) -> str:
    """The progress bar's postfix of a process ``status()``: p=... [Pa] (/target)."""
    if math.isnan(st["target"]):
        return f"p={st['pressure']:.3g} Pa"
    return f"p={st['pressure']:.3g}/{st['target']:.3g} Pa"


def progress_bar(proc, desc: str = "compaction"):
    """A tqdm bar of the process's units (no total: it ends when converged)."""
    from tqdm import tqdm

    return tqdm(unit=proc.unit, unit_scale=proc.unit == "step", file=sys.stderr,
                dynamic_ncols=True, desc=desc, initial=proc.status()["stage"])


def drive(proc, progress: bool = False, save: Callable[[object], None] | None = None,
          every: int | None = None, should_stop: Callable[[], bool] | None = None) -> bool:
    """Advance ``proc`` until it converges (True) or ``should_stop()`` turns true after a
    stage (False). ``save(proc)`` writes a checkpoint when the steps pass a multiple of
    ``every`` and before a stop; ``progress`` shows a bar."""
    bar = progress_bar(proc) if progress else None
    last = proc.sim.step
    try:
        while not proc.advance():
            if bar is not None:
                st = proc.status()
                bar.update(st["stage"] - bar.n)
                bar.set_postfix_str(pressure_text(st), refresh=False)
            stop = should_stop is not None and should_stop()
            if save is not None and (stop or (every and proc.sim.step // every > last // every)):
                save(proc)
                last = proc.sim.step
            if stop:
                return False
    finally:
        if bar is not None:
            bar.close()
    return True


def check_packing(packing, what: str = "particles", advice: str = "") -> None:
    """Refuse a packing that is not a sample: porosity not in (0, 1), largest overlap above
    MAX_OVERLAP of the smaller radius (``info["max_overlap"]``), unbalanced-force ratio
    above MAX_UNBALANCED (``info["unbalanced_force_ratio"]``); ``advice`` ends the message
    of the first two (the likely cause: the stiffness against the pressure).

    Parameters
    ----------
    packing : Packing
        The packing (2D or 3D) with its ``porosity`` [-] and ``info``.
    what : str, optional
        What its particles are, for the message ("disks", "spheres").
    advice : str, optional
        The likely cause and its cure, for the message.
    """
    info = packing.info
    where = f"sample preparation ({packing.n} {what} at {packing.pressure:.4g} Pa)"
    overlap = info.get("max_overlap", 0.0)
    tail = f": {advice}" if advice else ""
    if not 0.0 < packing.porosity < 1.0:
        raise BondemInputError(f"{where}: porosity {packing.porosity:.3f} is not in (0, 1): the "
                               f"{what} overlap by up to {overlap:.0%} of their radii" + tail)
    if overlap > MAX_OVERLAP:
        raise BondemInputError(f"{where}: the largest overlap is {overlap:.1%} of the smaller "
                               f"radius (at most {MAX_OVERLAP:.0%})" + tail)
    ufr = info.get("unbalanced_force_ratio", 0.0)
    if not ufr <= MAX_UNBALANCED:
        raise BondemInputError(f"{where}: unbalanced force ratio {ufr:.3g} (at most "
                               f"{MAX_UNBALANCED:g}): the packing is not in equilibrium; "
                               "raise the compaction friction or lower the pressure")
