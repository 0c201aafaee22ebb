"""Energy books and the contact table of a 3D simulation (between runs: particles in id
order, the list in its internal order, ``_internal_pid`` mapping a list row to an id).

Kinetic energy ½ m v² + ½ I ω²; elastic energy of the current contacts from their history
(``pair.contact_energy``: the normal law's ∫ f dδ, and ½|f_t|²/k_t, ½|M_r|²/k_r,
½ M_tw²/k_tw); the work of gravity, of the external loads and prescribed DOFs, and of the
walls, and the energy dissipated by dashpots, slip, rolling, twisting, plastic hysteresis
and local damping, all accumulated by the kernels with the trapezoid of each step (second
order in dt). ``balance`` = kinetic + elastic + dissipated - work stays constant up to the
integration error."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..kernel_cache import keyed
from . import layout as L
from .bonds import layout as BL
from .forces import wall_gap
from .pair import H3_BOND, H3_FT, H3_MR, H3_MTW, H3_N, contact_energy
from .wall_list import wall_row

if TYPE_CHECKING:
    from .simulation import Simulation

ELASTIC = ("normal", "tangential", "rolling", "twisting")  # the springs of a contact
# the accumulated terms of ``Simulation.energy`` and their index in ``_energy``
BOOKS = (("work_gravity", L.W_GRAV), ("work_external", L.W_EXT), ("work_walls", L.W_WALL),
         ("dissipated_damping", L.E_DAMP), ("dissipated_friction", L.E_SLIP),
         ("dissipated_rolling", L.E_ROLL), ("dissipated_twisting", L.E_TWIST),
         ("dissipated_plastic_contacts", L.E_HYST),
         ("dissipated_local_damping", L.E_LOCAL))


@keyed
@njit(cache=True)
def _pair_rows(law, x, radius, mat, ipid, start, partner, hist, coef, out):
    """Per listed pair k: (overlap, elastic normal, tangential, rolling, twisting) into
    out[k] (overlap <= 0: not touching, energies 0)."""
    n = ipid.shape[0]
    for a in range(n):
        i = ipid[a]
        for k in range(start[a], start[a + 1]):
            j = ipid[partner[k]]
            off = hist[k, H3_BOND]
            d = math.sqrt((x[j, 0] - x[i, 0]) ** 2 + (x[j, 1] - x[i, 1]) ** 2
                          + (x[j, 2] - x[i, 2]) ** 2)
            rs = radius[i] + radius[j]
            ov = rs - off - d
            for c in range(5):
                out[k, c] = 0.0
            out[k, 0] = ov
            if off < 0.0 or ov <= 0.0:
                continue
            en, et, er, etw = contact_energy(law, coef[mat[i], mat[j]], hist, k, ov,
                                             radius[i] * radius[j] / rs)
            out[k, 1] = en
            out[k, 2] = et
            out[k, 3] = er
            out[k, 4] = etw


@keyed
@njit(cache=True)
def _wall_energy(law, x, radius, mat, ipid, wall_p, wall_geo, wall_mat, wstart, wlist,
                 wall_hist, coef):
    """Elastic energy (normal, tangential, rolling, twisting) [J] of the wall contacts (every
    sphere and wall that touch; the history of the walls' list, none if not listed)."""
    nw = wall_p.shape[0]
    out = np.zeros(4)
    h = np.zeros((1, wall_hist.shape[1]))
    for a in range(ipid.shape[0]):
        i = ipid[a]
        for w in range(nw):
            nx, ny, nz, ov, li, lj, r_eff = wall_gap(x, radius, wall_p, wall_geo, i, w)
            if ov <= 0.0:
                continue
            k = wall_row(wstart, wlist, a, w) if a < wstart.shape[0] - 1 else -1
            if k >= 0:
                h[0, :] = wall_hist[k, :]
            else:
                h[0, :] = 0.0
            wm = wall_mat[w] if wall_mat[w] >= 0 else mat[i]
            e = contact_energy(law, coef[mat[i], wm], h, 0, ov, r_eff)
            for c in range(4):
                out[c] += e[c]
    return out


def _listed(sim: Simulation):
    """(owner ids, partner ids, list rows, per-pair rows of ``_pair_rows``) of the list."""
    n = sim.particles.n
    npair = int(sim._info[L.I_NPAIR]) if sim._list_valid else 0
    out = np.zeros((npair, 5))
    if npair == 0 or sim._start.shape[0] < n + 1:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64), out
    ipid = sim._internal_pid
    p = sim.particles
    _pair_rows(sim.contact.law, p.x, p.radius, p.material, ipid, sim._start, sim._partner,
               sim._hist, sim._coefficients(), out)
    owner = np.repeat(np.arange(n), np.diff(sim._start[: n + 1]))
    return ipid[owner], ipid[sim._partner[:npair]], np.arange(npair), out


