"""Sample preparation: size distributions, dense packings, and bonding of a packing.

The method is the one PFC and YADE users know: random sequential placement of the disks at
reduced radii (no overlap) in a rectangle, then isotropic compaction by radius expansion
inside four fixed walls, servo-controlled to a target mean wall pressure, with a friction
coefficient of its own during compaction (low friction gives dense samples). The compacted
packing is finally rescaled as a whole so the radii are exactly the requested ones (for a
linear contact this leaves the pressure unchanged: forces and lever arms scale together).
A disk-shaped sample (Brazilian test) is carved out of a compacted square.
"""

from __future__ import annotations

import math

import numpy as np

from ..contact.model import ContactModel, Linear
from ..validation import BondemInputError, in_range, integer, positive
from .compaction import INITIAL_FRACTION, CellCompaction, Packing, WallCompaction
from .placement import TRIES_PER_PARTICLE as TRIES_PER_DISK
from .placement import place

PACKING_FRACTION_GUESS = 0.82  # dense 2D polydisperse packing: sets the number of disks


def radii(n: int, distribution: str, rng: np.random.Generator, *, rmin: float | None = None,
          rmax: float | None = None, median: float | None = None, sigma: float | None = None,
          values=None) -> np.ndarray:
    """``n`` radii [m] drawn from a size distribution.

    "uniform": R ~ U[rmin, rmax]; "lognormal": ln R ~ N(ln median, sigma²), redrawn outside
    [rmin, rmax] when given (truncated); "list": drawn with replacement from ``values``.

    Parameters
    ----------
    n : int
        Number of radii, >= 1.
    distribution : str
        "uniform", "lognormal" or "list".
    rng : numpy.random.Generator
        The random generator.
    rmin, rmax : float, optional
        Bounds of the radii [m], > 0, rmin <= rmax; required by "uniform", optional
        truncation bounds for "lognormal".
    median : float, optional
        Median radius [m], > 0, in [rmin, rmax] ("lognormal").
    sigma : float, optional
        Standard deviation of ln R [-], >= 0 ("lognormal").
    values : array_like, optional
        The radii to draw from [m], positive and finite ("list").

    Returns
    -------
    numpy.ndarray
        The radii [m], shape (n,).
    """
    n = integer("n", n, 1)
    if distribution == "uniform":
        lo, hi = positive("rmin", rmin), positive("rmax", rmax)
        if hi < lo:
            raise BondemInputError(f"rmax={rmax!r}: must be >= rmin={rmin!r}")
        return rng.uniform(lo, hi, n)
    if distribution == "lognormal":
        med, s = positive("median", median), positive("sigma", sigma, allow_zero=True)
        lo = 0.0 if rmin is None else positive("rmin", rmin)
        hi = math.inf if rmax is None else positive("rmax", rmax)
        if not lo <= med <= hi:
            raise BondemInputError(f"median={median!r}: must lie in [rmin, rmax]")
        out = np.empty(0)
        for _ in range(100):  # truncation by rejection keeps the shape inside the bounds
            r = med * np.exp(s * rng.standard_normal(2 * n))
            out = np.concatenate([out, r[(r >= lo) & (r <= hi)]])
            if out.size >= n:
                return out[:n]
        raise BondemInputError(f"rmin={rmin!r}, rmax={rmax!r}: keep almost none of the "
                               f"lognormal distribution (median {median!r}, sigma {sigma!r})")
    if distribution == "list":
        try:
            v = np.asarray(values, float).ravel()
        except (TypeError, ValueError):
            raise BondemInputError(f"values={values!r:.80}: expected a list of radii [m]"
                                   ) from None
        if v.size == 0 or not np.isfinite(v).all() or (v <= 0).any():
            raise BondemInputError(f"values={values!r}: need positive finite radii")
        return rng.choice(v, n)
    raise BondemInputError(f"distribution={distribution!r}: allowed 'uniform', 'lognormal', "
                           "'list'")


