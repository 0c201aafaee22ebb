"""The force pass of spheres on one thread: the pairs, walls, gravity and the second half
kick in one sweep over the owners, each pair's loads added to its two particles at once
(no per-pair rows written and read back, as the parallel pass ``forces.pair_forces`` +
``kick.finish_step`` must).

It gives the parallel pass's bits: a pair's owner i is below its partner j (the half list,
``neighbors.build_pairs3``), so sweeping the owners in order, j receives the loads of its
pairs as partner (owners ascending, each owner's pairs ascending: rpair's order) before its
own, which is the order ``finish_step`` sums them in, after its bond loads, which are the
accumulators' start. A particle is done once its owner turn ends (no later pair reads or
writes it), so its walls, gravity and half kick follow at once. The pairs apart add
nothing here and +0.0 there, the same bits (a sum started at +0.0 is never -0.0). The
energy partials are per block of owners in the same order; the walls' terms are kept apart
from the pairs' (``layout.EB_WALL``) because here they come between the pairs of a block.
Compiled with ``parallel=True`` though its sweep is serial (only the start of the
accumulators is a ``prange``): numba's parallel pipeline gave this sweep 10-25 % faster code
than the plain one (measured on the settle3d pile, 1 thread). ``step.run_steps`` takes this
pass when numba runs one thread: the trajectory does not
depend on which pass ran (``tests/spheres/test_spheres_determinism.py``).
"""

from __future__ import annotations

from numba import njit, prange

from ..kernel_cache import keyed
from .bonds.kernel import bond_loads
from .forces import pair_row, wall_contacts, wall_reach
from .kick import particle_tail
from .layout import BLOCK, EB_EXT, EB_GRAV, EB_LOCAL, EB_WALL


@keyed
@njit(cache=True, parallel=True)
def serial_forces(law, x, v, omega, force, torque, radius, mass, inertia, mat, dof, fext,
                  text, start, partner, hist, pflag, coef, wall_p, wall_geo, wall_v, wall_mat,
                  wstart, wlist, wall_hist, gravity, alpha, dt, step_disp, kick, eblock,
                  wblock, loads_in, pstart, pent, bload, fpair):
    """The net force and torque of every particle into ``force``/``torque`` and, with
    ``kick``, the second half kick; the block partials and the walls' reactions as
    ``forces.pair_forces`` and ``kick.finish_step`` set them (their arguments' meanings;
    ``dt`` = 0: a probe). The force on i of each touching pair goes into its row of
    ``fpair`` too (the output's normal forces, ``vtk._normal_forces``; the rows of pairs
    apart are not written: nothing reads them). ``loads_in``: ``force`` and ``torque`` hold
    the bond loads already (the one-thread bond pass adds them there, ``bond_pass``'s
    ``direct``), else they start at the rows of ``bload``."""
    n = x.shape[0]
    nb = (n + BLOCK - 1) // BLOCK
    nw = wall_p.shape[0]
    single = coef.shape[0] == 1
    skip = step_disp >= 0.0
    reach = 2.0 * step_disp
    wreach = wall_reach(wall_v, dt, step_disp)
    n_start = 0 if loads_in else n  # (a bound computed here: a conditional in the
    # prange's own bound left numba's parallel pipeline without a loop to transform)
    for i in prange(n_start):  # the accumulators start at the bond loads
        fx, fy, fz, tx, ty, tz = bond_loads(i, pstart, pent, bload, 0.0, 0.0, 0.0, 0.0,
                                            0.0, 0.0)
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        torque[i, 0] = tx
        torque[i, 1] = ty
        torque[i, 2] = tz
    for b in range(nb):
        for w in range(nw):
            for c in range(3):
                wblock[b, w, c] = 0.0
        for c in range(5):
            eblock[b, EB_WALL + c] = 0.0
        e_damp = 0.0
        e_slip = 0.0
        e_roll = 0.0
        e_twist = 0.0
        e_hyst = 0.0
        eloc = 0.0
        wext = 0.0
        wg = 0.0
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            xi = x[i, 0]
            yi = x[i, 1]
            zi = x[i, 2]
            ri = radius[i]
            mi = mass[i]
            mati = 0 if single else mat[i]
            fx = force[i, 0]
            fy = force[i, 1]
            fz = force[i, 2]
            tx = torque[i, 0]
            ty = torque[i, 1]
            tz = torque[i, 2]
            for k in range(start[i], start[i + 1]):
                j = partner[k]
                (touch, cfx, cfy, cfz, tix, tiy, tiz, tjx, tjy, tjz, ed, es, er, et, eh
                 ) = pair_row(law, k, i, j, xi, yi, zi, ri, mi,
                              coef, mati, 0 if single else mat[j], x, v, omega, radius,
                              mass, hist, pflag, dt, skip, reach)
                if touch:
                    fpair[k, 0] = cfx
                    fpair[k, 1] = cfy
                    fpair[k, 2] = cfz
                    fx += cfx
                    fy += cfy
                    fz += cfz
                    tx += tix
                    ty += tiy
                    tz += tiz
                    force[j, 0] -= cfx
                    force[j, 1] -= cfy
                    force[j, 2] -= cfz
                    torque[j, 0] += tjx
                    torque[j, 1] += tjy
                    torque[j, 2] += tjz
                    e_damp += ed
                    e_slip += es
                    e_roll += er
                    e_twist += et
                    e_hyst += eh
            if nw:
                fx, fy, fz, tx, ty, tz = wall_contacts(
                    law, i, b, x, v, omega, radius, mass, mat, wall_p, wall_geo, wall_v,
                    wall_mat, wstart, wlist, wall_hist, coef, dt, wreach, wblock, eblock, fx,
                    fy, fz, tx, ty, tz)
            el, we, g = particle_tail(i, v, omega, force, torque, mass, inertia, dof, fext,
                                      text, gravity, alpha, dt, kick, fx, fy, fz, tx, ty, tz)
            eloc += el
            wext += we
            wg += g
        eblock[b, 0] = e_damp
        eblock[b, 1] = e_slip
        eblock[b, 2] = e_roll
        eblock[b, 3] = e_twist
        eblock[b, 4] = e_hyst
        eblock[b, EB_LOCAL] += eloc
        eblock[b, EB_EXT] += wext
        eblock[b, EB_GRAV] = wg
