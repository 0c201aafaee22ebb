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

import copy
import math
from dataclasses import dataclass, field

import numba
import numpy as np

from .contact.model import ContactModel, Linear
from .validation import BondemInputError, in_range, integer, positive

PACKING_FRACTION_GUESS = 0.82  # dense 2D polydisperse packing: sets the number of disks
INITIAL_FRACTION = 0.40  # random sequential placement succeeds well below its 0.547 limit
TRIES_PER_DISK = 400


def radii(n: int, distribution: str, rng: np.random.Generator, *, rmin: float | None = None,
          rmax: float | None = None, median: float | None = None, sigma: float | None = None,
          values=None) -> np.ndarray:
    """``n`` radii [m] drawn from a size distribution.

    "uniform": R ~ U[rmin, rmax]; "lognormal": ln R ~ N(ln median, sigma²), redrawn outside
    [rmin, rmax] when given (truncated); "list": drawn with replacement from ``values``.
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


@numba.njit(cache=True)
def _place_rsa(r, box, rng, tries):
    """Random sequential addition: disk k takes the first of up to ``tries`` uniform random
    positions that overlaps no placed disk (drawn from ``rng`` as needed: memory O(n)).
    Returns positions and the index of the first disk that found no room (-1 if all placed).
    Cell list of side 2 max(R).
    """
    n = r.shape[0]
    xmin, xmax, ymin, ymax = box[0], box[1], box[2], box[3]
    h = 2.0 * r.max()
    nx = max(1, int((xmax - xmin) / h))
    ny = max(1, int((ymax - ymin) / h))
    hx = (xmax - xmin) / nx
    hy = (ymax - ymin) / ny
    head = np.full(nx * ny, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    x = np.zeros((n, 2))
    for k in range(n):
        rk = r[k]
        placed = False
        for _ in range(tries):
            px = xmin + rk + rng.random() * (xmax - xmin - 2 * rk)
            py = ymin + rk + rng.random() * (ymax - ymin - 2 * rk)
            cx = min(nx - 1, int((px - xmin) / hx))
            cy = min(ny - 1, int((py - ymin) / hy))
            free = True
            for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                    q = head[gx * ny + gy]
                    while q >= 0:
                        dx = px - x[q, 0]
                        dy = py - x[q, 1]
                        if dx * dx + dy * dy < (rk + r[q]) ** 2:
                            free = False
                            break
                        q = nxt[q]
                    if not free:
                        break
                if not free:
                    break
            if free:
                x[k, 0] = px
                x[k, 1] = py
                c = cx * ny + cy
                nxt[k] = head[c]
                head[c] = k
                placed = True
                break
        if not placed:
            return x, k
    return x, -1


def place_random(r: np.ndarray, box, rng: np.random.Generator) -> np.ndarray:
    """Centres [m] for disks of radii ``r`` placed at random without overlap in ``box`` =
    (xmin, xmax, ymin, ymax), largest first. Raises if the disks do not fit."""
    box = np.asarray(box, float)
    order = np.argsort(-r, kind="stable")
    x, failed = _place_rsa(r[order], box, rng, TRIES_PER_DISK)
    if failed >= 0:
        frac = float(np.sum(np.pi * r**2) / ((box[1] - box[0]) * (box[3] - box[2])))
        raise BondemInputError(f"place_random: no room for disk {failed} after "
                               f"{TRIES_PER_DISK} tries (solid fraction {frac:.3f}; random "
                               "placement needs well below 0.5)")
    out = np.empty_like(x)
    out[order] = x
    return out


@dataclass
class Packing:
    """A compacted packing: centres x [m] (n, 2), radii [m], the box (xmin, xmax, ymin, ymax)
    [m] it fills, and what the compaction reached: mean wall pressure [Pa] (before the final
    rescaling, which leaves it unchanged for a linear contact law only), porosity [-],
    coordination number [-], stages and steps it took."""

    x: np.ndarray
    radius: np.ndarray
    box: tuple[float, float, float, float]
    pressure: float
    porosity: float
    coordination: float
    stages: int
    steps: int
    info: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.radius.shape[0])


def _wall_pressure(sim, box, thickness) -> float:
    w, h = box[1] - box[0], box[3] - box[2]
    lengths = (h, h, w, w)
    return float(np.mean([abs(float(wall.force @ wall.normal)) / (length * thickness)
                          for wall, length in zip(sim.walls, lengths, strict=True)]))


def compact(r: np.ndarray, box, contact: ContactModel, density: float, pressure: float,
            rng: np.random.Generator, friction: float = 0.0, thickness: float = 1.0,
            tolerance: float = 0.02, stage_steps: int = 200, max_stages: int = 2000,
            local_damping: float = 0.7, porosity: float | None = None) -> Packing:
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
    configuration is rescaled to the requested radii exactly.
    """
    from .measure import porosity as porosity_in
    from .simulation import Simulation
    from .walls import Line

    box = tuple(float(b) for b in box)
    if len(box) != 4 or not (box[0] < box[1] and box[2] < box[3]):
        raise BondemInputError(f"box={box!r}: expected (xmin, xmax, ymin, ymax) with "
                               "xmin < xmax and ymin < ymax")
    stage_steps = integer("stage_steps", stage_steps, 1)
    max_stages = integer("max_stages", max_stages, 1)
    tolerance = in_range("tolerance", tolerance, 1e-6, 0.5)
    pressure = positive("pressure", pressure)
    target_phi = None if porosity is None else float(porosity)
    if target_phi is not None and not 0.0 < target_phi < 1.0 - INITIAL_FRACTION:
        raise BondemInputError(f"porosity={porosity!r}: must be in (0, {1 - INITIAL_FRACTION})")
    if not isinstance(contact, ContactModel):
        raise BondemInputError(f"contact={contact!r}: expected a bondem contact model")
    solid = float(np.sum(np.pi * r**2))
    area = (box[1] - box[0]) * (box[3] - box[2])
    s0 = math.sqrt(INITIAL_FRACTION * area / solid)
    x = place_random(s0 * r, box, rng)
    model = copy.copy(contact)
    model.friction = positive("friction", friction, allow_zero=True)
    sim = Simulation(contact=model, thickness=thickness, local_damping=local_damping)
    sim.add_particles(x=x, radius=s0 * r, density=density)
    (x0, x1, y0, y1) = box
    for point, normal in (((x0, 0), (1, 0)), ((x1, 0), (-1, 0)), ((0, y0), (0, 1)),
                          ((0, y1), (0, -1))):
        sim.add_wall(Line(point=point, normal=normal))
    p = sim.particles
    scale, prev = s0, None
    converged = False
    stages = 0
    for stage in range(1, max_stages + 1):
        stages = stage
        sim.run(stage_steps)
        pw = _wall_pressure(sim, box, thickness)
        if target_phi is not None:
            phi = porosity_in(sim, box)
            if _max_overlap(sim) > 0.05:
                raise BondemInputError(f"porosity={porosity!r}: not reachable by compaction "
                                       f"(overlaps beyond 5 % of the radii at porosity "
                                       f"{phi:.4f}, wall pressure {pw:.4g} Pa)")
            reached = phi <= target_phi + 1e-4
            if reached and _unbalanced(sim) < 1e-2:
                converged = True
                break
            # the solid area grows as scale²; once there, only relax
            growth = 0.0 if reached else min(2e-3, math.sqrt((1 - target_phi) / (1 - phi)) - 1)
        else:
            err = pw / pressure - 1.0
            if abs(err) < tolerance and _unbalanced(sim) < 1e-2:
                converged = True
                break
            if pw < 0.05 * pressure or prev is None or pw == prev[1]:
                growth = 2e-3 if err < 0 else -2e-4  # loose: grow fast (nothing to servo on)
            else:  # secant on p(scale), clipped: the contact network is stiff near jamming
                slope = (pw - prev[1]) / (scale - prev[0])
                growth = (pressure - pw) / slope / scale if slope > 0 else 2e-4 * -np.sign(err)
                growth = float(np.clip(growth, -5e-4, 1e-3))
        prev = (scale, pw)
        scale *= 1.0 + growth
        _set_radii(sim, scale * r, density, thickness)
        p = sim.particles
    if not converged:
        goal = f"porosity {target_phi}" if target_phi is not None else f"{pressure:.4g} Pa"
        raise BondemInputError(f"compact: no equilibrium at {goal} after "
                               f"{max_stages} stages (reached {pw:.4g} Pa); raise max_stages "
                               "or check the stiffness")
    from .measure import coordination_number

    k = 1.0 / scale  # rescale about the lower-left corner so the radii are the requested
    c = np.array([box[0], box[2]])
    xs = c + (p.x - c) * k
    new_box = (box[0], box[0] + (box[1] - box[0]) * k, box[2], box[2] + (box[3] - box[2]) * k)
    coord = coordination_number(sim)["mean"]
    phi = porosity_in(sim, box)
    return Packing(x=xs, radius=r.copy(), box=new_box, pressure=pw, porosity=phi,
                   coordination=coord, stages=stages, steps=sim.step,
                   info={"radius_scale_before_rescaling": scale})


