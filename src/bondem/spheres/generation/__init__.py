"""3D samples: polydisperse sphere packings compacted isotropically, and carved specimens.

The method is the 2D one (``bondem.generation``) in 3D: the radii drawn from a size
distribution (``radii``, the 2D function: uniform, lognormal or a list), placed at random
without overlap at radii reduced to a solid fraction of 0.25 (random sequential addition on
a cell grid, the kernel shared with 2D, seeded and deterministic), then grown together
inside six fixed plane walls, servo-controlled to a target mean wall pressure or porosity
(the stage shared with 2D, ``generation.servo``), with a friction coefficient of its own
during compaction; finally rescaled so that the radii are exactly the requested ones. The
run shows a progress bar, writes checkpoints it can be resumed from (bitwise the same
packing), honours the thread count (bitwise the same packing for any), and the packing is
checked before it is returned (``check``: porosity in (0, 1), largest overlap at most 5 % of
the smaller radius, unbalanced force ratio at most 1e-2). Cylinders and prisms for the lab
tests are carved out of a compacted box (``carve_cylinder``, ``carve_prism``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...contact.model import ContactModel, Linear
from ...generation import radii
from ...generation.driver import check_packing, drive
from ...generation.placement import TRIES_PER_PARTICLE, place
from ...validation import BondemInputError, finite_array, integer, positive
from .compaction import INITIAL_FRACTION, STAGE_STEPS, SphereCompaction, SpherePacking

__all__ = ["SphereCompaction", "SpherePacking", "carve_cylinder", "carve_prism", "check",
           "compact", "dense_box", "place_random", "radii", "resume", "sphere_compaction"]

PACKING_FRACTION_GUESS = 0.55  # frictionless spheres jammed between walls a few diameters
# apart (bulk 0.64): sets the count so that the final rescaling is near 1


def _box(box) -> tuple[float, ...]:
    b = tuple(float(v) for v in finite_array("box", [box], (6,))[0])
    if not (b[0] < b[1] and b[2] < b[3] and b[4] < b[5]):
        raise BondemInputError(f"box={box!r}: expected (xmin, xmax, ymin, ymax, zmin, zmax) "
                               "with each min < max [m]")
    return b


def place_random(r: np.ndarray, box, rng: np.random.Generator) -> np.ndarray:
    """Centres [m] (n, 3) of spheres of radii ``r`` [m] placed at random without overlap in
    ``box`` = (xmin, xmax, ymin, ymax, zmin, zmax) [m], largest first (the random
    sequential addition shared with 2D, ``generation.placement``). Raises if they do not
    fit (random addition of spheres jams near a solid fraction of 0.38).

    Parameters
    ----------
    r : numpy.ndarray
        Radii [m], shape (n,).
    box : tuple of float
        (xmin, xmax, ymin, ymax, zmin, zmax) [m].
    rng : numpy.random.Generator
        The random generator.

    Returns
    -------
    numpy.ndarray
        Centres [m], shape (n, 3), in the order of ``r``.
    """
    b = _box(box)
    r = np.asarray(r, float)
    x, failed = place(r, b[0::2], b[1::2], rng)
    if failed >= 0:
        frac = float(np.sum(4.0 / 3.0 * np.pi * r**3)) / (
            (b[1] - b[0]) * (b[3] - b[2]) * (b[5] - b[4]))
        raise BondemInputError(f"place_random: no room for sphere {failed} after "
                               f"{TRIES_PER_PARTICLE} tries (solid fraction {frac:.3f}; "
                               "random placement of spheres needs well below 0.38)")
    return x


def sphere_compaction(r: np.ndarray, box, contact: ContactModel, density: float,
                      pressure: float, rng: np.random.Generator, **kw) -> SphereCompaction:
    """The process of ``compact`` (same arguments but the run's), the spheres placed at
    random at radii reduced to a solid fraction of INITIAL_FRACTION, not yet advanced."""
    b = _box(box)
    r = np.asarray(r, float)
    if r.ndim != 1 or r.size == 0 or not np.isfinite(r).all() or (r <= 0).any():
        raise BondemInputError("r: expected a non-empty 1D array of radii > 0 [m]")
    solid = float(np.sum(4.0 / 3.0 * np.pi * r**3))
    volume = (b[1] - b[0]) * (b[3] - b[2]) * (b[5] - b[4])
    s0 = (INITIAL_FRACTION * volume / solid) ** (1.0 / 3.0)
    return SphereCompaction(place_random(s0 * r, b, rng), s0, r, b, contact, density,
                            pressure, **kw)


def compact(r: np.ndarray, box, contact: ContactModel, density: float, pressure: float,
            rng: np.random.Generator, friction: float = 0.0, tolerance: float = 0.02,
            stage_steps: int = STAGE_STEPS, max_stages: int = 2000,
            local_damping: float = 0.7, porosity: float | None = None,
            threads: int | None = None, progress: bool = False, checkpoint=None,
            checkpoint_every: int | None = None) -> SpherePacking:
    """Isotropic compaction of spheres of radii ``r`` [m] in ``box`` to a mean wall
    ``pressure`` [Pa] (or, with ``porosity``, until the porosity of the box falls to that
    value), then checked (``check``). The method is the module's; each stage of
    ``stage_steps`` steps multiplies every radius by one factor chosen by the servo, and
    the compaction stops when the pressure is within ``tolerance`` of the target and the
    unbalanced-force ratio is below 1e-2.

    Parameters
    ----------
    r : numpy.ndarray
        Final radii [m], shape (n,).
    box : tuple of float
        The walls' box (xmin, xmax, ymin, ymax, zmin, zmax) [m].
    contact : ContactModel
        The contact law (copied; its friction replaced by ``friction``).
    density : float
        Particle density [kg/m³], > 0.
    pressure : float
        Target mean wall pressure [Pa], > 0.
    rng : numpy.random.Generator
        The random generator of the placement.
    friction : float, optional
        Friction coefficient during compaction [-], >= 0 (walls included); default 0.
    tolerance : float, optional
        Relative pressure tolerance [-], in [1e-6, 0.5]; default 0.02.
    stage_steps : int, optional
        Steps per growth stage, >= 1; default 200.
    max_stages : int, optional
        Stages before giving up (an error), >= 1; default 2000.
    local_damping : float, optional
        Cundall local damping [-], in [0, 1); default 0.7.
    porosity : float, optional
        Target porosity [-], in (0, 0.75), instead of the pressure; default None.
    threads : int, optional
        Threads of the run (the packing is bitwise the same for any); default bondem's.
    progress : bool, optional
        Show a progress bar (stages, pressure against target) on stderr; default False.
    checkpoint : str or Path, optional
        A checkpoint file written every ``checkpoint_every`` steps (``resume`` continues
        from it); default none.
    checkpoint_every : int, optional
        Steps between checkpoints, >= 1; default every 10 stages.

    Returns
    -------
    SpherePacking
        The compacted, checked packing.
    """
    proc = sphere_compaction(r, box, contact, density, pressure, rng, friction=friction,
                             tolerance=tolerance, stage_steps=stage_steps,
                             max_stages=max_stages, local_damping=local_damping,
                             porosity=porosity, threads=threads)
    return _run(proc, progress, checkpoint, checkpoint_every)


def _run(proc: SphereCompaction, progress: bool, path, every: int | None) -> SpherePacking:
    if path is not None:
        path = Path(path)
        every = (10 * proc.p["stage_steps"] if every is None
                 else integer("checkpoint_every", every, 1))
    drive(proc, progress=progress, every=every,
          save=None if path is None else (lambda p: p.save(path)))
    packing = proc.packing()
    check(packing)
    return packing


def resume(path, progress: bool = False, checkpoint_every: int | None = None
           ) -> SpherePacking:
    """Continue a compaction from its checkpoint ``path`` (written by ``compact`` with
    ``checkpoint=``), saving on to it: the packing is bitwise the one the compaction
    would have given unstopped.

    Parameters
    ----------
    path : str or Path
        The checkpoint file.
    progress : bool, optional
        Show a progress bar; default False.
    checkpoint_every : int, optional
        Steps between checkpoints; default every 10 stages.

    Returns
    -------
    SpherePacking
        The compacted, checked packing.
    """
    return _run(SphereCompaction.load(path), progress, path, checkpoint_every)


def check(packing: SpherePacking) -> None:
    """Refuse a packing that is not a sample (``generation.driver.check_packing``: porosity
    in (0, 1), largest overlap at most 5 % of the smaller radius, unbalanced force ratio at
    most 1e-2).

    Parameters
    ----------
    packing : SpherePacking
        The packing (its porosity [-], largest overlap [-] and unbalanced ratio [-]).
    """
    check_packing(packing, "spheres", "the contact stiffness is too low for the target "
                  "pressure: raise the stiffness (kn, or young for Hertz) or lower the "
                  "pressure")


def dense_box(size, distribution: str, rng: np.random.Generator,
              contact: ContactModel | None = None, density: float = 2500.0,
              pressure: float = 1e5, friction: float = 0.0, porosity: float | None = None,
              threads: int | None = None, progress: bool = False, **radii_kw
              ) -> SpherePacking:
    """A dense packing filling a box of ``size`` (lx, ly, lz) [m] at the origin, compacted to
    ``pressure`` [Pa] (or ``porosity``); the number of spheres follows from a packing
    fraction of 0.55; ``radii_kw``: the parameters of ``radii``.

    Parameters
    ----------
    size : tuple of float
        The box's sides (lx, ly, lz) [m], each > 0.
    distribution : str
        The size distribution (``radii``: "uniform", "lognormal" or "list").
    rng : numpy.random.Generator
        The random generator.
    contact : ContactModel, optional
        The contact law; default ``Linear(kn=1e4, damping_ratio=0.3)``.
    density : float, optional
        Particle density [kg/m³]; default 2500.
    pressure : float, optional
        Target wall pressure [Pa]; default 1e5.
    friction : float, optional
        Friction coefficient during compaction [-]; default 0.
    porosity : float, optional
        Target porosity [-] instead of the pressure.
    threads : int, optional
        Threads of the run; default bondem's.
    progress : bool, optional
        Show a progress bar; default False.
    **radii_kw : dict
        ``rmin``, ``rmax``, ``median``, ``sigma`` [m or -] or ``values`` [m] of ``radii``.

    Returns
    -------
    SpherePacking
        The compacted, checked packing.
    """
    s = finite_array("size", [size], (3,))[0]
    if (s <= 0).any():
        raise BondemInputError(f"size={size!r}: each side must be > 0 [m]")
    sample = radii(20_000, distribution, np.random.default_rng(0), **radii_kw)
    n = int(round(PACKING_FRACTION_GUESS * float(np.prod(s))
                  / float(np.mean(4.0 / 3.0 * np.pi * sample**3))))
    if n < 2:
        raise BondemInputError(f"size={size!r}: fewer than two spheres of this size "
                               "distribution fit")
    r = radii(n, distribution, rng, **radii_kw)
    return compact(r, (0.0, s[0], 0.0, s[1], 0.0, s[2]),
                   contact or Linear(kn=1e4, damping_ratio=0.3), density, pressure, rng,
                   friction=friction, porosity=porosity, threads=threads, progress=progress)


# ---------------------------------------------------------------------- carving
def _carved(packing: SpherePacking, keep: np.ndarray, box: tuple[float, ...],
            shape: dict) -> SpherePacking:
    """The spheres ``keep`` of ``packing``: porosity and coordination not recomputed (NaN:
    a carved specimen has free faces), ``info["shape"]`` the carving."""
    return SpherePacking(x=packing.x[keep], radius=packing.radius[keep], box=box,
                         pressure=packing.pressure, porosity=math.nan, coordination=math.nan,
                         stages=packing.stages, steps=packing.steps,
                         info=dict(packing.info, shape=shape))


def carve_cylinder(packing: SpherePacking, diameter: float | None = None,
                   height: float | None = None, center=None, whole: bool = True
                   ) -> SpherePacking:
    """The spheres of ``packing`` inside a cylinder of axis z (a triaxial specimen):
    ``whole`` spheres only (centre distance to the axis + R <= D/2 and z ± R within the
    height), or with ``whole=False`` the spheres whose centres lie inside.

    Parameters
    ----------
    packing : SpherePacking
        The packing to carve (centres and radii [m]).
    diameter : float, optional
        D [m], > 0; default the box's smaller horizontal side.
    height : float, optional
        H [m], > 0; default the box's height.
    center : tuple of float, optional
        The centre (x, y, z) of the cylinder [m]; default the box's centre.
    whole : bool, optional
        Keep only spheres wholly inside (default), else those whose centre is inside.

    Returns
    -------
    SpherePacking
        The carved packing; its ``box`` bounds the cylinder.
    """
    b = packing.box
    c = (np.array([(b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2])
         if center is None else finite_array("center", [center], (3,))[0])
    d = min(b[1] - b[0], b[3] - b[2]) if diameter is None else positive("diameter", diameter)
    h = b[5] - b[4] if height is None else positive("height", height)
    rel = packing.x - c
    margin = packing.radius if whole else 0.0
    keep = (np.hypot(rel[:, 0], rel[:, 1]) + margin <= d / 2)
    keep &= np.abs(rel[:, 2]) + margin <= h / 2
    box = (c[0] - d / 2, c[0] + d / 2, c[1] - d / 2, c[1] + d / 2, c[2] - h / 2, c[2] + h / 2)
    return _carved(packing, keep, tuple(float(v) for v in box),
                   {"kind": "cylinder", "diameter": float(d), "height": float(h),
                    "center": [float(v) for v in c]})


def carve_prism(packing: SpherePacking, box, whole: bool = True) -> SpherePacking:
    """The spheres of ``packing`` inside the rectangular prism ``box`` = (xmin, xmax, ymin,
    ymax, zmin, zmax) [m]: ``whole`` spheres only (x ± R inside on every axis), or with
    ``whole=False`` those whose centres lie inside.

    Parameters
    ----------
    packing : SpherePacking
        The packing to carve (centres and radii [m]).
    box : tuple of float
        The prism (xmin, xmax, ymin, ymax, zmin, zmax) [m].
    whole : bool, optional
        Keep only spheres wholly inside (default), else those whose centre is inside.

    Returns
    -------
    SpherePacking
        The carved packing; its ``box`` is the prism.
    """
    b = _box(box)
    lo, hi = np.array(b[0::2]), np.array(b[1::2])
    m = packing.radius[:, None] if whole else 0.0
    keep = ((packing.x - m >= lo) & (packing.x + m <= hi)).all(axis=1)
    return _carved(packing, keep, b, {"kind": "prism", "box": list(b)})