def mean_disk_area(distribution: str, **kw) -> float:
    """Expected π R² [m²] of the distribution (estimated from a fixed large draw)."""
    r = radii(20_000, distribution, np.random.default_rng(0), **kw)
    return float(np.mean(np.pi * r**2))


def place_random(r: np.ndarray, box, rng: np.random.Generator) -> np.ndarray:
    """Centres [m] for disks of radii ``r`` placed at random without overlap in ``box`` =
    (xmin, xmax, ymin, ymax), largest first. Raises if the disks do not fit.

    Parameters
    ----------
    r : numpy.ndarray
        Radii [m], shape (n,).
    box : tuple of float
        The rectangle (xmin, xmax, ymin, ymax) [m].
    rng : numpy.random.Generator
        The random generator.

    Returns
    -------
    numpy.ndarray
        The centres [m], shape (n, 2), in the order of ``r``.
    """
    box = np.asarray(box, float)
    out, failed = place(r, box[0::2], box[1::2], rng)
    if failed >= 0:
        frac = float(np.sum(np.pi * r**2) / ((box[1] - box[0]) * (box[3] - box[2])))
        raise BondemInputError(f"place_random: no room for disk {failed} after "
                               f"{TRIES_PER_DISK} tries (solid fraction {frac:.3f}; random "
                               "placement needs well below 0.5)")
    return out


def compact(r: np.ndarray, box, contact: ContactModel, density: float, pressure: float,
            rng: np.random.Generator, friction: float = 0.0, thickness: float = 1.0,
            tolerance: float = 0.02, stage_steps: int = 200, max_stages: int = 2000,
            local_damping: float = 0.7, porosity: float | None = None,
            threads: int | None = None) -> Packing:
    """Isotropic compaction of disks of radii ``r`` [m] in ``box`` to ``pressure`` [Pa]
    (or, with ``porosity``, until the porosity in the box falls to that value [-]: growth
    stops there and the packing relaxes at whatever pressure it holds).

    The disks are placed at random at radii reduced to a solid fraction of 0.40, then grown
    together (radius expansion) inside four fixed walls; each stage of ``stage_steps`` steps
    changes every radius by the same factor, chosen by a servo on the mean wall pressure
    (fast growth while loose, then a secant step towards the target, shrinking if it
    overshoots). It stops when the pressure is within ``tolerance`` of the target and the
    unbalanced-force ratio is below 1e-2. ``friction`` applies during compaction only (walls
    included); Cundall damping ``local_damping`` speeds up the relaxation. Finally the
    configuration is rescaled to the requested radii exactly. The process itself is
    ``compaction.WallCompaction`` (it can be stepped and checkpointed).

    Parameters
    ----------
    r : numpy.ndarray
        Final radii [m], shape (n,).
    box : tuple of float
        The walls' rectangle (xmin, xmax, ymin, ymax) [m], xmin < xmax and ymin < ymax.
    contact : ContactModel
        The contact law (copied; its friction replaced by ``friction``).
    density : float
        Particle density [kg/m³], > 0.
    pressure : float
        Target mean wall pressure [Pa], > 0.
    rng : numpy.random.Generator
        The random generator.
    friction : float, optional
        Friction coefficient during compaction [-], >= 0; default 0.
    thickness : float, optional
        Out-of-plane thickness t [m], > 0; default 1.
    tolerance : float, optional
        Relative pressure tolerance [-], in [1e-6, 0.5]; default 0.02.
    stage_steps : int, optional
        Steps per growth stage, >= 1; default 200.
    max_stages : int, optional
        Stages before giving up (an error), >= 1; default 2000.
    local_damping : float, optional
        Cundall local damping [-], in [0, 1); default 0.7.
    porosity : float, optional
        Target porosity [-], in (0, 0.6) instead of the pressure; default None.
    threads : int, optional
        Threads of the run; default: bondem's setting.

    Returns
    -------
    Packing
        The compacted packing.
    """
    return wall_compaction(r, box, contact, density, pressure, rng, friction=friction,
                           thickness=thickness, tolerance=tolerance, stage_steps=stage_steps,
                           max_stages=max_stages, local_damping=local_damping,
                           porosity=porosity, threads=threads).run_to_end()


