"""Measurements on a simulation: average stress, coordination, porosity, elastic constants,
unbalanced force and inertial number; the measures of a stress–strain curve (``peak``,
``elastic_constants``) are in ``measure.curves``, re-exported here.

Conventions
-----------
* Stress is **tension-positive** (compression negative), the continuum-mechanics sign; the
  contact laws use repulsive-positive normal forces, so a compressed packing gives σ_yy < 0.
* 2D: disks are cylinders of thickness ``sim.thickness`` = t, so the volume of a sample of
  area A is A t and stresses are in Pa; forces are in N, lengths in m.
* Interactions of a particle: non-bonded contacts in the Verlet list that touch (centre
  distance < r_i + r_j, the engine's own test), intact bonds (touching or not) and wall
  contacts (overlap > 0).

The functions that read forces (``stress``, ``coordination_number``,
``unbalanced_force_ratio``) measure the state as the last force evaluation left it (after
``sim.run`` or ``sim.compute_forces``); when the state was changed since, they raise and ask
for ``sim.compute_forces()``.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from ..bonds import layout as BL
from ..kernel_cache import keyed
from ..state import FIX_X, FIX_Y
from ..validation import BondemInputError, positive
from .curves import elastic_constants, peak
from .interaction_forces import bond_loads, pair_force, wall_contact
from .reductions import coordination, force_ratio, stress_invariants

if TYPE_CHECKING:
    from ..simulation import Simulation


# ---------------------------------------------------------------------------- interactions
@njit(cache=True, inline="always")
def _add_pair(sig, force, i, j, dx, dy, fx, fy):
    """Force (fx, fy) on i and its opposite on j, and their term of Σ (x_c - x_p) ⊗ f:
    (x_c - x_i) ⊗ f + (x_c - x_j) ⊗ (-f) = (x_j - x_i) ⊗ f, with (dx, dy) = x_i - x_j."""
    sig[0, 0] -= dx * fx
    sig[0, 1] -= dx * fy
    sig[1, 0] -= dy * fx
    sig[1, 1] -= dy * fy
    force[i, 0] += fx
    force[i, 1] += fy
    force[j, 0] -= fx
    force[j, 1] -= fy


@keyed  # compiles in other files' code and constants (kernel_cache.py)
@njit(cache=True)
def _interaction_kernel(x, v, theta, omega, radius, mass, mat, start, partner, hist, idx, law,
                        coef, wall_p, wall_geo, wall_v, wall_mat, wall_hist, bint, bref, bst,
                        pshift, img, lgrad, bond_off):
    """Every interaction of the current state, summed.

    Arrays are in id order; the list is in the last run's internal order and ``idx[a]`` is
    the row of its particle a (as in ``energy.elastic_energy``). In a periodic cell the
    partner of pair k acts from x_j + img[pshift[k]] (``img`` empty: no cell), bond b's
    particle 2 from x_2 + bond_off[b], and relative velocities have the affine part
    ``lgrad`` (L, row-major) times the branch (``bondem.periodic_cell.cell``). Returns

    * ``sig`` (2, 2): Σ_p Σ_c (x_c - x_p)_a f_b [N m], f the force on p at contact point x_c;
    * ``force`` (n, 2) [N], ``torque`` (n,) [N m]: the interactions' share of each particle's
      net force and moment (contact and bond couples included);
    * ``z`` (n,): particle-particle interactions per particle (touching contacts + bonds);
    * ``counts``: (touching contacts, intact bonds, wall contacts);
    * ``fmag``: Σ |f| over all those interactions [N].
    """
    n = x.shape[0]
    sig = np.zeros((2, 2))
    force = np.zeros((n, 2))
    torque = np.zeros(n)
    z = np.zeros(n, np.int64)
    counts = np.zeros(3, np.int64)
    fmag = 0.0
    # --- non-bonded pair contacts: f_t, M_r and δmax are the stored history (the values the
    # last evaluation produced); f_n is re-evaluated by the engine's own law with dt = 0
    for a in range(idx.shape[0]):
        for k in range(start[a], start[a + 1]):
            touching, i, j, dx, dy, _, _, ai, aj, _, ft, mr, fx, fy = pair_force(
                x, v, omega, radius, mass, mat, hist, idx, partner, pshift, img, law, coef,
                lgrad, a, k, True)  # the engine's test of touching (d² < reach²)
            if not touching:
                continue
            _add_pair(sig, force, i, j, dx, dy, fx, fy)
            torque[i] += mr - ai * ft
            torque[j] -= mr + aj * ft
            z[i] += 1
            z[j] += 1
            counts[0] += 1
            fmag += math.sqrt(fx * fx + fy * fy)
    # --- intact bonds: forces as stored by the bond pass (dashpots included), geometry of now
    for b in range(bint.shape[0]):
        if bint[b, BL.I_INTACT] == 0:
            continue
        i, j, dx, dy, _, _, _, fx, fy, tau1, tau2 = bond_loads(x, theta, bint, bref, bst,
                                                              bond_off, b)
        _add_pair(sig, force, i, j, dx, dy, fx, fy)
        torque[i] += tau1
        torque[j] += tau2
        z[i] += 1
        z[j] += 1
        counts[1] += 1
        fmag += math.sqrt(fx * fx + fy * fy)
    # --- wall contacts: the contact point is on the wall, x_c = x_p - dist n
    for i in range(n):
        for w in range(wall_p.shape[0]):
            ov, nx, ny, dist, _, ft, mr, fx, fy = wall_contact(
                x, v, omega, radius, mass, mat, law, coef, wall_p, wall_geo, wall_v, wall_mat,
                wall_hist, i, w)
            if ov <= 0.0:
                continue
            rx = -dist * nx
            ry = -dist * ny
            sig[0, 0] += rx * fx
            sig[0, 1] += rx * fy
            sig[1, 0] += ry * fx
            sig[1, 1] += ry * fy
            force[i, 0] += fx
            force[i, 1] += fy
            torque[i] += mr - dist * ft
            counts[2] += 1
            fmag += math.sqrt(fx * fx + fy * fy)
    return sig, force, torque, z, counts, fmag


def _require_current(sim: Simulation) -> None:
    """The contact list and stored forces must describe the present state."""
    if sim.particles.n == 0:
        raise BondemInputError("measure: the simulation has no particles")
    fresh = (sim._list_valid and sim._internal_pid.shape[0] == sim.particles.n
             and sim._fingerprint == sim._fingerprint_now())
    if not fresh:
        raise BondemInputError(
            "measure: the stored forces are not those of the current state (no run yet, or "
            "particles, bonds, walls or state arrays changed since the last evaluation); call "
            "sim.compute_forces() first")


def _kernel_args(sim: Simulation) -> tuple:
    """The arguments of ``_interaction_kernel`` for the current state of ``sim`` (raises
    unless the stored forces are those of the present state)."""
    _require_current(sim)
    p = sim.particles
    wp, wn, wm = sim._wall_arrays()
    wv = np.zeros((len(sim.walls), 2))
    for w, wall in enumerate(sim.walls):  # a few walls; their velocity may be f(t)
        wv[w] = wall.velocities(np.array([sim.time]))[0]
    b = sim.bonds
    lgrad = np.zeros(4) if sim.cell is None else sim.cell.velocity_gradient.ravel()
    return (p.x, p.v, p.theta, p.omega, p.radius, p.mass, p.material, sim._start, sim._partner,
            sim._hist, sim._internal_pid, sim.contact.law, sim._coefficients(), wp, wn, wv, wm,
            sim._wall_hist, b.int, b.ref, b.state, sim._pshift, sim._cell_images(), lgrad,
            sim._image_offsets(b.int[:, :2]))


def _interactions(sim: Simulation) -> SimpleNamespace:
    """Run ``_interaction_kernel`` on ``sim`` (see there for the fields).

    What is used: tangential forces, rolling moments, Luding's δmax and bond forces are the
    stored values of the last evaluation (``sim._hist``, ``sim._wall_hist``,
    ``sim.bonds.state``); the normal force of each pair and wall contact, which the engine
    does not store, is recomputed by the engine's own ``contact_force`` with dt = 0 from the
    current positions and velocities. That is exactly the force probe's value (a
    ``compute_forces`` or run start after the state was edited). The forces a run leaves
    had their dashpots at the half-step velocity v(t - dt/2) instead of v(t): a difference
    of c dt/2 |dv/dt| per contact, nil in quasi-static states.
    """
    sig, force, torque, z, counts, fmag = _interaction_kernel(*_kernel_args(sim))
    return SimpleNamespace(sig=sig, force=force, torque=torque, z=z,
                           contacts=int(counts[0]), bonds=int(counts[1]),
                           walls=int(counts[2]), fmag=float(fmag))


def _bounding_box(sim: Simulation) -> tuple[float, float, float, float]:
    p = sim.particles
    if p.n == 0:
        raise BondemInputError("measure: the simulation has no particles")
    lo = (p.x - p.radius[:, None]).min(axis=0)
    hi = (p.x + p.radius[:, None]).max(axis=0)
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


# ---------------------------------------------------------------------------- stress
def stress(sim: Simulation, area: float | None = None) -> np.ndarray:
    """Love–Weber average stress tensor σ [Pa] (2, 2) of the sample, **tension-positive**.

        σ_ab = 1/(A t) Σ_p Σ_c (x_c - x_p)_a f_b

    over every particle p and every interaction c acting on it (touching non-bonded
    contacts, intact bonds, wall contacts), with f [N] the force on p at the contact point
    x_c [m] (the middle of the overlap; for a wall, the point of the wall nearest to the
    centre). A pair (i, j) adds (x_j - x_i) ⊗ f_i, the branch vector from i to j times the
    force on i: a compressed contact gives a negative normal stress, a bond in tension a
    positive one. Couples (rolling moments, bond moments) do not enter; gravity and external
    loads act at the centres and do not either. In static equilibrium with no external
    torques, A t (σ_xy - σ_yx) = Σ_p Σ_c (x_c - x_p) × f = -Σ couples = 0 (pair couples
    cancel), so σ is symmetric; off equilibrium it is not (no symmetrisation is applied).
    Inertial terms of moving particles are not included.

    Forces: tangential, bond and rolling values as the last evaluation stored them; normal
    contact forces re-evaluated from the current state (the engine does not store them), so
    right after a run their dashpot parts use v(t), not the step's v(t - dt/2): a difference
    of c dt/2 |dv/dt| per contact, nil in quasi-static states.

    Parameters
    ----------
    sim : Simulation
        The simulation, its forces current (after ``sim.run`` or ``sim.compute_forces``).
    area : float, optional
        The sample's 2D area A [m²] (e.g. between the walls), > 0; the volume is A t with
        t = ``sim.thickness``. Default: the disks' bounding box, (max(x + r) - min(x - r))
        (max(y + r) - min(y - r)), or the area of the periodic cell (``sim.cell.stress()``
        also gives this one per kind).

    Returns
    -------
    numpy.ndarray
        σ [Pa], shape (2, 2), tension-positive.
    """
    it = _interactions(sim)
    if area is None and sim.cell is not None:
        area = sim.cell.area
    elif area is None:
        x0, x1, y0, y1 = _bounding_box(sim)
        area = (x1 - x0) * (y1 - y0)
    area = positive("area", area)
    return it.sig / (area * sim.thickness)


# ---------------------------------------------------------------------------- coordination
def coordination_number(sim: Simulation) -> dict:
    """Coordination numbers of the particle network (walls excluded).

    * ``mean`` = 2 (C + B) / N: C touching non-bonded contacts, B intact bonds (a bonded pair
      counts once, touching or not), N particles;
    * ``mechanical`` (Thornton 2000, not iterated): rattlers are the particles with fewer
      than 2 interactions (N0 with none, N1 with one); Z_m = (2 (C + B) - N1) / (N - N0 -
      N1), the mean number of interactions of the other particles (their interactions with
      rattlers included); NaN when every particle is a rattler.

    Also returned: ``contacts`` (C), ``bonds`` (B), ``wall_contacts``, ``particles`` (N),
    ``rattlers`` (N0 + N1) and ``per_particle`` (interactions of each particle, by id).

    Parameters
    ----------
    sim : Simulation
        The simulation, its contact list current.

    Returns
    -------
    dict
        ``mean`` and ``mechanical`` [-], the counts above, ``per_particle`` (an array).
    """
    it = _interactions(sim)
    z = coordination(it.z, it.contacts + it.bonds, 2)  # Σ_{z>=2} z = 2 (C + B) - N1
    return {"mean": z["mean"], "mechanical": z["mechanical"],
            "contacts": it.contacts, "bonds": it.bonds, "wall_contacts": it.walls,
            "particles": sim.particles.n, "rattlers": z["rattlers"], "per_particle": it.z}


# ---------------------------------------------------------------------------- porosity
def _antiderivative(t, r):
    """∫ sqrt(r² - s²) ds = (t sqrt(r² - t²) + r² asin(t/r)) / 2 [m²]."""
    return 0.5 * (t * np.sqrt(np.maximum(r * r - t * t, 0.0))
                  + r * r * np.arcsin(np.clip(t / r, -1.0, 1.0)))


def _lower_left_area(X, Y, r):
    """Area [m²] of the disk of radius r centred at the origin within {x <= X, y <= Y}.

    F = ∫_{-r}^{X} (clip(Y, -h, h) + h) dx, h = sqrt(r² - x²); with Y clipped to [-r, r],
    s = sign(Y), w = sqrt(r² - Y²) and u = clip(X, -w, w):
    F = (1 + s) (S(X) - S(-r)) + Y (u + w) - s (S(u) - S(-w)), S the antiderivative of h.
    """
    X = np.clip(X, -r, r)
    Y = np.clip(Y, -r, r)
    s = np.sign(Y)
    w = np.sqrt(np.maximum(r * r - Y * Y, 0.0))
    u = np.clip(X, -w, w)
    full = (1.0 + s) * (_antiderivative(X, r) + 0.25 * math.pi * r * r)
    return full + Y * (u + w) - s * (_antiderivative(u, r) - _antiderivative(-w, r))


def disk_area_in_box(x: ArrayLike, radius: ArrayLike,
                     box: tuple[float, float, float, float]) -> np.ndarray:
    """Exact area [m²] of each disk (centres ``x`` (n, 2), ``radius`` (n,) [m]) inside the
    rectangle ``box`` = (xmin, xmax, ymin, ymax) [m], by inclusion–exclusion of the
    closed-form quarter-plane areas F: A = F(x1, y1) - F(x0, y1) - F(x1, y0) + F(x0, y0)
    (coordinates relative to the centre).

    Parameters
    ----------
    x : array_like
        Disk centres [m], shape (n, 2).
    radius : array_like
        Disk radii [m], shape (n,) or a scalar.
    box : tuple of float
        The rectangle (xmin, xmax, ymin, ymax) [m].

    Returns
    -------
    numpy.ndarray
        Area [m²] of each disk inside the box, shape (n,).
    """
    x = np.asarray(x, float).reshape(-1, 2)
    r = np.broadcast_to(np.asarray(radius, float), (x.shape[0],))
    x0, x1, y0, y1 = box
    cx, cy = x[:, 0], x[:, 1]
    a = (_lower_left_area(x1 - cx, y1 - cy, r) - _lower_left_area(x0 - cx, y1 - cy, r)
         - _lower_left_area(x1 - cx, y0 - cy, r) + _lower_left_area(x0 - cx, y0 - cy, r))
    return np.maximum(a, 0.0)  # round-off of a disk just touching the box


def _check_box(box) -> tuple[float, float, float, float]:
    try:
        b = tuple(float(v) for v in box)
    except (TypeError, ValueError):
        raise BondemInputError(f"box={box!r}: expected (xmin, xmax, ymin, ymax)") from None
    if len(b) != 4 or not all(math.isfinite(v) for v in b) or b[1] <= b[0] or b[3] <= b[2]:
        raise BondemInputError(f"box={box!r}: expected finite (xmin, xmax, ymin, ymax) with "
                               "xmin < xmax and ymin < ymax")
    return b


def porosity(sim: Simulation, box: tuple[float, float, float, float] | None = None) -> float:
    """Porosity [-] of the rectangle ``box`` = (xmin, xmax, ymin, ymax) [m]:

        n = 1 - Σ_p |disk_p ∩ box| / ((xmax - xmin)(ymax - ymin)),

    each disk's area clipped exactly to the rectangle (``disk_area_in_box``). Overlaps
    between disks are counted twice (as in every DEM porosity). Default box: the bounding
    box of the disks (x ± r); in a periodic cell, the cell itself (1 - Σ π r² / area: the
    disks' images fill it exactly). The thickness cancels out.

    Parameters
    ----------
    sim : Simulation
        The simulation.
    box : tuple of float, optional
        The rectangle (xmin, xmax, ymin, ymax) [m], finite, xmin < xmax and ymin < ymax;
        default: the disks' bounding box, or the periodic cell.

    Returns
    -------
    float
        Porosity n [-].
    """
    p = sim.particles
    if box is None and sim.cell is not None:
        return 1.0 - float(np.sum(np.pi * p.radius**2)) / sim.cell.area
    b = _bounding_box(sim) if box is None else _check_box(box)
    solid = float(np.sum(disk_area_in_box(p.x, p.radius, b)))
    return 1.0 - solid / ((b[1] - b[0]) * (b[3] - b[2]))


# ---------------------------------------------------------------------------- curves
def unbalanced_force_ratio(sim: Simulation) -> float:
    """YADE's unbalanced force [-]: mean |net force| of the free particles divided by the mean
    magnitude of the interaction forces,

        u = ( (1/N_f) Σ_free |F_p| ) / ( (1/N_c) Σ_c |f_c| ).

    F_p [N] is the net force of the last step (``particles.force``: contacts, bonds, walls,
    gravity, external loads); free particles are those with no prescribed velocity component
    (rotation may be prescribed: it does not enter the force balance). The interactions are
    the touching contacts, intact bonds and wall contacts (forces as in ``stress``). 0 in
    static equilibrium, also when no force acts at all (nothing is unbalanced); NaN when
    there is no free particle, or net forces but no interaction force to compare them with.

    Parameters
    ----------
    sim : Simulation
        The simulation, its forces current.

    Returns
    -------
    float
        The ratio u [-].
    """
    it = _interactions(sim)
    p = sim.particles
    free = (p.dof & (FIX_X | FIX_Y)) == 0
    if not free.any():
        return math.nan
    mean_net = float(np.mean(np.hypot(p.force[free, 0], p.force[free, 1])))
    return force_ratio(mean_net, it.fmag, it.contacts + it.bonds + it.walls)


def inertial_number(strain_rate: float, diameter: float, density: float,
                    pressure: float) -> float:
    """Inertial number I = |ε̇| d sqrt(ρ / P) [-] (GDR MiDi 2004; da Cruz et al. 2005).

    I < 1e-3 is commonly taken as quasi-static.

    Parameters
    ----------
    strain_rate : float
        Strain rate ε̇ [1/s], finite (its magnitude is used).
    diameter : float
        Mean particle diameter d [m], > 0.
    density : float
        Grain density ρ [kg/m³], > 0.
    pressure : float
        Confining pressure P [Pa], > 0.

    Returns
    -------
    float
        I [-].
    """
    rate = float(strain_rate)
    if not math.isfinite(rate):
        raise BondemInputError(f"strain_rate={strain_rate!r}: must be finite")
    d = positive("diameter", diameter)
    rho = positive("density", density)
    pr = positive("pressure", pressure)
    return abs(rate) * d * math.sqrt(rho / pr)


__all__ = ["coordination_number", "disk_area_in_box", "elastic_constants", "inertial_number",
           "peak", "porosity", "stress", "stress_invariants", "unbalanced_force_ratio"]
