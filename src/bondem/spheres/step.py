"""The compiled time steps of spheres: ``run_steps`` (every step between two Python
callbacks: kick and drift, rebuilds, pair forces, walls, kick, energies), which also
evaluates the forces of the current state without advancing (mode PROBE). The contact law is a
run-time argument: one compilation serves every law (the scalar laws branch on it)."""

from __future__ import annotations

import math

from numba import njit

from ..kernel_cache import keyed, serial_twin
from .bonds.kernel import bond_pass
from .bonds.table import refresh_bonds
from .forces import pair_forces
from .kick import finish_step, start_step
from .layout import (
    BLOWUP,
    CONTACT_TERMS,
    DONE,
    E_LOCAL,
    EB_EXT,
    EB_GRAV,
    EB_LOCAL,
    EB_WALL,
    MID_STEP,
    MID_STEP_WALLS,
    OVERFLOW,
    OVERFLOW_WALLS,
    PROBE,
    W_EXT,
    W_GRAV,
    W_WALL,
)
from .rebuild import rebuild
from .serial import serial_forces
from .wall_list import largest_displacement, refresh_wall_list, wall_list_stale


@keyed
@njit(cache=True)
def reduce_step(energy, eblock, nb, wblock, wall_force, wall_v, dt):
    """Fixed-order sums of the block partials into ``energy``; the walls' work over the
    step -(F_old + F_new)/2 · v dt (trapezoid of the reactions; ``wall_force``: F_old on
    entry, F_new on return)."""
    for b in range(nb):
        for c in range(5):
            energy[CONTACT_TERMS[c]] += eblock[b, c]
        for c in range(5):
            energy[CONTACT_TERMS[c]] += eblock[b, EB_WALL + c]
        energy[E_LOCAL] += eblock[b, EB_LOCAL]
        energy[W_GRAV] += eblock[b, EB_GRAV]
        energy[W_EXT] += eblock[b, EB_EXT]
    for w in range(wall_force.shape[0]):
        work = 0.0
        for c in range(3):
            f = 0.0
            for b in range(nb):
                f += wblock[b, w, c]
            work += (wall_force[w, c] + f) * wall_v[w, c]
            wall_force[w, c] = f
        energy[W_WALL] -= 0.5 * dt * work


