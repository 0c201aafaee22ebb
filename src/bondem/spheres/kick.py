"""The particle passes of velocity Verlet for spheres (kick–drift–kick):

* ``start_step``: v += dt/2 F/m, ω += dt/2 T/I (the first half kick, with the forces of the
  last step), x += dt v, q <- exp(ω dt) ⊗ q renormalised (``quaternion.drift_block``:
  the exact rotation of a constant ω over the step, ω in the world frame at the half step:
  spheres have isotropic inertia, so ω obeys I dω/dt = T in the world frame);
* ``finish_step``: the particle's pair forces summed in the list's fixed order
  (``spheres.forces``), its walls, gravity and external loads, then (``kick``) the second
  half kick.

Cundall's local damping acts per DOF, f - α |f| sign(v), on both half kicks, and dissipates
α |f| |v| dt/2 per half kick. A prescribed DOF (``dof`` bits) keeps its velocity: forces do
not move it, gravity does not act on it, and the driver's work is the trapezoid of the
reaction over the two half steps, as in 2D.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..engine.particles import _local_damping  # Cundall's damping: the 2D law, shared
from ..kernel_cache import keyed
from .bonds.kernel import bond_loads
from .forces import wall_contacts, wall_reach
from .layout import BLOCK, EB_DMAX, EB_EXT, EB_GRAV, EB_LOCAL, EB_STEP, EB_WALL
from .quaternion import DRIFT_LANES, DRIFT_ROWS, drift_block

if BLOCK > DRIFT_LANES:  # (a block's orientations drift as one: ``start_step``)
    raise ImportError(f"spheres.layout.BLOCK = {BLOCK} exceeds quaternion.DRIFT_LANES = "
                      f"{DRIFT_LANES}")


@njit(cache=True, inline="always")
def _half_kick(vel, f, fext, inv_m, fixed, alpha, h):
    """One DOF's half kick: (new velocity, local damping, prescribed work of this half)."""
    if fixed:
        return vel, 0.0, -(f - fext) * vel * h
    f2, e = _local_damping(f, vel, alpha, h)
    return vel + h * inv_m * f2, e, 0.0


@keyed
@njit(cache=True, parallel=True)
def start_step(x, v, q, omega, force, torque, mass, inertia, dof, fext, text, xbuild, alpha,
               dt, eblock):
    """The first half of a step (module doc); per block into ``eblock``: local damping,
    prescribed work, largest squared displacement since the last rebuild and of this step
    (the stored positions' difference: exact). Returns the two maxima [m²]."""
    n = x.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    h = 0.5 * dt
    for b in prange(nb):
        eloc = 0.0
        wext = 0.0
        dm = 0.0
        ds = 0.0
        lo = b * BLOCK
        hi = min(n, lo + BLOCK)
        for i in range(lo, hi):
            fl = dof[i]
            inv_m = 1.0 / mass[i]
            inv_i = 1.0 / inertia[i]
            for c in range(3):
                nv, e, we = _half_kick(v[i, c], force[i, c], fext[i, c], inv_m,
                                       fl & (1 << c), alpha, h)
                v[i, c] = nv
                eloc += e
                wext += we
                nw, e, we = _half_kick(omega[i, c], torque[i, c], text[i, c], inv_i,
                                       fl & (8 << c), alpha, h)
                omega[i, c] = nw
                eloc += e
                wext += we
            d2 = 0.0
            s2 = 0.0
            for c in range(3):
                old = x[i, c]
                x[i, c] = old + dt * v[i, c]
                dd = x[i, c] - xbuild[i, c]
                d2 += dd * dd
                st = x[i, c] - old
                s2 += st * st
            dm = max(dm, d2)
            ds = max(ds, s2)
        # the orientations of the block, in SIMD lanes (``quaternion.drift_block``)
        drift_block(q, omega, lo, hi - lo, dt, np.empty(DRIFT_ROWS * DRIFT_LANES))
        eblock[b, EB_LOCAL] = eloc
        eblock[b, EB_EXT] = wext
        eblock[b, EB_DMAX] = dm
        eblock[b, EB_STEP] = ds
    return eblock[:nb, EB_DMAX].max(), eblock[:nb, EB_STEP].max()