def _max_overlap(sim) -> float:
    """Largest contact overlap over the smaller radius."""
    c = sim.contacts()
    if len(c["i"]) == 0:
        return 0.0
    r = sim.particles.radius
    return float(np.max(c["overlap"] / np.minimum(r[c["i"]], r[c["j"]])))


def _set_radii(sim, r, density, thickness) -> None:
    p = sim.particles
    p.radius = np.ascontiguousarray(r)
    p.mass = density * np.pi * r**2 * thickness
    p.inertia = 0.5 * p.mass * r**2


def _unbalanced(sim) -> float:
    from .measure import unbalanced_force_ratio

    return unbalanced_force_ratio(sim)


def dense_rectangle(width: float, height: float, distribution: str, rng: np.random.Generator,
                    contact: ContactModel | None = None, density: float = 2500.0,
                    pressure: float = 1e5, friction: float = 0.0, thickness: float = 1.0,
                    porosity: float | None = None, **size) -> Packing:
    """A dense packing filling a ``width`` × ``height`` [m] rectangle at the origin (lower
    left corner), compacted to ``pressure`` [Pa] (or to ``porosity``); ``size``: the
    parameters of ``radii``.
    The number of disks follows from a packing fraction of 0.82."""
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
    coordination are not recomputed (NaN)."""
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
                     max_rate: float | None = None) -> Packing:
    """Isotropic compaction of disks of radii ``r`` [m] in a periodic cell (no walls) to
    ``pressure`` [Pa]: random placement at a solid fraction of 0.40 in a rectangular cell
    of width/height ``aspect``, then the cell's stress servo shrinks it (σ_xx = σ_yy =
    -pressure, ``Simulation.cell.control``; rate cap ``max_rate`` [1/s], default the
    quasi-static limit of the target) until both stresses are within ``tolerance`` of the
    target and the unbalanced-force ratio is below 1e-2. ``friction`` applies during
    compaction only. The packing's box is the final cell (0, Lx, 0, Ly), its centres
    wrapped into it; ``info["periodic"]`` is True."""
    from .cell_control import Stress
    from .measure import coordination_number, unbalanced_force_ratio
    from .measure import porosity as porosity_of
    from .simulation import Simulation

    aspect = positive("aspect", aspect)
    pressure = positive("pressure", pressure)
    tolerance = in_range("tolerance", tolerance, 1e-6, 0.5)
    max_steps = integer("max_steps", max_steps, 1)
    if not isinstance(contact, ContactModel):
        raise BondemInputError(f"contact={contact!r}: expected a bondem contact model")
    area = float(np.sum(np.pi * r**2)) / INITIAL_FRACTION
    width = math.sqrt(area * aspect)
    height = area / width
    x = place_random(r, (0.0, width, 0.0, height), rng)
    model = copy.copy(contact)
    model.friction = positive("friction", friction, allow_zero=True)
    sim = Simulation(contact=model, thickness=thickness, local_damping=local_damping)
    sim.add_particles(x=x, radius=r, density=density)
    cell = sim.set_cell([[width, 0.0], [0.0, height]])
    target = Stress(-pressure, max_rate=max_rate)
    cell.control(xx=target, yy=target, every=every)
    converged = False
    while sim.step < max_steps:
        sim.run(20 * every)
        s = cell.stress()["total"]
        err = max(abs(s[0, 0] / -pressure - 1.0), abs(s[1, 1] / -pressure - 1.0))
        if err < tolerance and unbalanced_force_ratio(sim) < 1e-2:
            converged = True
            break
    if not converged:
        raise BondemInputError(f"compact_periodic: no equilibrium at {pressure:.4g} Pa after "
                               f"{sim.step} steps; raise max_steps or check the stiffness")
    h = cell.h
    pw = -0.5 * float(np.trace(cell.stress()["total"]))
    return Packing(x=cell.wrap(sim.particles.x), radius=r.copy(),
                   box=(0.0, float(h[0, 0]), 0.0, float(h[1, 1])), pressure=pw,
                   porosity=porosity_of(sim), coordination=coordination_number(sim)["mean"],
                   stages=sim.step // every, steps=sim.step, info={"periodic": True})


def dense_cell(width: float, height: float, distribution: str, rng: np.random.Generator,
               contact: ContactModel | None = None, density: float = 2500.0,
               pressure: float = 1e5, friction: float = 0.0, thickness: float = 1.0,
               **size) -> Packing:
    """A dense periodic packing of about ``width`` × ``height`` [m] compacted to
    ``pressure`` [Pa] (``compact_periodic``; the number of disks follows from a packing
    fraction of 0.82, the final cell from the compaction); ``size``: the parameters of
    ``radii``."""
    width, height = positive("width", width), positive("height", height)
    contact = contact or Linear(kn=1e8, damping_ratio=0.3)
    r = radii(_disk_count(width, height, distribution, size), distribution, rng, **size)
    return compact_periodic(r, width / height, contact, density, pressure, rng,
                            friction=friction, thickness=thickness)


def weibull_factors(n: int, modulus: float, rng: np.random.Generator) -> np.ndarray:
    """Strength factors of mean 1 following a Weibull law of ``modulus`` m: w / Γ(1 + 1/m)."""
    m = positive("weibull_modulus", modulus)
    return rng.weibull(m, n) / math.gamma(1.0 + 1.0 / m)


def bond_packing(sim, model, gap: float = 0.0, weibull_modulus: float | None = None,
                 rng: np.random.Generator | None = None) -> np.ndarray:
    """Bond every pair of ``sim`` closer than R_i + R_j + ``gap`` [m] with ``model``; with a
    ``weibull_modulus`` m each bond's thresholds (f_n^c, f_c^c, f_t^c, M^c) are multiplied by
    one Weibull factor of mean 1 (``weibull_factors``), so every bond keeps its own strength.
    Returns the bond indices."""
    if weibull_modulus and rng is None:
        raise BondemInputError("bond_packing: a Weibull scatter needs rng=")
    new = sim.bond_touching(model, gap=gap)
    if weibull_modulus:
        sim.bonds.strength[new] *= weibull_factors(len(new), weibull_modulus, rng)[:, None]
    return new


__all__ = ["Packing", "bond_packing", "carve_disk", "compact", "compact_periodic",
           "dense_cell", "dense_rectangle", "place_random", "radii", "weibull_factors"]