def wall_compaction(r: np.ndarray, box, contact: ContactModel, density: float,
                    pressure: float, rng: np.random.Generator, **kw) -> WallCompaction:
    """The process of ``compact`` (same arguments), with the disks placed at random at
    radii reduced to a solid fraction of INITIAL_FRACTION, not yet advanced."""
    box = tuple(float(b) for b in box)
    if len(box) != 4 or not (box[0] < box[1] and box[2] < box[3]):
        raise BondemInputError(f"box={box!r}: expected (xmin, xmax, ymin, ymax) with "
                               "xmin < xmax and ymin < ymax")
    r = np.asarray(r, float)
    solid = float(np.sum(np.pi * r**2))
    area = (box[1] - box[0]) * (box[3] - box[2])
    s0 = math.sqrt(INITIAL_FRACTION * area / solid)
    return WallCompaction(place_random(s0 * r, box, rng), s0, r, box, contact, density,
                          pressure, **kw)


def dense_rectangle(width: float, height: float, distribution: str, rng: np.random.Generator,
                    contact: ContactModel | None = None, density: float = 2500.0,
                    pressure: float = 1e5, friction: float = 0.0, thickness: float = 1.0,
                    porosity: float | None = None, **size) -> Packing:
    """A dense packing filling a ``width`` × ``height`` [m] rectangle at the origin (lower
    left corner), compacted to ``pressure`` [Pa] (or to ``porosity``); ``size``: the
    parameters of ``radii``.
    The number of disks follows from a packing fraction of 0.82.

    Parameters
    ----------
    width, height : float
        The rectangle's sides [m], > 0.
    distribution : str
        The size distribution (see ``radii``).
    rng : numpy.random.Generator
        The random generator.
    contact : ContactModel, optional
        The contact law; default ``Linear(kn=1e8, damping_ratio=0.3)``.
    density : float, optional
        Particle density [kg/m³], > 0; default 2500.
    pressure : float, optional
        Target wall pressure [Pa], > 0; default 1e5.
    friction : float, optional
        Friction coefficient during compaction [-], >= 0; default 0.
    thickness : float, optional
        Out-of-plane thickness t [m], > 0; default 1.
    porosity : float, optional
        Target porosity [-] instead of the pressure (see ``compact``).
    **size : dict
        ``rmin``, ``rmax``, ``median``, ``sigma`` [m or -] or ``values`` [m] of ``radii``.
    """
    width, height = positive("width", width), positive("height", height)
    contact = contact or Linear(kn=1e8, damping_ratio=0.3)
    r = radii(_disk_count(width, height, distribution, size), distribution, rng, **size)
    return compact(r, (0.0, width, 0.0, height), contact, density, pressure, rng,
                   friction=friction, thickness=thickness, porosity=porosity)


def _disk_count(width: float, height: float, distribution: str, size: dict) -> int:
    """Disks of the size distribution that fill width × height at a packing fraction of
    PACKING_FRACTION_GUESS (at least 2)."""
    n = int(round(PACKING_FRACTION_GUESS * width * height / mean_disk_area(distribution, **size)))
    if n < 2:
        raise BondemInputError(f"width × height = {width * height:.3g} m²: fewer than two disks "
                               "of this size distribution fit")
    return n


