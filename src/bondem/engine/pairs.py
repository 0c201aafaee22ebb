"""The pair contact forces: the loop over the Verlet list in strips of cell tiles, even
strips then odd ones (see the package docstring), one compiled kernel per contact law and
per kind of domain (walled, or the periodic cell: images and the affine velocity)."""

from __future__ import annotations

import math

from numba import njit, prange

from ..bonds.kernel import add_bond_loads
from ..contact.normal import LUDING
from ..contact.pair import H_BOND, H_DMAX, H_FD, H_FT, H_MR, contact_force, contact_reach
from ..kernel_cache import keyed
from ..periodic_cell.cell import CV_AFFINE, CV_L


def make_pair_forces(LAW: int, PERIODIC: bool = False, SERIAL: bool = False):
    """``pair_forces`` of the contact law ``LAW`` (and of the periodic cell if
    ``PERIODIC``), constants of the closure: the walled kernel has no image code.
    ``SERIAL``: its one-thread twin, compiled without ``parallel`` (the same bits:
    ``kernel_cache.serial_twin``)."""

    @njit(cache=True, parallel=not SERIAL)
    def pair_forces(x, v, omega, force, torque, radius, mass, mat, start, partner, hist, strips,
                    nstrip, coef, dt, estrip, pshift, img, cellv, bslot, boff):
        """Add the pair contact forces into ``force``/``torque`` (strip scheme, see module doc).

        First, in phase 0, each even strip's task adds the bonds' loads (``bslot``, ``boff``:
        ``bonds.kernel.add_bond_loads``) on the particles of its strip and the next: no other
        task of the phase touches those, and the next phase comes after, so every particle
        gets its bond loads before its pair loads, in bond order (the serial bond loop's).

        Only a law with a memory of the overlap (Luding) has the history column H_DMAX, and
        only a model with rolling resistance (or Luding's) the column H_MR.

        PERIODIC: partner j acts from its image x_j + img[pshift[k]], the relative velocity
        has the affine part L d (``bondem.cell``), and each strip sums its virial
        Σ f_i ⊗ (x_j + h s - x_i) into estrip[s, 4:8]."""
        luding = LAW == LUDING
        rolling = hist.shape[1] > H_MR
        single = coef.shape[0] == 1  # one material: no lookups of ``mat`` (memory traffic)
        for phase in range(2):
            nh = (nstrip - phase + 1) // 2
            for hs in prange(nh):
                s = 2 * hs + phase
                if phase == 0:
                    add_bond_loads(strips[s], strips[min(s + 2, nstrip)], force, torque,
                                   bslot, boff)
                e_damp = 0.0
                e_slip = 0.0
                e_roll = 0.0
                e_hyst = 0.0
                wxx = wxy = wyx = wyy = 0.0
                affine = False
                if PERIODIC:
                    l00, l01 = cellv[CV_L], cellv[CV_L + 1]
                    l10, l11 = cellv[CV_L + 2], cellv[CV_L + 3]
                    affine = cellv[CV_AFFINE] != 0.0  # (a cell at rest: no L d terms)
                for i in range(strips[s], strips[s + 1]):
                    xi = x[i, 0]
                    yi = x[i, 1]
                    vxi = v[i, 0]
                    vyi = v[i, 1]
                    wi = omega[i]
                    ri = radius[i]
                    mi = mass[i]
                    mati = 0 if single else mat[i]
                    fxi = 0.0
                    fyi = 0.0
                    ti = 0.0
                    for k in range(start[i], start[i + 1]):
                        off = hist[k, H_BOND]
                        if off < 0.0:
                            continue  # an intact bond carries the whole interaction
                        j = partner[k]
                        dx = xi - x[j, 0]
                        dy = yi - x[j, 1]
                        if PERIODIC:
                            c = pshift[k]
                            dx -= img[c, 0]
                            dy -= img[c, 1]
                        rj = radius[j]
                        rs = ri + rj
                        rc = contact_reach(ri, rj, off)
                        d2 = dx * dx + dy * dy
                        if d2 >= rc * rc:
                            if hist[k, H_FT] != 0.0 or hist[k, H_FD] != 0.0:
                                hist[k, H_FT] = 0.0  # the contact opened: forget its history
                                hist[k, H_FD] = 0.0
                            if rolling and hist[k, H_MR] != 0.0:
                                hist[k, H_MR] = 0.0
                            if luding:
                                hist[k, H_DMAX] = 0.0
                            continue
                        d = math.sqrt(d2)
                        inv_d = 1.0 / d
                        nx = dx * inv_d
                        ny = dy * inv_d
                        ov = rc - d
                        # lever arms to the middle of the geometric overlap: a_i + a_j = d,
                        # so the pair conserves angular momentum
                        ai = ri - 0.5 * (rs - d)
                        aj = rj - 0.5 * (rs - d)
                        dvx = vxi - v[j, 0]
                        dvy = vyi - v[j, 1]
                        if PERIODIC and affine:
                            dvx += l00 * dx + l01 * dy
                            dvy += l10 * dx + l11 * dy
                        wj = omega[j]
                        vn = dvx * nx + dvy * ny
                        vt = -dvx * ny + dvy * nx - ai * wi - aj * wj
                        mj = mass[j]
                        fn, ft, mr, dm, fd, ed, es, er, eh = contact_force(
                            LAW, coef[mati, 0 if single else mat[j]], ov, vn, vt, wi - wj,
                            mi * mj / (mi + mj),
                            ri * rj / rs, hist[k, H_FT], hist[k, H_MR] if rolling else 0.0,
                            hist[k, H_DMAX] if luding else 0.0, hist[k, H_FD], dt)
                        hist[k, H_FT] = ft
                        hist[k, H_FD] = fd
                        if rolling:
                            hist[k, H_MR] = mr
                        if luding:
                            hist[k, H_DMAX] = dm
                        e_damp += ed
                        e_slip += es
                        e_roll += er
                        e_hyst += eh
                        fx = fn * nx - ft * ny
                        fy = fn * ny + ft * nx
                        fxi += fx
                        fyi += fy
                        ti += mr - ai * ft
                        force[j, 0] -= fx
                        force[j, 1] -= fy
                        torque[j] -= mr + aj * ft
                        if PERIODIC:  # f_i ⊗ r_ij, r_ij = -d
                            wxx -= fx * dx
                            wxy -= fx * dy
                            wyx -= fy * dx
                            wyy -= fy * dy
                    force[i, 0] += fxi
                    force[i, 1] += fyi
                    torque[i] += ti
                estrip[s, 0] = e_damp
                estrip[s, 1] = e_slip
                estrip[s, 2] = e_roll
                estrip[s, 3] = e_hyst
                if PERIODIC:
                    estrip[s, 4] = wxx
                    estrip[s, 5] = wxy
                    estrip[s, 6] = wyx
                    estrip[s, 7] = wyy

    return keyed(pair_forces, LAW, PERIODIC, SERIAL)
