"""Per-interaction and per-particle measurements: the normal force of each contact of
``sim.contacts()``, the wall contacts, and each disk's Love–Weber stress.

Conventions as ``bondem.measure`` (stress tension-positive, forces [N], lengths [m]); the
forces are those ``measure.stress`` sums (stored tangential, rolling and bond loads; normal
contact forces re-evaluated by the engine's own law with dt = 0), so

    Σ_p σ_p · π r_p² = σ · A        (σ = ``measure.stress(sim, area=A)``)

holds to round-off: every interaction adds its (x_c - x_p) ⊗ f to both of its particles
with one common point x_c (for a contact, the middle of the overlap; for a bond, the middle
of the gap or overlap of the two disks on the line of centres; for a wall, the point of the
wall nearest to the centre), so the pair's two terms add up to the branch term
(x_j - x_i) ⊗ f_i of the sample's sum; in a periodic cell the branch runs to j's image.

The per-particle stress is the disk's Love–Weber tensor divided by its own volume π r² t
(t = ``sim.thickness``): σ_p = 1/(π r_p² t) Σ_c (x_c - x_p) ⊗ f_c [Pa], the disk's share
(the pore space not included, so it is larger in magnitude than the sample's average by
about 1/(1 - porosity)).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..bonds import layout as BL
from ..kernel_cache import keyed
from . import _kernel_args
from .interaction_forces import bond_loads, pair_force, pair_touch, wall_contact, wall_gap

if TYPE_CHECKING:
    from ..simulation import Simulation

# columns of the wall-contact table
W_PART, W_WALL = 0, 1  # (int table) particle id, wall index
W_OV, W_FN, W_FT, W_M, W_CX, W_CY = range(6)  # (float table) overlap, fn, ft, moment, x_c


@njit(cache=True, inline="always")
def _add(sigp, p, rx, ry, fx, fy):
    sigp[p, 0, 0] += rx * fx
    sigp[p, 0, 1] += rx * fy
    sigp[p, 1, 0] += ry * fx
    sigp[p, 1, 1] += ry * fy


@keyed  # compiles in other files' code and constants (kernel_cache.py)
@njit(cache=True)
def _kernel(pid, x, v, theta, omega, radius, mass, mat, start, partner, hist, idx, law, coef,
            wall_p, wall_geo, wall_v, wall_mat, wall_hist, bint, bref, bst, pshift, img, lgrad,
            bond_off):
    """Returns ``sigp`` (n, 2, 2): Σ_c (x_c - x_p) ⊗ f_c of each particle (rows) [N m];
    ``cfn`` the normal force [N] of each touching non-bonded pair, in the order of
    ``energy._touching`` (``sim.contacts()``); ``wint`` (m, 2), ``wflt`` (m, 6): the wall
    contacts (columns ``W_*``). Arguments: ``pid`` (the ids, by row), then those of
    ``measure._interaction_kernel``."""
    n = x.shape[0]
    sigp = np.zeros((n, 2, 2))
    cnt = 0
    for a in range(idx.shape[0]):
        for k in range(start[a], start[a + 1]):
            if pair_touch(x, radius, hist, idx, partner, pshift, img, a, k, False)[0]:
                cnt += 1
    cfn = np.empty(cnt)
    c = 0
    for a in range(idx.shape[0]):
        for k in range(start[a], start[a + 1]):
            touching, i, j, _, _, nx, ny, ai, aj, fn, _, _, fx, fy = pair_force(
                x, v, omega, radius, mass, mat, hist, idx, partner, pshift, img, law, coef,
                lgrad, a, k, False)  # touching as energy._touching (reach - d > 0)
            if touching:
                _add(sigp, i, -ai * nx, -ai * ny, fx, fy)  # x_c - x_i = -a_i n
                _add(sigp, j, aj * nx, aj * ny, -fx, -fy)  # x_c - x_j = a_j n
                cfn[c] = fn
                c += 1
    for b in range(bint.shape[0]):
        if bint[b, BL.I_INTACT]:
            i, j, _, _, d, nx, ny, fx, fy, _, _ = bond_loads(x, theta, bint, bref, bst,
                                                             bond_off, b)
            ai = radius[i] - 0.5 * (radius[i] + radius[j] - d)
            aj = d - ai
            _add(sigp, i, -ai * nx, -ai * ny, fx, fy)
            _add(sigp, j, aj * nx, aj * ny, -fx, -fy)
    m = 0
    for i in range(n):
        for w in range(wall_p.shape[0]):
            if wall_gap(x, radius, wall_p, wall_geo, i, w)[3] > 0.0:
                m += 1
    wint = np.empty((m, 2), np.int64)
    wflt = np.empty((m, 6))
    c = 0
    for i in range(n):
        for w in range(wall_p.shape[0]):
            ov, nx, ny, dist, fn, ft, mr, fx, fy = wall_contact(
                x, v, omega, radius, mass, mat, law, coef, wall_p, wall_geo, wall_v, wall_mat,
                wall_hist, i, w)
            if ov > 0.0:
                _add(sigp, i, -dist * nx, -dist * ny, fx, fy)
                wint[c, W_PART] = pid[i]
                wint[c, W_WALL] = w
                wflt[c, W_OV] = ov
                wflt[c, W_FN] = fn
                wflt[c, W_FT] = ft
                wflt[c, W_M] = mr
                wflt[c, W_CX] = x[i, 0] - dist * nx
                wflt[c, W_CY] = x[i, 1] - dist * ny
                c += 1
    return sigp, cfn, wint, wflt


def interactions(sim: Simulation) -> dict[str, np.ndarray]:
    """Everything of the current state at once (one kernel pass), as the last force
    evaluation left it (raises ``BondemInputError`` otherwise: call
    ``sim.compute_forces()``):

    * ``stress`` (n, 2, 2) [Pa]: each particle's Love–Weber stress σ_p (rows in the order of
      ``sim.particles``), tension-positive, over its own volume π r² t (module docstring);
    * ``contact_fn`` (c,) [N]: the normal force of each pair of ``sim.contacts()`` (same
      rows), repulsive positive (Luding's law: negative in adhesive tension);
    * ``wall_particle``, ``wall`` (m,): particle id and wall index of each wall contact
      (overlap > 0); ``wall_overlap`` [m], ``wall_fn`` [N] (repulsive positive), ``wall_ft``
      [N], ``wall_moment`` [N m] (stored values), ``wall_point`` (m, 2) [m]: the contact
      point, on the wall.
    """
    sigp, cfn, wint, wflt = _kernel(sim.particles.id, *_kernel_args(sim))
    p = sim.particles
    volume = math.pi * p.radius**2 * sim.thickness
    return {"stress": sigp / volume[:, None, None], "contact_fn": cfn,
            "wall_particle": wint[:, W_PART], "wall": wint[:, W_WALL],
            "wall_overlap": wflt[:, W_OV], "wall_fn": wflt[:, W_FN], "wall_ft": wflt[:, W_FT],
            "wall_moment": wflt[:, W_M], "wall_point": wflt[:, W_CX:W_CY + 1]}


def particle_stress(sim: Simulation) -> np.ndarray:
    """Each particle's Love–Weber stress σ_p (n, 2, 2) [Pa], tension-positive, over its own
    volume π r² t (see the module docstring; rows in the order of ``sim.particles``)."""
    return interactions(sim)["stress"]


__all__ = ["interactions", "particle_stress"]