def contact_table(sim: Simulation) -> dict[str, np.ndarray]:
    """Touching pairs; see ``Simulation.contacts``."""
    i, j, k, rows = _listed(sim)
    touch = rows[:, 0] > 0.0
    if len(k):
        touch &= sim._hist[k, H3_BOND] >= 0.0
    i, j, k = i[touch], j[touch], k[touch]
    flip = np.where(i < j, 1.0, -1.0)  # the table's pair is (lower id, higher id)
    h = sim._hist
    out = {"i": np.minimum(i, j), "j": np.maximum(i, j), "overlap": rows[touch, 0],
           "normal": h[k, H3_N:H3_N + 3] * flip[:, None],
           "ft": h[k, H3_FT:H3_FT + 3] * flip[:, None]}
    if h.shape[1] > H3_MTW:
        out["moment_rolling"] = h[k, H3_MR:H3_MR + 3] * flip[:, None]
        out["moment_twisting"] = h[k, H3_MTW].copy()
    order = np.lexsort((out["j"], out["i"]))
    return {name: a[order] for name, a in out.items()}


def energy_terms(sim: Simulation) -> dict[str, float]:
    """The energy terms; see ``Simulation.energy``."""
    p = sim.particles
    ke_t = 0.5 * float(np.sum(p.mass * np.sum(p.v**2, axis=1)))
    ke_r = 0.5 * float(np.sum(p.inertia * np.sum(p.omega**2, axis=1)))
    el = np.zeros(4)
    if sim._list_valid:
        el += _listed(sim)[3][:, 1:].sum(axis=0)
        nw = len(sim.walls)
        if nw:
            wp = np.array([w.point for w in sim.walls], float).reshape(nw, 3)
            wg = np.array([w.geometry() for w in sim.walls]).reshape(nw, L.NGEO)
            wm = np.array([-1 if w.material is None else sim.materials.index(w.material)
                           for w in sim.walls], np.int64)
            el += _wall_energy(sim.contact.law, p.x, p.radius, p.material, sim._internal_pid,
                               wp, wg, wm, sim._wstart, sim._wlist, sim._wall_hist,
                               sim._coefficients())
    e = sim._energy
    b = sim.bonds
    bond_el = float(np.sum(b.st[BL.S_EEL, b.intact])) if len(b) else 0.0
    be = sim._benergy
    out = {"kinetic_translational": ke_t, "kinetic_rotational": ke_r}
    out |= {f"elastic_{name}": float(v) for name, v in zip(ELASTIC, el, strict=True)}
    out |= {name: float(e[k]) for name, k in BOOKS}
    out["elastic_bonds"] = bond_el
    out["dissipated_bond_damping"] = float(be[BL.B_DAMP])
    out["dissipated_bond_damage"] = float(be[BL.B_DAMAGE])
    out["dissipated_bond_plastic"] = float(be[BL.B_PLASTIC])
    out["released_bond_breaks"] = float(be[BL.B_BREAK])
    out["kinetic"] = ke_t + ke_r
    out["elastic"] = float(el.sum()) + bond_el
    out["dissipated"] = (sum(out[k] for k, _ in BOOKS if k.startswith("dissipated"))
                         + out["dissipated_bond_damping"] + out["dissipated_bond_damage"]
                         + out["dissipated_bond_plastic"] + out["released_bond_breaks"])
    out["work"] = out["work_gravity"] + out["work_external"] + out["work_walls"]
    out["balance"] = out["kinetic"] + out["elastic"] + out["dissipated"] - out["work"]
    return out