@njit(cache=True, inline="always")
def particle_tail(i, v, omega, force, torque, mass, inertia, dof, fext, text, gravity, alpha,
                  dt, kick, fx, fy, fz, tx, ty, tz):
    """The end of particle i's step once (fx ... tz) holds its bond, pair and wall loads:
    gravity and external loads into ``force``/``torque``, then, with ``kick``, the second
    half kick. Returns its (local damping, prescribed and external work, gravity work) [J]
    for the block partials. One function for the parallel pass (``finish_step``) and the
    serial one (``spheres.serial``): the same operations."""
    h = 0.5 * dt
    force[i, 0] = fx
    force[i, 1] = fy
    force[i, 2] = fz
    torque[i, 0] = tx
    torque[i, 1] = ty
    torque[i, 2] = tz
    eloc = 0.0
    wext = 0.0
    wg = 0.0
    fl = dof[i]
    mi = mass[i]
    for c in range(3):
        if fl & (1 << c):  # the driver supplies the reaction
            wext -= force[i, c] * v[i, c] * h
            force[i, c] += fext[i, c]
        else:
            g = mi * gravity[c]
            force[i, c] += g + fext[i, c]
            wg += g * v[i, c] * dt
            wext += fext[i, c] * v[i, c] * dt
        if fl & (8 << c):
            wext -= torque[i, c] * omega[i, c] * h
        else:
            wext += text[i, c] * omega[i, c] * dt
        torque[i, c] += text[i, c]
    if kick:
        inv_m = 1.0 / mi
        inv_i = 1.0 / inertia[i]
        for c in range(3):
            if not fl & (1 << c):
                f2, e = _local_damping(force[i, c], v[i, c], alpha, h)
                v[i, c] += h * inv_m * f2
                eloc += e
            if not fl & (8 << c):
                t2, e = _local_damping(torque[i, c], omega[i, c], alpha, h)
                omega[i, c] += h * inv_i * t2
                eloc += e
    return eloc, wext, wg


@keyed
@njit(cache=True, parallel=True)
def finish_step(law, x, v, omega, force, torque, radius, mass, inertia, mat, dof, fext,
                text, start, rstart, rpair, fpair, tpi, tpj, wall_p, wall_geo, wall_v,
                wall_mat, wstart, wlist, wall_hist, coef, gravity, alpha, dt, step_disp,
                kick, eblock, wblock, pstart, pent, bload):
    """The second half of a step (module doc): the net force and torque of each particle
    (its bonds, in bond order: ``spheres.bonds.kernel.bond_loads``; the pairs where it is
    the partner, then those it owns, each in the list's order; walls, gravity, loads) into
    ``force``/``torque``, then, with ``kick``, the second half kick (``particle_tail``).
    Adds the walls' dissipation, local damping and prescribed work to the block partials
    ``eblock`` (set by ``start_step`` and ``pair_forces``), sets the gravity and load
    work; the walls' reactions per block into ``wblock``. ``dt`` = 0: a probe.
    ``step_disp`` [m]: the largest displacement of this step (< 0: unknown), which lets a
    wall far from a particle skip its history row (``forces.wall_contacts``).

    The order of the sums is the serial pass's (``spheres.serial.serial_forces``: a pair's
    loads reach its partner before its owner, owners in order), so that both give the same
    bits."""
    n = x.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    nw = wall_p.shape[0]
    reach = wall_reach(wall_v, dt, step_disp)
    for b in prange(nb):
        for w in range(nw):
            for c in range(3):
                wblock[b, w, c] = 0.0
        for c in range(5):
            eblock[b, EB_WALL + c] = 0.0
        eloc = 0.0
        wext = 0.0
        wg = 0.0
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            fx, fy, fz, tx, ty, tz = bond_loads(i, pstart, pent, bload, 0.0, 0.0, 0.0, 0.0,
                                                0.0, 0.0)
            for r in range(rstart[i], rstart[i + 1]):
                k = rpair[r]
                fx -= fpair[k, 0]
                fy -= fpair[k, 1]
                fz -= fpair[k, 2]
                tx += tpj[k, 0]
                ty += tpj[k, 1]
                tz += tpj[k, 2]
            for k in range(start[i], start[i + 1]):
                fx += fpair[k, 0]
                fy += fpair[k, 1]
                fz += fpair[k, 2]
                tx += tpi[k, 0]
                ty += tpi[k, 1]
                tz += tpi[k, 2]
            if nw:
                fx, fy, fz, tx, ty, tz = wall_contacts(
                    law, i, b, x, v, omega, radius, mass, mat, wall_p, wall_geo, wall_v,
                    wall_mat, wstart, wlist, wall_hist, coef, dt, reach, wblock, eblock, fx,
                    fy, fz, tx, ty, tz)
            el, we, g = particle_tail(i, v, omega, force, torque, mass, inertia, dof, fext,
                                      text, gravity, alpha, dt, kick, fx, fy, fz, tx, ty, tz)
            eloc += el
            wext += we
            wg += g
        eblock[b, EB_LOCAL] += eloc
        eblock[b, EB_EXT] += wext
        eblock[b, EB_GRAV] = wg
