"""Measurements on a 3D simulation of spheres: Love–Weber stress (3 × 3), porosity of a box
and of a cylinder, coordination (mean and mechanical), unbalanced-force ratio and inertial
number. The conventions are those of the 2D ``bondem.measure`` (tension-positive stress;
the interactions of a particle are its touching contacts, its intact bonds, touching or
not, and its wall contacts), and so are
the dimension-free reductions (``measure.reductions``: coordination counting, the force
ratio, the stress invariants; the inertial number is the 2D function itself).

The porosities (``porosity``, ``cylinder_porosity``) and the exact volumes of spheres cut
by a box or a cylinder are in ``spheres.measure_volume``, re-exported here.

The functions that read forces measure the state the last force evaluation left (after
``sim.run`` or ``sim.compute_forces``); when the state changed since, they ask for
``sim.compute_forces()``. Forces: each touching pair's and wall contact's loads are those
of the engine's own contact function (``pair.sphere_contact_call``) evaluated with dt = 0
on a copy of its history (the stored tangential spring, rolling and twisting moments,
δmax; nothing in the simulation changes), so the dashpots act with the current v(t)
instead of a step's half-step velocity: a difference of c dt/2 |dv/dt| a contact, nil in
quasi-static states.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..kernel_cache import keyed
from ..measure import _require_current, inertial_number  # the 2D test of current forces
from ..measure.reductions import coordination, force_ratio, stress_invariants
from ..validation import positive
from .bonds import layout as BL
from .bonds.geometry import conjugate_loads, kinematics
from .forces import wall_gap
from .layout import NGEO
from .measure_volume import (
    _bounding_box,
    cylinder_porosity,
    porosity,
    sphere_volume_in_box,
    sphere_volume_in_cylinder,
)
from .pair import H3_BOND
from .pair import sphere_contact_call as contact
from .state import FIX_X, FIX_Y, FIX_Z
from .wall_list import wall_row

if TYPE_CHECKING:
    from .simulation import Simulation

MECHANICAL_MIN_CONTACTS = 4  # a frictional sphere needs 4 contacts to be held (3D rattlers)
__all__ = ["coordination_number", "cylinder_porosity", "inertial_number", "porosity",
           "sphere_volume_in_box", "sphere_volume_in_cylinder", "stress", "stress_invariants",
           "unbalanced_force_ratio"]


# ---------------------------------------------------------------------------- interactions
@keyed  # compiles in other files' code and constants (kernel_cache.py)
@njit(cache=True)
def _interaction_kernel(law, x, v, omega, radius, mass, mat, ipid, start, partner, hist, coef,
                        wall_p, wall_geo, wall_v, wall_mat, wstart, wlist, wall_hist):
    """Every interaction of the current state (particles in id order, the list in its
    internal order: row a of the list is particle ``ipid[a]``). Returns ``sig`` (3, 3):
    Σ_p Σ_c (x_c - x_p) ⊗ f [N m]; ``force`` (n, 3) [N]: the interactions' share of each
    net force; ``z`` (n,): touching contacts per particle; ``pairs`` (C, 2): their ids;
    ``counts``: (contacts, wall contacts); ``fmag``: Σ |f| [N]."""
    n = x.shape[0]
    nl = ipid.shape[0]
    nw = wall_p.shape[0]
    sig = np.zeros((3, 3))
    force = np.zeros((n, 3))
    z = np.zeros(n, np.int64)
    pairs = np.zeros((start[nl], 2), np.int64)
    counts = np.zeros(2, np.int64)
    fmag = 0.0
    h = np.zeros((1, hist.shape[1]))
    for a in range(nl):
        i = ipid[a]
        for k in range(start[a], start[a + 1]):
            j = ipid[partner[k]]
            off = hist[k, H3_BOND]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            dz = x[j, 2] - x[i, 2]
            rs = radius[i] + radius[j]
            rc = rs - off
            d2 = dx * dx + dy * dy + dz * dz
            if off < 0.0 or d2 >= rc * rc:  # the engine's test (forces.pair_forces)
                continue
            d = math.sqrt(d2)
            half = 0.5 * (rs - d)
            h[0, :] = hist[k, :]
            mi = mass[i]
            mj = mass[j]
            r = contact(law, coef[mat[i], mat[j]], h, 0, rc - d, dx / d, dy / d, dz / d,
                        radius[i] - half, radius[j] - half, v[i, 0], v[i, 1], v[i, 2],
                        v[j, 0], v[j, 1], v[j, 2], omega[i, 0], omega[i, 1], omega[i, 2],
                        omega[j, 0], omega[j, 1], omega[j, 2], mi * mj / (mi + mj),
                        radius[i] * radius[j] / rs, 0.0)
            br = (dx, dy, dz)  # x_j - x_i: (x_c - x_i) ⊗ f + (x_c - x_j) ⊗ (-f)
            for p in range(3):
                force[i, p] += r[p]
                force[j, p] -= r[p]
                for q in range(3):
                    sig[p, q] += br[p] * r[q]
            pairs[counts[0], 0] = i
            pairs[counts[0], 1] = j
            z[i] += 1
            z[j] += 1
            counts[0] += 1
            fmag += math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    for a in range(nl):
        i = ipid[a]
        for w in range(nw):
            nx, ny, nz, ov, li, lj, r_eff = wall_gap(x, radius, wall_p, wall_geo, i, w)
            if ov <= 0.0:
                continue
            kw = wall_row(wstart, wlist, a, w) if a < wstart.shape[0] - 1 else -1
            if kw >= 0:  # (a sphere not listed with the wall has no history with it)
                h[0, :] = wall_hist[kw, :]
            else:
                h[0, :] = 0.0
            wm = wall_mat[w] if wall_mat[w] >= 0 else mat[i]
            r = contact(law, coef[mat[i], wm], h, 0, ov, nx, ny, nz, li, lj, v[i, 0],
                        v[i, 1], v[i, 2], wall_v[w, 0], wall_v[w, 1], wall_v[w, 2],
                        omega[i, 0], omega[i, 1], omega[i, 2], 0.0, 0.0, 0.0, mass[i],
                        r_eff, 0.0)
            br = (li * nx, li * ny, li * nz)  # x_c - x_i, the contact point on the wall side
            for p in range(3):
                force[i, p] += r[p]
                for q in range(3):
                    sig[p, q] += br[p] * r[q]
            counts[1] += 1
            fmag += math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    return sig, force, z, pairs[: counts[0]], counts, fmag


@keyed
@njit(cache=True)
def _bond_kernel(x, q, bint, rec, bst, sig, force, z):
    """Add the intact bonds (particles in id order) to ``sig``, ``force`` and ``z`` (as
    ``_interaction_kernel``): each bond's force on particle 1 from its recorded loads (N, T,
    M_b, M_t, dashpots included: ``sim.bonds``) at the current geometry
    (``spheres.bonds.geometry.conjugate_loads``). Returns (their pairs (B, 2), Σ |f| [N])."""
    nb = bint.shape[0]
    pairs = np.zeros((nb, 2), np.int64)
    nbond = 0
    fmag = 0.0
    for b in range(nb):
        if bint[b, BL.I_INTACT] != 1:
            continue
        i = bint[b, BL.I_ID1]
        j = bint[b, BL.I_ID2]
        (ux, uy, uz, d, r1x, r1y, r1z, r2x, r2y, r2z, dtx, dty, dtz, s_, px, py, pz, theta,
         cc) = kinematics(x[i, 0], x[i, 1], x[i, 2], x[j, 0], x[j, 1], x[j, 2], q[i, 0], q[i, 1],
                        q[i, 2], q[i, 3], q[j, 0], q[j, 1], q[j, 2], q[j, 3], rec, b)
        f = conjugate_loads(bst[BL.S_FN, b], bst[BL.S_FT, b], bst[BL.S_FT + 1, b],
                            bst[BL.S_FT + 2, b], bst[BL.S_MB, b], bst[BL.S_MB + 1, b],
                            bst[BL.S_MB + 2, b], bst[BL.S_MT, b], ux, uy, uz, d, r1x, r1y,
                            r1z, r2x, r2y, r2z, s_, px, py, pz, cc)
        br = (x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2])
        for a in range(3):
            force[i, a] += f[a]
            force[j, a] -= f[a]
            for c in range(3):
                sig[a, c] += br[a] * f[c]
        z[i] += 1
        z[j] += 1
        pairs[nbond, 0] = i
        pairs[nbond, 1] = j
        nbond += 1
        fmag += math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    return pairs[:nbond], fmag


def _interactions(sim: Simulation) -> dict:
    """``_interaction_kernel`` on the current state of ``sim`` (raises unless current)."""
    _require_current(sim)
    p = sim.particles
    nw = len(sim.walls)
    wp = np.array([w.point for w in sim.walls], float).reshape(nw, 3)
    wg = np.array([w.geometry() for w in sim.walls], float).reshape(nw, NGEO)  # (no walls:
    # a (0, NGEO) table; -1 cannot be inferred from 0 elements)
    wm = np.array([-1 if w.material is None else sim.materials.index(w.material)
                   for w in sim.walls], np.int64)
    wv = np.zeros((nw, 3))
    for w, wall in enumerate(sim.walls):  # a few walls; their velocity may be f(t)
        wv[w] = wall.velocities(np.array([sim.time]))[0]
    sig, force, z, pairs, counts, fmag = _interaction_kernel(
        sim.contact.law, p.x, p.v, p.omega, p.radius, p.mass, p.material, sim._internal_pid,
        sim._start, sim._partner, sim._hist, sim._coefficients(), wp, wg, wv, wm,
        sim._wstart, sim._wlist, sim._wall_hist)
    b = sim.bonds
    bpairs, bmag = _bond_kernel(p.x, p.q, b.int, b.rec, b.st, sig, force, z)
    return {"sig": sig, "force": force, "z": z, "pairs": np.concatenate([pairs, bpairs]),
            "contacts": int(counts[0]), "bonds": len(bpairs), "walls": int(counts[1]),
            "fmag": float(fmag + bmag)}


# ---------------------------------------------------------------------------- stress
def stress(sim: Simulation, volume: float | None = None) -> np.ndarray:
    """Love–Weber average stress σ [Pa] (3, 3), **tension-positive**:

        σ_ab = 1/V Σ_p Σ_c (x_c - x_p)_a f_b

    over every particle p and every interaction c on it (touching contacts, intact bonds and
    wall contacts), f [N] the force on p at the contact point x_c [m], the middle of the
    overlap (``pair``'s lever arms). A pair or a bond (i, j) adds (x_j - x_i) ⊗ f_i (a bond's
    f_i from its recorded loads, ``sim.bonds``, at the current geometry); a wall contact
    l_i n ⊗ f_i. Moments (rolling, twisting, the bonds' couples) and body loads do not enter;
    in static
    equilibrium with no external torque σ is symmetric (no symmetrisation is applied).
    Between walls, the wall contacts' points lie half an overlap behind the walls: for V
    the volume between the walls, σ of a static sample exceeds the wall pressure by the
    relative amount (mean wall overlap)/(wall spacing).

    Parameters
    ----------
    sim : Simulation
        The 3D simulation, its forces current.
    volume : float, optional
        The sample's volume V [m³], > 0 (e.g. between the walls); default the spheres'
        bounding box.

    Returns
    -------
    numpy.ndarray
        σ [Pa], shape (3, 3).
    """
    it = _interactions(sim)
    if volume is None:
        b = _bounding_box(sim)
        volume = (b[1] - b[0]) * (b[3] - b[2]) * (b[5] - b[4])
    return it["sig"] / positive("volume", volume)


# ---------------------------------------------------------------------------- coordination
def coordination_number(sim: Simulation, min_contacts: int = MECHANICAL_MIN_CONTACTS,
                        iterate: bool = False) -> dict:
    """Coordination numbers of the sphere network (walls excluded).

    ``mean`` = 2 C / N (C touching contacts and intact bonds, N spheres); ``mechanical``: the
    mean contacts
    of the spheres that are not rattlers, a rattler having fewer than ``min_contacts``
    contacts (default 4: a frictional sphere needs four to be held); not iterated by
    default (their contacts with rattlers count, as the 2D Thornton measure), or with
    ``iterate`` rattlers removed until none is left (``measure.reductions.coordination``).
    Also: ``contacts``, ``wall_contacts``, ``particles``, ``rattlers``, ``per_particle``.

    Parameters
    ----------
    sim : Simulation
        The 3D simulation, its contact list current.
    min_contacts : int, optional
        Fewest contacts of a sphere that is not a rattler [-]; default 4.
    iterate : bool, optional
        Remove rattlers repeatedly; default False.

    Returns
    -------
    dict
        ``mean`` and ``mechanical`` [-], the counts above.
    """
    it = _interactions(sim)
    z = coordination(it["z"], it["contacts"] + it["bonds"], int(min_contacts),
                     it["pairs"] if iterate else None)
    return {"mean": z["mean"], "mechanical": z["mechanical"], "contacts": it["contacts"],
            "bonds": it["bonds"], "wall_contacts": it["walls"], "particles": sim.particles.n,
            "rattlers": z["rattlers"], "per_particle": it["z"]}


# ---------------------------------------------------------------------------- forces
def unbalanced_force_ratio(sim: Simulation) -> float:
    """Unbalanced force [-] (YADE's): mean |net force| of the free spheres (no velocity
    component prescribed) over the mean magnitude of the contact and wall forces; 0 in
    static equilibrium, NaN with no free sphere (``measure.reductions.force_ratio``).

    Parameters
    ----------
    sim : Simulation
        The 3D simulation, its forces current.

    Returns
    -------
    float
        The ratio [-].
    """
    it = _interactions(sim)
    p = sim.particles
    free = (p.dof & (FIX_X | FIX_Y | FIX_Z)) == 0
    if not free.any():
        return math.nan
    mean_net = float(np.mean(np.linalg.norm(p.force[free], axis=1)))
    return force_ratio(mean_net, it["fmag"], it["contacts"] + it["bonds"] + it["walls"])