@keyed
@njit(cache=True)
def run_steps(serial, law, nsteps, mode, dt, x, v, q, omega, force, torque, fext, text, radius,
              mass, inertia, mat, pid, dof, xbuild, wstart, wlist, wall_hist, wtravel, skin,
              start, partner, hist, pflag,
              pos_of_id, hist_flip, cell_start, rstart, rpair, info,
              fpair, tpi, tpj, coef, wall_p, wall_geo, wall_vt, wall_mat, wall_force,
              gravity, alpha, energy, eblock, wblock, step0, bint, brec, bst, bij, bload, bacc,
              bev, gev, pstart, pent, blog, binfo, benergy):
    """Advance ``nsteps`` velocity-Verlet steps; ``wall_vt[k]``: the wall velocities of
    step k (at its mid-time). ``mode``: STEPS; MID_STEP: the first step has drifted already
    (a retry after an overflow): it rebuilds, then goes on; PROBE: the forces and torques
    of the current state, the walls' forces into ``wall_force``, nothing advanced (one
    call site of each pass for both uses: each compiles once); MID_STEP_WALLS: the first
    step has drifted and the walls' list alone overflowed: it is refreshed, then goes on.

    The walls' list (``spheres.wall_list``: ``wstart``, ``wlist``, ``wall_hist``,
    ``wtravel``) is rebuilt with the pairs' and refreshed alone when a moving wall could
    reach a sphere it does not list.

    The bonds (``spheres.bonds``: ``bint`` .. ``benergy``, none when empty) act before the
    pairs of each step (``bond_pass``); their list flags and particle rows are refreshed
    after each rebuild; ``step0``: the step count before this call (the break log's).

    ``serial``: take the one-thread pass (``spheres.serial``; the same bits as the
    parallel one, faster on one thread).

    Returns (steps completed, status): on OVERFLOW the current step has drifted but has no
    forces yet: grow the list and call again with MID_STEP (MID_STEP_WALLS after
    OVERFLOW_WALLS: the walls' list of a step without a pair rebuild); on BLOWUP a displacement was
    NaN or beyond two radii in a step."""
    probe = mode == PROBE
    half_skin2 = 0.25 * skin * skin
    rmax = 0.0
    for i in range(radius.shape[0]):
        rmax = max(rmax, radius[i])
    blowup2 = (0.5 * skin + 2.0 * rmax) ** 2
    nw = wall_p.shape[0]
    nb = eblock.shape[0]
    nbond = bint.shape[0]
    step_dt = 0.0 if probe else dt
    for k in range(1 if probe else nsteps):
        need = False
        walls = False  # the walls' list alone is refreshed
        step_disp = -1.0  # unknown (a probe, a retried step): every history row is checked
        if mode == MID_STEP and k == 0:
            need = True
        elif mode == MID_STEP_WALLS and k == 0:
            walls = True
            dmax = largest_displacement(x, xbuild)
        elif not probe:
            dmax2, step2 = start_step(x, v, q, omega, force, torque, mass, inertia, dof,
                                      fext, text, xbuild, alpha, dt, eblock)
            for w in range(nw):
                for c in range(3):
                    wall_p[w, c] += dt * wall_vt[k, w, c]
            if not dmax2 < blowup2:  # NaN compares false
                return k, BLOWUP
            need = dmax2 > half_skin2
            step_disp = math.sqrt(step2)
            dmax = math.sqrt(dmax2)
            walls = nw > 0 and wall_list_stale(wall_vt[k], dt, wtravel, dmax, skin)
        if need:
            if not rebuild(x, v, q, omega, force, torque, fext, text, radius, mass, inertia,
                           mat, dof, pid, xbuild, wall_p, wall_geo, wstart, wlist, wall_hist,
                           wtravel, skin, start, partner, hist, pos_of_id, hist_flip,
                           cell_start, rstart, rpair, info):
                return k, OVERFLOW
            # (without bonds too: the list's bond flags follow its rows)
            refresh_bonds(bint, brec, radius, pos_of_id, start, partner, hist, pflag, bij,
                          pstart, pent)
        elif walls:  # (no reorder: the trajectory does not depend on when this runs)
            if not refresh_wall_list(x, radius, wall_p, wall_geo, skin, wstart, wlist,
                                     wall_hist, wtravel, dmax, info):
                return k, OVERFLOW_WALLS
        if nbond:
            bond_pass(x, v, q, omega, radius, brec, bij, bint, bst, step_dt,
                      probe or k == nsteps - 1, not probe, law, coef, mat, start, partner,
                      hist, pflag, step0 + (0 if probe else k + 1), blog, binfo, benergy, bload,
                      bacc, bev, gev, serial, force, torque)
        if serial:  # the same bits as the parallel pass, faster on one thread
            serial_forces(law, x, v, omega, force, torque, radius, mass, inertia, mat, dof,
                          fext, text, start, partner, hist, pflag, coef, wall_p, wall_geo,
                          wall_vt[k], wall_mat, wstart, wlist, wall_hist, gravity, alpha,
                          step_dt, step_disp, not probe, eblock, wblock, nbond > 0, pstart,
                          pent, bload, fpair)
        else:
            pair_forces(law, x, v, omega, radius, mass, mat, start, partner, hist, pflag, coef,
                        step_dt, step_disp, fpair, tpi, tpj, eblock)
            finish_step(law, x, v, omega, force, torque, radius, mass, inertia, mat, dof,
                        fext, text, start, rstart, rpair, fpair, tpi, tpj, wall_p, wall_geo,
                        wall_vt[k], wall_mat, wstart, wlist, wall_hist, coef, gravity, alpha,
                        step_dt,
                        step_disp, not probe, eblock, wblock, pstart, pent, bload)
        if probe:
            for w in range(nw):
                for c in range(3):
                    f = 0.0
                    for b in range(nb):
                        f += wblock[b, w, c]
                    wall_force[w, c] = f
            return 0, DONE
        reduce_step(energy, eblock, nb, wblock, wall_force, wall_vt[k], dt)
    return nsteps, DONE


# the one-thread twin of ``run_steps`` (``kernel_cache.serial_twin``): its passes compiled
# without ``parallel``, so that a step launches no parallel region where a launch costs more
# than the work (numba's workqueue: ~0.1 ms a region; ``parallel.serial_kernels``). Called
# with ``serial`` true: the parallel pair pass it also compiles is never taken.
run_steps_serial = serial_twin(run_steps, calls={
    "start_step": serial_twin(start_step), "bond_pass": serial_twin(bond_pass),
    "serial_forces": serial_twin(serial_forces)})