def carve_disk(packing: Packing, diameter: float | None = None,
               flat_angle: float = 10.0) -> Packing:
    """The disks of ``packing`` whose whole area lies inside a circle of ``diameter`` [m]
    (default: the box's smaller side) centred in the box, with two flats at the top and
    bottom of half-angle ``flat_angle`` [degrees] (the flattened Brazilian disc: a platen
    then bears on several disks, not on one; 0 keeps the full circle). Porosity and
    coordination are not recomputed (NaN).

    Parameters
    ----------
    packing : Packing
        The packing to carve (centres and radii [m], its box [m]).
    diameter : float, optional
        The circle's diameter [m], > 0; default the box's smaller side.
    flat_angle : float, optional
        Half-angle of each flat [degrees], in [0, 45]; default 10.
    """
    b = packing.box
    c = np.array([(b[0] + b[1]) / 2, (b[2] + b[3]) / 2])
    d = min(b[1] - b[0], b[3] - b[2]) if diameter is None else positive("diameter", diameter)
    flat_angle = in_range("flat_angle", flat_angle, 0.0, 45.0)
    rel = packing.x - c
    keep = np.hypot(*rel.T) + packing.radius <= d / 2
    keep &= np.abs(rel[:, 1]) + packing.radius <= d / 2 * math.cos(math.radians(flat_angle))
    return Packing(x=packing.x[keep], radius=packing.radius[keep],
                   box=(c[0] - d / 2, c[0] + d / 2, c[1] - d / 2, c[1] + d / 2),
                   pressure=packing.pressure, porosity=math.nan, coordination=math.nan,
                   stages=packing.stages, steps=packing.steps, info=dict(packing.info))


def compact_periodic(r: np.ndarray, aspect: float, contact: ContactModel, density: float,
                     pressure: float, rng: np.random.Generator, friction: float = 0.0,
                     thickness: float = 1.0, tolerance: float = 0.01, every: int = 50,
                     max_steps: int = 2_000_000, local_damping: float = 0.7,
                     max_rate: float | None = None, threads: int | None = None) -> Packing:
    """Isotropic compaction of disks of radii ``r`` [m] in a periodic cell (no walls) to
    ``pressure`` [Pa]: random placement at a solid fraction of 0.40 in a rectangular cell
    of width/height ``aspect``, then the cell's stress servo shrinks it (σ_xx = σ_yy =
    -pressure, ``Simulation.cell.control``; rate cap ``max_rate`` [1/s], default the
    quasi-static limit of the target) until both stresses are within ``tolerance`` of the
    target and the unbalanced-force ratio is below 1e-2. ``friction`` applies during
    compaction only. The packing's box is the final cell (0, Lx, 0, Ly), its centres
    wrapped into it; ``info["periodic"]`` is True. The process is
    ``compaction.CellCompaction``.

    Parameters
    ----------
    r : numpy.ndarray
        Radii [m], shape (n,).
    aspect : float
        Width/height of the initial cell [-], > 0.
    contact : ContactModel
        The contact law (copied; its friction replaced by ``friction``).
    density : float
        Particle density [kg/m³], > 0.
    pressure : float
        Target isotropic pressure [Pa], > 0.
    rng : numpy.random.Generator
        The random generator.
    friction : float, optional
        Friction coefficient during compaction [-], >= 0; default 0.
    thickness : float, optional
        Out-of-plane thickness t [m], > 0; default 1.
    tolerance : float, optional
        Relative stress tolerance [-], in [1e-6, 0.5]; default 0.01.
    every : int, optional
        Steps between two servo updates of the cell; default 50.
    max_steps : int, optional
        Steps before giving up (an error), >= 1; default 2e6.
    local_damping : float, optional
        Cundall local damping [-], in [0, 1); default 0.7.
    max_rate : float, optional
        Cap of the cell's strain rate [1/s]; default the quasi-static limit.
    threads : int, optional
        Threads of the run; default: bondem's setting.
    """
    return cell_compaction(r, aspect, contact, density, pressure, rng, friction=friction,
                           thickness=thickness, tolerance=tolerance, every=every,
                           max_steps=max_steps, local_damping=local_damping,
                           max_rate=max_rate, threads=threads).run_to_end()


def cell_compaction(r: np.ndarray, aspect: float, contact: ContactModel, density: float,
                    pressure: float, rng: np.random.Generator, **kw) -> CellCompaction:
    """The process of ``compact_periodic`` (same arguments), with the disks placed at random
    at a solid fraction of INITIAL_FRACTION in the cell, not yet advanced."""
    aspect = positive("aspect", aspect)
    r = np.asarray(r, float)
    area = float(np.sum(np.pi * r**2)) / INITIAL_FRACTION
    width = math.sqrt(area * aspect)
    height = area / width
    return CellCompaction(place_random(r, (0.0, width, 0.0, height), rng), r, width, height,
                          contact, density, pressure, **kw)


