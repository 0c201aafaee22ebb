"""Measurements on a simulation: average stress, coordination, porosity, elastic constants,
unbalanced force and inertial number.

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
from .interaction_forces import bond_loads, pair_force, wall_contact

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

    area: A [m²], the 2D area of the sample (e.g. between the walls) when known; default,
    the bounding box of the disks, (max(x + r) - min(x - r)) (max(y + r) - min(y - r)), or
    the area of the periodic cell (``sim.cell.stress()`` also gives this one per kind).
    The volume is A t with t = ``sim.thickness``.

    Forces: tangential, bond and rolling values as the last evaluation stored them; normal
    contact forces re-evaluated from the current state (the engine does not store them), so
    right after a run their dashpot parts use v(t), not the step's v(t - dt/2): a difference
    of c dt/2 |dv/dt| per contact, nil in quasi-static states.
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
    """
    it = _interactions(sim)
    n = sim.particles.n
    c = it.contacts + it.bonds
    n0 = int(np.sum(it.z == 0))
    n1 = int(np.sum(it.z == 1))
    active = n - n0 - n1
    return {"mean": 2.0 * c / n,
            "mechanical": (2.0 * c - n1) / active if active else math.nan,
            "contacts": it.contacts, "bonds": it.bonds, "wall_contacts": it.walls,
            "particles": n, "rattlers": n0 + n1, "per_particle": it.z}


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
    (coordinates relative to the centre)."""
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
    """
    p = sim.particles
    if box is None and sim.cell is not None:
        return 1.0 - float(np.sum(np.pi * p.radius**2)) / sim.cell.area
    b = _bounding_box(sim) if box is None else _check_box(box)
    solid = float(np.sum(disk_area_in_box(p.x, p.radius, b)))
    return 1.0 - solid / ((b[1] - b[0]) * (b[3] - b[2]))


# ---------------------------------------------------------------------------- curves
def _curve(name: str, values: ArrayLike, n: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise BondemInputError(f"{name}: expected numbers") from None
    if n is not None and a.shape[0] != n:
        raise BondemInputError(f"{name}: expected {n} values, got {a.shape[0]}")
    if not np.isfinite(a).all():
        raise BondemInputError(f"{name}: must be finite (no NaN or Inf)")
    return a


def peak(strain: ArrayLike, stress: ArrayLike) -> dict:
    """Peak of a stress–strain curve: the point of largest |stress| (so that compression in
    the tension-positive convention, negative stresses, works as well as positive ones).

    Returns ``stress`` [Pa] (with its sign), ``strain`` [-] at it and its ``index`` (the first
    one on a tie).
    """
    s = _curve("stress", stress)
    e = _curve("strain", strain, s.shape[0])
    if s.shape[0] == 0:
        raise BondemInputError("stress: empty curve")
    k = int(np.argmax(np.abs(s)))
    return {"stress": float(s[k]), "strain": float(e[k]), "index": k}


def _slope(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares line y = a x + b: a = Σ(x - x̄)(y - ȳ) / Σ(x - x̄)², b = ȳ - a x̄."""
    xm, ym = x.mean(), y.mean()
    dx = x - xm
    den = float(np.dot(dx, dx))
    if den == 0.0:
        raise BondemInputError("elastic_constants: the strain does not vary in the window")
    a = float(np.dot(dx, y - ym)) / den
    return a, float(ym - a * xm)


def elastic_constants(axial_strain: ArrayLike, axial_stress: ArrayLike,
                      lateral_strain: ArrayLike | None = None,
                      window: tuple[float, float] = (0.1, 0.5)) -> dict:
    """Young's modulus and Poisson's ratio from the loading branch of a test.

    The loading branch is the curve up to its peak (largest |stress|, see ``peak``); of it,
    the points whose stress lies between ``window[0]`` and ``window[1]`` times the peak
    stress are kept (the toe and the pre-peak curvature are left out). On those points:

    * E [Pa] = least-squares slope dσ_ax/dε_ax (with an intercept);
    * ν [-] = -dε_lat/dε_ax, least-squares slope, when ``lateral_strain`` is given (NaN
      otherwise).

    Signs: stresses and strains with any consistent sign convention (compression negative or
    positive) give E > 0; ν > 0 when the lateral strain has the opposite sign to the axial.
    Returns ``young``, ``poisson``, ``intercept`` [Pa] of the stress line, ``n_points`` used,
    ``peak_stress`` [Pa], ``peak_strain`` [-].
    """
    s = _curve("axial_stress", axial_stress)
    e = _curve("axial_strain", axial_strain, s.shape[0])
    lo, hi = (float(w) for w in window)
    if not 0.0 <= lo < hi <= 1.0:
        raise BondemInputError(f"window={window!r}: expected 0 <= window[0] < window[1] <= 1")
    pk = peak(e, s)
    if pk["stress"] == 0.0:
        raise BondemInputError("axial_stress: the curve has no non-zero stress")
    k = pk["index"]
    ratio = s[: k + 1] / pk["stress"]
    sel = np.flatnonzero((ratio >= lo) & (ratio <= hi))
    if sel.shape[0] < 2:
        raise BondemInputError(f"elastic_constants: {sel.shape[0]} point(s) of the loading "
                               f"branch between {lo} and {hi} of the peak; need at least 2 "
                               "(record the curve more densely or widen the window)")
    young, b = _slope(e[sel], s[sel])
    nu = math.nan
    if lateral_strain is not None:
        lat = _curve("lateral_strain", lateral_strain, s.shape[0])
        nu = -_slope(e[sel], lat[sel])[0]
    return {"young": young, "poisson": nu, "intercept": b, "n_points": int(sel.shape[0]),
            "peak_stress": pk["stress"], "peak_strain": pk["strain"]}


# ---------------------------------------------------------------------------- quasi-statics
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
    """
    it = _interactions(sim)
    p = sim.particles
    free = (p.dof & (FIX_X | FIX_Y)) == 0
    if not free.any():
        return math.nan
    mean_net = float(np.mean(np.hypot(p.force[free, 0], p.force[free, 1])))
    nc = it.contacts + it.bonds + it.walls
    if nc == 0 or it.fmag == 0.0:
        return 0.0 if mean_net == 0.0 else math.nan
    return mean_net / (it.fmag / nc)


def inertial_number(strain_rate: float, diameter: float, density: float,
                    pressure: float) -> float:
    """Inertial number I = |ε̇| d sqrt(ρ / P) [-] (GDR MiDi 2004; da Cruz et al. 2005).

    strain_rate ε̇ [1/s] (its magnitude is used), diameter d [m] (mean particle diameter),
    density ρ [kg/m³] of the grains, pressure P [Pa] (> 0, the confining stress). I < 1e-3 is
    commonly taken as quasi-static.
    """
    rate = float(strain_rate)
    if not math.isfinite(rate):
        raise BondemInputError(f"strain_rate={strain_rate!r}: must be finite")
    d = positive("diameter", diameter)
    rho = positive("density", density)
    pr = positive("pressure", pressure)
    return abs(rate) * d * math.sqrt(rho / pr)


__all__ = ["coordination_number", "disk_area_in_box", "elastic_constants", "inertial_number",
           "peak", "porosity", "stress", "unbalanced_force_ratio"]
