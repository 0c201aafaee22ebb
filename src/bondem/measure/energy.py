"""Energy bookkeeping: kinetic and elastic terms computed from the state, work and dissipation
accumulated by the step kernels (see ``engine.E_*``)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from .. import engine
from ..bonds import layout as BL
from ..contact.normal import HERTZ, LUDING, elastic_normal_energy, luding_k2, luding_potential
from ..contact.pair import (
    C_K2,
    C_KC,
    C_KN,
    C_KR,
    C_KT,
    C_PHIF,
    H_BOND,
    H_DMAX,
    H_FT,
    H_MR,
    contact_reach,
)
from ..kernel_cache import keyed
from ..shapes import wall_gap

if TYPE_CHECKING:
    from ..simulation import Simulation


@njit(cache=True, inline="always")
def _spring_energies(law, c, ov, r_eff, ft, mr, dmax):
    if law == LUDING:
        k2 = luding_k2(c[C_KN], c[C_K2], c[C_PHIF], r_eff, dmax)
        en = luding_potential(c[C_KN], k2, c[C_KC], dmax, ov)
    else:
        en = elastic_normal_energy(law, c[C_KN], ov, r_eff)
    kt = c[C_KT] * (math.sqrt(r_eff * ov) if law == HERTZ else 1.0)
    et = 0.5 * ft * ft / kt if kt > 0.0 else 0.0
    er = 0.5 * mr * mr / c[C_KR] if c[C_KR] > 0.0 else 0.0
    return en, et, er


@keyed  # compiles in other files' code and constants (kernel_cache.py)
@njit(cache=True)
def elastic_energy(x, radius, mat, start, partner, hist, idx, law, coef, wall_p, wall_geo,
                   wall_mat, wall_hist, pshift, img):
    """(normal, tangential, rolling) elastic energy [J] of pair and wall contacts.

    The list is in the last run's internal order; ``idx[a]`` is the current row of its
    particle a. In a periodic cell (``img`` not empty) the partner acts from its image
    x_j + img[pshift[k]].
    """
    en = et = er = 0.0
    n = idx.shape[0]
    for a in range(n):
        i = idx[a]
        for k in range(start[a], start[a + 1]):
            if hist[k, H_BOND] < 0.0:
                continue  # a bonded pair: its energy is the bond's
            j = idx[partner[k]]
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            if img.shape[0]:
                dx -= img[pshift[k], 0]
                dy -= img[pshift[k], 1]
            rs = radius[i] + radius[j]
            ov = contact_reach(radius[i], radius[j], hist[k, H_BOND]) - math.sqrt(dx * dx + dy * dy)
            if ov <= 0.0:
                continue
            e1, e2, e3 = _spring_energies(law, coef[mat[i], mat[j]], ov,
                                          radius[i] * radius[j] / rs, hist[k, H_FT],
                                          hist[k, H_MR] if hist.shape[1] > H_MR else 0.0,
                                          hist[k, H_DMAX] if law == LUDING else 0.0)
            en += e1
            et += e2
            er += e3
    for i in range(x.shape[0]):
        for w in range(wall_p.shape[0]):
            ov, r_eff = wall_gap(x, radius, wall_p, wall_geo, i, w)[3:]
            if ov <= 0.0:
                continue
            wm = wall_mat[w] if wall_mat[w] >= 0 else mat[i]
            e1, e2, e3 = _spring_energies(law, coef[mat[i], wm], ov, r_eff,
                                          wall_hist[i, w, H_FT],
                                          wall_hist[i, w, H_MR]
                                          if wall_hist.shape[2] > H_MR else 0.0,
                                          wall_hist[i, w, H_DMAX] if law == LUDING else 0.0)
            en += e1
            et += e2
            er += e3
    return en, et, er


@keyed  # compiles in other files' code and constants (kernel_cache.py)
@njit(cache=True)
def _touching(x, radius, start, partner, hist, idx, pid, pshift, img):
    n = idx.shape[0]
    cnt = 0
    for a in range(n):
        for k in range(start[a], start[a + 1]):
            i, j = idx[a], idx[partner[k]]
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            if img.shape[0]:
                dx -= img[pshift[k], 0]
                dy -= img[pshift[k], 1]
            off = hist[k, H_BOND]
            if off >= 0.0 and math.sqrt(dx * dx + dy * dy) < contact_reach(radius[i], radius[j],
                                                                            off):
                cnt += 1
    out_ij = np.empty((cnt, 2), np.int64)
    out_f = np.empty((cnt, 4))
    c = 0
    for a in range(n):
        for k in range(start[a], start[a + 1]):
            i, j = idx[a], idx[partner[k]]
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            if img.shape[0]:
                dx -= img[pshift[k], 0]
                dy -= img[pshift[k], 1]
            off = hist[k, H_BOND]
            ov = contact_reach(radius[i], radius[j], off) - math.sqrt(dx * dx + dy * dy)
            if ov > 0.0 and off >= 0.0:
                out_ij[c, 0] = pid[i]
                out_ij[c, 1] = pid[j]
                out_f[c, 0] = ov
                out_f[c, 1] = hist[k, H_FT]
                out_f[c, 2] = hist[k, H_MR] if hist.shape[1] > H_MR else 0.0
                out_f[c, 3] = hist[k, H_DMAX] if hist.shape[1] > H_DMAX else 0.0
                c += 1
    return out_ij, out_f


def contact_table(p, start, partner, hist, internal_pid, pshift, img) -> dict[str, np.ndarray]:
    """Touching non-bonded pairs; see ``Simulation.contacts``."""
    ij, f = _touching(p.x, p.radius, start, partner, hist, internal_pid, p.id, pshift, img)
    return {"i": ij[:, 0], "j": ij[:, 1], "overlap": f[:, 0], "ft": f[:, 1], "moment": f[:, 2],
            "dmax": f[:, 3]}


def bond_elastic_energy(bonds) -> float:
    """Elastic energy stored in intact bonds [J] (with damage and plastic displacements)."""
    if len(bonds) == 0:
        return 0.0
    st, par = bonds.state, bonds.par
    kn, kt, kr = par[:, BL.P_KN], par[:, BL.P_KT], par[:, BL.P_KR]
    dn = st[:, BL.S_DN] - st[:, BL.S_DPN]
    dt = st[:, BL.S_DT] - st[:, BL.S_DPT]
    th = st[:, BL.S_TH] - st[:, BL.S_DPR]
    f = 1.0 - st[:, BL.S_ETA]
    tension = np.where(dn > 0.0, 0.5 * kn * dn**2, 0.0)
    e = f * (tension + 0.5 * kt * dt**2 + 0.5 * kr * th**2) + (0.5 * kn * dn**2 - tension)
    return float(np.sum(e[bonds.intact]))


def energy_terms(sim: Simulation) -> dict[str, float]:
    p = sim.particles
    ke_t = 0.5 * float(np.sum(p.mass * np.sum(p.v**2, axis=1)))
    ke_r = 0.5 * float(np.sum(p.inertia * p.omega**2))
    en = et = er = 0.0
    if sim._list_valid:
        wp, wn, wm = sim._wall_arrays()
        en, et, er = elastic_energy(p.x, p.radius, p.material, sim._start, sim._partner,
                                    sim._hist, sim._internal_pid, sim.contact.law,
                                    sim._coefficients(), wp, wn, wm, sim._wall_hist,
                                    sim._pshift, sim._cell_images())
    e = sim._energy
    out = {
        "kinetic_translational": ke_t,
        "kinetic_rotational": ke_r,
        "elastic_normal": en,
        "elastic_tangential": et,
        "elastic_rolling": er,
        "work_gravity": float(e[engine.W_GRAV]),
        "work_external": float(e[engine.W_EXT]),
        "dissipated_damping": float(e[engine.E_DAMP]),
        "dissipated_friction": float(e[engine.E_SLIP]),
        "dissipated_rolling": float(e[engine.E_ROLL]),
        "dissipated_local_damping": float(e[engine.E_LOCAL]),
        "dissipated_plastic_contacts": float(e[engine.E_HYST]),
    }
    out["elastic_bonds"] = bond_elastic_energy(sim.bonds)
    be = sim._benergy
    out["dissipated_bond_damping"] = float(be[BL.B_DAMP])
    out["dissipated_bond_damage"] = float(be[BL.B_DAMAGE])
    out["dissipated_bond_plastic"] = float(be[BL.B_PLASTIC])
    out["released_bond_breaks"] = float(be[BL.B_BREAK])
    out["kinetic"] = ke_t + ke_r
    out["elastic"] = en + et + er + out["elastic_bonds"]
    out["dissipated"] = (out["dissipated_damping"] + out["dissipated_friction"]
                         + out["dissipated_rolling"] + out["dissipated_local_damping"]
                         + out["dissipated_plastic_contacts"]
                         + out["dissipated_bond_damping"] + out["dissipated_bond_damage"]
                         + out["dissipated_bond_plastic"] + out["released_bond_breaks"])
    out["work"] = out["work_gravity"] + out["work_external"]
    if sim._cellv.shape[0]:  # the periodic cell's boundary (bondem.periodic_cell.cell)
        out["work_cell"] = float(e[engine.W_CELL])
        out["work"] += out["work_cell"]
    out["balance"] = out["kinetic"] + out["elastic"] + out["dissipated"] - out["work"]
    return out