def dense_cell(width: float, height: float, distribution: str, rng: np.random.Generator,
               contact: ContactModel | None = None, density: float = 2500.0,
               pressure: float = 1e5, friction: float = 0.0, thickness: float = 1.0,
               **size) -> Packing:
    """A dense periodic packing of about ``width`` × ``height`` [m] compacted to
    ``pressure`` [Pa] (``compact_periodic``; the number of disks follows from a packing
    fraction of 0.82, the final cell from the compaction); ``size``: the parameters of
    ``radii``.

    Parameters
    ----------
    width, height : float
        The cell's approximate sides [m], > 0.
    distribution : str
        The size distribution (see ``radii``).
    rng : numpy.random.Generator
        The random generator.
    contact : ContactModel, optional
        The contact law; default ``Linear(kn=1e8, damping_ratio=0.3)``.
    density : float, optional
        Particle density [kg/m³], > 0; default 2500.
    pressure : float, optional
        Target pressure [Pa], > 0; default 1e5.
    friction : float, optional
        Friction coefficient during compaction [-], >= 0; default 0.
    thickness : float, optional
        Out-of-plane thickness t [m], > 0; default 1.
    **size : dict
        ``rmin``, ``rmax``, ``median``, ``sigma`` [m or -] or ``values`` [m] of ``radii``.
    """
    width, height = positive("width", width), positive("height", height)
    contact = contact or Linear(kn=1e8, damping_ratio=0.3)
    r = radii(_disk_count(width, height, distribution, size), distribution, rng, **size)
    return compact_periodic(r, width / height, contact, density, pressure, rng,
                            friction=friction, thickness=thickness)


def weibull_factors(n: int, modulus: float, rng: np.random.Generator) -> np.ndarray:
    """Strength factors of mean 1 following a Weibull law of ``modulus`` m: w / Γ(1 + 1/m).

    Parameters
    ----------
    n : int
        Number of factors.
    modulus : float
        Weibull modulus m [-], > 0.
    rng : numpy.random.Generator
        The random generator.

    Returns
    -------
    numpy.ndarray
        The factors [-], shape (n,).
    """
    m = positive("weibull_modulus", modulus)
    return rng.weibull(m, n) / math.gamma(1.0 + 1.0 / m)


def bond_packing(sim, model, gap: float = 0.0, weibull_modulus: float | None = None,
                 rng: np.random.Generator | None = None) -> np.ndarray:
    """Bond every pair of ``sim`` closer than R_i + R_j + ``gap`` [m] with ``model``; with a
    ``weibull_modulus`` m each bond's thresholds (f_n^c, f_c^c, f_t^c, M^c) are multiplied by
    one Weibull factor of mean 1 (``weibull_factors``), so every bond keeps its own strength.

    Parameters
    ----------
    sim : Simulation
        The simulation holding the packing.
    model : BondModel
        The bond model of the new bonds.
    gap : float, optional
        Largest surface gap bonded [m], >= 0; default 0 (touching pairs only).
    weibull_modulus : float, optional
        Weibull modulus m [-], > 0, of the strength scatter; default None (none).
    rng : numpy.random.Generator, optional
        The random generator; required with ``weibull_modulus``.

    Returns
    -------
    numpy.ndarray
        The indices of the new bonds.
    """
    if weibull_modulus and rng is None:
        raise BondemInputError("bond_packing: a Weibull scatter needs rng=")
    new = sim.bond_touching(model, gap=gap)
    if weibull_modulus:
        sim.bonds.strength[new] *= weibull_factors(len(new), weibull_modulus, rng)[:, None]
    return new


__all__ = ["Packing", "bond_packing", "carve_disk", "compact", "compact_periodic",
           "dense_cell", "dense_rectangle", "place_random", "radii", "weibull_factors"]
