"""The particle update of velocity Verlet: local (Cundall) damping, the half kicks and the
drift, the first half of a step (``first_half``, or fused into the previous step's second half
by ``particle_chunk``), gravity and external loads, prescribed DOFs and their work."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..kernel_cache import keyed
from ..periodic_cell.cell import CV_A, CV_AFFINE, CV_E, CV_G, CV_S
from .layout import (
    BLOCK,
    EB_DMAX,
    EB_NEXT_CELL,
    EB_NEXT_EXT,
    EB_NEXT_LOCAL,
    FIX_ROT,
    FIX_X,
    FIX_Y,
)


@njit(cache=True, inline="always")
def _local_damping(f, vel, alpha, dt):
    """Cundall's non-viscous local damping f - α|f| sign(v); returns (f', dissipated).

    Branch-free in the sign of v (selects, not jumps): velocity signs are random, and a
    mispredicted branch per DOF and half-step cost more than the rest of the update."""
    if alpha == 0.0:
        return f, 0.0
    fd = alpha * abs(f)
    sgn = np.float64(vel > 0.0) - np.float64(vel < 0.0)
    return f - fd * sgn, fd * abs(vel) * dt


@njit(cache=True, inline="always")
def _free_kick(vx, vy, wi, fx, fy, tq, h_m, h_i, alpha, h):
    """Half-kick of a particle without prescribed DOFs: the velocities after it and the
    local damping dissipation (the same operations as ``_kick_drift``'s)."""
    if alpha == 0.0:
        return vx + h_m * fx, vy + h_m * fy, wi + h_i * tq, 0.0
    fx2, ex = _local_damping(fx, vx, alpha, h)
    fy2, ey = _local_damping(fy, vy, alpha, h)
    tq2, ew = _local_damping(tq, wi, alpha, h)
    return vx + h_m * fx2, vy + h_m * fy2, wi + h_i * tq2, ex + ey + ew


@njit(cache=True, inline="always")
def _kick_drift(i, x, v, theta, omega, force, torque, dof, fext, text, xbuild, fx, fy, tq,
                h_m, h_i, alpha, h, dt):
    """First half of a step for particle i: v += dt/2 F/m, x += dt v, forces zeroed.

    ``h_m`` = (dt/2)/m, ``h_i`` = (dt/2)/I. Returns (local damping dissipation, external
    work of the prescribed DOFs, squared displacement since the last rebuild). A prescribed
    DOF: the driver's work uses the trapezoid of the old and new reaction (this half, then
    the other half in the second half of the step)."""
    fl = dof[i]
    eloc = 0.0
    wext = 0.0
    if not fl & FIX_X:
        f2, e = _local_damping(fx, v[i, 0], alpha, h)
        eloc += e
        v[i, 0] += h_m * f2
    else:
        wext -= (fx - fext[i, 0]) * v[i, 0] * h
    if not fl & FIX_Y:
        f2, e = _local_damping(fy, v[i, 1], alpha, h)
        eloc += e
        v[i, 1] += h_m * f2
    else:
        wext -= (fy - fext[i, 1]) * v[i, 1] * h
    if not fl & FIX_ROT:
        t2, e = _local_damping(tq, omega[i], alpha, h)
        eloc += e
        omega[i] += h_i * t2
    else:
        wext -= (tq - text[i]) * omega[i] * h
    x[i, 0] += dt * v[i, 0]
    x[i, 1] += dt * v[i, 1]
    theta[i] += dt * omega[i]
    force[i, 0] = 0.0
    force[i, 1] = 0.0
    torque[i] = 0.0
    ddx = x[i, 0] - xbuild[i, 0]
    ddy = x[i, 1] - xbuild[i, 1]
    return eloc, wext, ddx * ddx + ddy * ddy


@keyed
@njit(cache=True, parallel=True)
def first_half(x, v, theta, omega, force, torque, mass, inertia, dof, fext, text, xbuild,
               alpha, dt, eblock):
    """The first half of a step on its own (the first step of a call; later steps have it
    fused into the previous ``second_half``). Returns the largest squared displacement
    since the last rebuild."""
    n = x.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    h = 0.5 * dt
    for b in prange(nb):
        dm = 0.0
        eloc = 0.0
        wext = 0.0
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            el, we, d2 = _kick_drift(i, x, v, theta, omega, force, torque, dof, fext, text,
                                     xbuild, force[i, 0], force[i, 1], torque[i],
                                     h / mass[i], h / inertia[i], alpha, h, dt)
            eloc += el
            wext += we
            dm = max(dm, d2)
        eblock[b, EB_DMAX] = dm
        eblock[b, EB_NEXT_LOCAL] = eloc
        eblock[b, EB_NEXT_EXT] = wext
    return eblock[:nb, EB_DMAX].max()


@njit(cache=True, inline="always")
def _sllod(vx, vy, m, cellv):
    """v <- E v, E = exp(-L dt) (the exact flow of m dv/dt = -m L v over a step, applied
    once per step, between the first half kick and the drift); returns the new velocity
    and the kinetic energy it changed [J] (the cell's work)."""
    ex = cellv[CV_E] * vx + cellv[CV_E + 1] * vy
    ey = cellv[CV_E + 2] * vx + cellv[CV_E + 3] * vy
    # |E v|² - |v|² = vᵀ (EᵀE - I) v: no cancellation of two nearly equal squares
    q = cellv[CV_S] * vx * vx + 2.0 * cellv[CV_S + 1] * vx * vy + cellv[CV_S + 2] * vy * vy
    return ex, ey, 0.5 * m * q


@njit(cache=True, inline="always")
def _affine_drift(i, x, vx, vy, xbuild, cellv, dt):
    """x <- x + dt v + dt L x (the SLLOD drift; dt L is CV_A); returns the squared
    displacement about the affine map since the last rebuild, |x - (I + G) x_build|²."""
    x0 = x[i, 0]
    y0 = x[i, 1]
    xi = x0 + dt * vx + (cellv[CV_A] * x0 + cellv[CV_A + 1] * y0)
    yi = y0 + dt * vy + (cellv[CV_A + 2] * x0 + cellv[CV_A + 3] * y0)
    x[i, 0] = xi
    x[i, 1] = yi
    bx = xbuild[i, 0]
    by = xbuild[i, 1]
    ddx = xi - bx - (cellv[CV_G] * bx + cellv[CV_G + 1] * by)
    ddy = yi - by - (cellv[CV_G + 2] * bx + cellv[CV_G + 3] * by)
    return ddx * ddx + ddy * ddy


@njit(cache=True, inline="always")
def _periodic_first_half(i, x, theta, vx, vy, wi, fx, fy, tq, mi, h_m, h_i, xbuild, cellv,
                         alpha, h, dt, affine):
    """The first half of a step of a free particle in the periodic cell, the one sequence of
    ``first_half_periodic`` and of the drift fused into ``periodic_chunk``: the half kick,
    then (``affine``: L != 0) the SLLOD factor and the affine drift, else the plain drift.
    Returns (vx, vy, ω, local damping, the cell's work, squared displacement since the last
    rebuild); writes x and θ."""
    vx, vy, wi, el = _free_kick(vx, vy, wi, fx, fy, tq, h_m, h_i, alpha, h)
    wc = 0.0
    if affine:
        vx, vy, wc = _sllod(vx, vy, mi, cellv)
        d2 = _affine_drift(i, x, vx, vy, xbuild, cellv, dt)
    else:
        xi = x[i, 0] + dt * vx
        yi = x[i, 1] + dt * vy
        x[i, 0] = xi
        x[i, 1] = yi
        ddx = xi - xbuild[i, 0]
        ddy = yi - xbuild[i, 1]
        d2 = ddx * ddx + ddy * ddy
    theta[i] += dt * wi
    return vx, vy, wi, el, wc, d2


@njit(cache=True, inline="always")
def periodic_chunk(i0, i1, x, v, theta, omega, force, torque, mass, inertia, xbuild, cellv,
                   alpha, h, dt, kick, drift, eloc, eloc_next, wcell_next, disp2):
    """``particle_chunk`` in the periodic cell (free particles only: no gravity, loads or
    prescribed DOFs there): the half kicks, the SLLOD factor, the affine drift (a cell at
    rest, L = 0, skips the last two: E = I, no drift, G = 0 to round-off)."""
    affine = cellv[CV_AFFINE] != 0.0
    for i in range(i0, i1):
        fx = force[i, 0]
        fy = force[i, 1]
        tq = torque[i]
        mi = mass[i]
        vx = v[i, 0]
        vy = v[i, 1]
        wi = omega[i]
        if kick:
            h_m = h / mi
            h_i = h / inertia[i]
            vx, vy, wi, e = _free_kick(vx, vy, wi, fx, fy, tq, h_m, h_i, alpha, h)
            if alpha != 0.0:  # (no chain of additions of zeros)
                eloc += e
            if drift:
                vx, vy, wi, el, wc, d2 = _periodic_first_half(
                    i, x, theta, vx, vy, wi, fx, fy, tq, mi, h_m, h_i, xbuild, cellv, alpha,
                    h, dt, affine)
                if alpha != 0.0:
                    eloc_next += el
                if affine:
                    wcell_next += wc
                disp2 = max(disp2, d2)
                fx = 0.0
                fy = 0.0
                tq = 0.0
            v[i, 0] = vx
            v[i, 1] = vy
            omega[i] = wi
        force[i, 0] = fx
        force[i, 1] = fy
        torque[i] = tq
    return eloc, eloc_next, wcell_next, disp2


@keyed
@njit(cache=True, parallel=True)
def first_half_periodic(x, v, theta, omega, force, torque, mass, inertia, xbuild, cellv,
                        alpha, dt, eblock):
    """``first_half`` in the periodic cell (see ``periodic_chunk``)."""
    n = x.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    h = 0.5 * dt
    affine = cellv[CV_AFFINE] != 0.0
    for b in prange(nb):
        dm = 0.0
        eloc = 0.0
        wcell = 0.0
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            vx, vy, wi, el, wc, d2 = _periodic_first_half(
                i, x, theta, v[i, 0], v[i, 1], omega[i], force[i, 0], force[i, 1], torque[i],
                mass[i], h / mass[i], h / inertia[i], xbuild, cellv, alpha, h, dt, affine)
            if alpha != 0.0:
                eloc += el
            if affine:
                wcell += wc
            dm = max(dm, d2)
            v[i, 0] = vx
            v[i, 1] = vy
            omega[i] = wi
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            torque[i] = 0.0
        eblock[b, EB_DMAX] = dm
        eblock[b, EB_NEXT_LOCAL] = eloc
        eblock[b, EB_NEXT_EXT] = 0.0
        eblock[b, EB_NEXT_CELL] = wcell
    return eblock[:nb, EB_DMAX].max()


@keyed
@njit(cache=True)
def is_plain(dof, fext, text):
    """True when no DOF is prescribed and no external load is set."""
    for i in range(dof.shape[0]):
        if dof[i] != 0 or fext[i, 0] != 0.0 or fext[i, 1] != 0.0 or text[i] != 0.0:
            return False
    return True


@njit(cache=True, inline="always")
def particle_chunk(i0, i1, x, v, theta, omega, force, torque, mass, inertia, dof, fext, text,
                   xbuild, gravity, alpha, h, dt, kick, drift, plain, eloc, wg, wext, eloc_next,
                   wext_next, disp2):
    """The particle pass of ``second_half`` over particles i0..i1-1 (their pair and wall
    forces are summed): gravity and external loads, then v += dt/2 F/m (if ``kick``), then
    (if ``drift``) the first half of the next step, the same operations per particle as
    ``first_half``. Returns the block's sums (local damping, gravity work, external work,
    the next step's local damping and external work, largest squared displacement since
    the last rebuild), ``eloc`` ... ``disp2`` added to in the particles' order.

    (Fewer than 30 arguments: CPython passes more as ``*args``, which numba cannot inline.)"""
    for i in range(i0, i1):
        fx = force[i, 0]
        fy = force[i, 1]
        tq = torque[i]
        mi = mass[i]
        if plain:
            gx = mi * gravity[0]
            gy = mi * gravity[1]
            fx += gx
            fy += gy
            vx = v[i, 0]
            vy = v[i, 1]
            wi = omega[i]
            wg += (gx * vx + gy * vy) * dt
            if kick:
                h_m = h / mi
                h_i = h / inertia[i]
                vx, vy, wi, e = _free_kick(vx, vy, wi, fx, fy, tq, h_m, h_i,
                                           alpha, h)
                if alpha != 0.0:  # (no chain of additions of zeros)
                    eloc += e
                if drift:  # _kick_drift without prescribed DOFs
                    vx, vy, wi, e = _free_kick(vx, vy, wi, fx, fy, tq, h_m, h_i,
                                               alpha, h)
                    if alpha != 0.0:
                        eloc_next += e
                    xi = x[i, 0] + dt * vx
                    yi = x[i, 1] + dt * vy
                    x[i, 0] = xi
                    x[i, 1] = yi
                    theta[i] += dt * wi
                    fx = 0.0
                    fy = 0.0
                    tq = 0.0
                    ddx = xi - xbuild[i, 0]
                    ddy = yi - xbuild[i, 1]
                    disp2 = max(disp2, ddx * ddx + ddy * ddy)
                v[i, 0] = vx
                v[i, 1] = vy
                omega[i] = wi
            force[i, 0] = fx
            force[i, 1] = fy
            torque[i] = tq
            continue
        fl = dof[i]
        if fl & FIX_X:
            wext -= fx * v[i, 0] * h  # the driver supplies the reaction
            fx += fext[i, 0]
        else:
            fx += mi * gravity[0] + fext[i, 0]
            wg += mi * gravity[0] * v[i, 0] * dt
            wext += fext[i, 0] * v[i, 0] * dt
        if fl & FIX_Y:
            wext -= fy * v[i, 1] * h
            fy += fext[i, 1]
        else:
            fy += mi * gravity[1] + fext[i, 1]
            wg += mi * gravity[1] * v[i, 1] * dt
            wext += fext[i, 1] * v[i, 1] * dt
        if fl & FIX_ROT:
            wext -= tq * omega[i] * h
            tq += text[i]
        else:
            tq += text[i]
            wext += text[i] * omega[i] * dt
        force[i, 0] = fx
        force[i, 1] = fy
        torque[i] = tq
        if kick:
            h_m = h / mi
            h_i = h / inertia[i]
            if not fl & FIX_X:
                f2, e = _local_damping(fx, v[i, 0], alpha, h)
                eloc += e
                v[i, 0] += h_m * f2
            if not fl & FIX_Y:
                f2, e = _local_damping(fy, v[i, 1], alpha, h)
                eloc += e
                v[i, 1] += h_m * f2
            if not fl & FIX_ROT:
                t2, e = _local_damping(tq, omega[i], alpha, h)
                eloc += e
                omega[i] += h_i * t2
            if drift:
                el, we, d2 = _kick_drift(i, x, v, theta, omega, force, torque, dof,
                                         fext, text, xbuild, fx, fy, tq, h_m, h_i,
                                         alpha, h, dt)
                eloc_next += el
                wext_next += we
                disp2 = max(disp2, d2)
    return eloc, wg, wext, eloc_next, wext_next, disp2
