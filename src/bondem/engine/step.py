"""The time step of one contact law: ``second_half`` (walls, gravity and loads, the kick and
the fused drift of the next step), ``run_steps`` (every step between two Python callbacks:
rebuilds, bonds, pairs, second halves, energies) and ``probe_forces`` (the forces of the
current state); ``kernels(LAW)`` compiles the set of one law."""

from __future__ import annotations

from types import SimpleNamespace

from numba import njit, prange

from ..bonds.kernel import bond_pass
from ..kernel_cache import keyed, serial_twin
from ..periodic_cell.cell import CV_L, CV_VIRB, CV_VIRC, CV_VIRP, advance_cell, cell_images
from ..periodic_cell.cell import half_skin2 as affine_half_skin2
from .layout import (
    BLOCK,
    BLOWUP,
    DONE,
    E_DAMP,
    E_HYST,
    E_LOCAL,
    E_ROLL,
    E_SLIP,
    EB_CELL,
    EB_DMAX,
    EB_NEXT_CELL,
    EB_NEXT_EXT,
    EB_NEXT_LOCAL,
    I_NSTRIP,
    LOG_FULL,
    OVERFLOW,
    W_CELL,
    W_EXT,
    W_GRAV,
)
from .pairs import make_pair_forces
from .particles import first_half, first_half_periodic, is_plain, particle_chunk, periodic_chunk
from .rebuild import rebuild
from .walls import MAX_CULL_WALLS, WCHUNK, chunk_bounds, wall_chunk, wall_touch


@keyed
@njit(cache=True)
def _reduce(energy, estrip, nstrip, eblock, nb, wblock, wall_force, nw, wall_v, dt):
    """Fixed-order sums of the per-strip and per-block partials. The walls' work on the
    particles over the step, -(F_old + F_new)/2 · v dt (``wall_force``: F_old on entry,
    F_new on return), is the trapezoid of their reactions, as velocity Verlet books the
    particles' kinetic energy (the end-of-step force alone is first order in dt: 1/steps
    of the work of a steady push)."""
    for b in range(nb):
        energy[E_LOCAL] += eblock[b, 0]
        energy[W_GRAV] += eblock[b, 1]
        energy[W_EXT] += eblock[b, 2]
        energy[E_DAMP] += eblock[b, 3]
        energy[E_SLIP] += eblock[b, 4]
        energy[E_ROLL] += eblock[b, 5]
        energy[E_HYST] += eblock[b, 6]
        energy[W_CELL] += eblock[b, EB_CELL]
    for s in range(nstrip):
        energy[E_DAMP] += estrip[s, 0]
        energy[E_SLIP] += estrip[s, 1]
        energy[E_ROLL] += estrip[s, 2]
        energy[E_HYST] += estrip[s, 3]
    for w in range(nw):
        fxw = 0.0
        fyw = 0.0
        for b in range(nb):
            fxw += wblock[b, w, 0]
            fyw += wblock[b, w, 1]
        energy[W_EXT] -= 0.5 * dt * ((wall_force[w, 0] + fxw) * wall_v[w, 0]
                                     + (wall_force[w, 1] + fyw) * wall_v[w, 1])
        wall_force[w, 0] = fxw
        wall_force[w, 1] = fyw


@keyed
@njit(cache=True)
def _cell_virial(cellv, estrip, nstrip):
    """The contacts' virial (per-strip sums, fixed order) into CV_VIRC; returns the total
    with the bonds' (CV_VIRB) as (xx, xy, yx, yy)."""
    for c in range(4):
        w = 0.0
        for s in range(nstrip):
            w += estrip[s, 4 + c]
        cellv[CV_VIRC + c] = w
    return (cellv[CV_VIRC] + cellv[CV_VIRB], cellv[CV_VIRC + 1] + cellv[CV_VIRB + 1],
            cellv[CV_VIRC + 2] + cellv[CV_VIRB + 2], cellv[CV_VIRC + 3] + cellv[CV_VIRB + 3])


@keyed
@njit(cache=True)
def _cell_work(cellv, estrip, nstrip, energy, dt):
    """The work of the affine drift on the static stress over the step that led here:
    dt (W_prev + W_now)/2 : L (trapezoid, ``bondem.cell``); W_now becomes W_prev."""
    w = _cell_virial(cellv, estrip, nstrip)
    work = 0.0
    for c in range(4):
        work += 0.5 * (cellv[CV_VIRP + c] + w[c]) * cellv[CV_L + c]
        cellv[CV_VIRP + c] = w[c]
    energy[W_CELL] += dt * work


def make_second_half(LAW: int, PERIODIC: bool = False, SERIAL: bool = False):
    """``second_half`` of the contact law ``LAW`` (of the periodic cell if ``PERIODIC``),
    constants of the closure; ``SERIAL``: its one-thread twin (``kernels``)."""

    @njit(cache=True, parallel=not SERIAL)
    def second_half(x, v, theta, omega, force, torque, radius, mass, inertia, mat, dof, fext,
                    text, xbuild, wall_p, wall_geo, wall_v, wall_mat, wall_hist, coef, gravity,
                    alpha, dt, kick, drift, plain, cull, eblock, wblock, wchunk, wtouch, cellv):
        """Wall contacts, gravity, external forces, then v += dt/2 F/m (if ``kick``), then
        (if ``drift``) the first half of the next step, fused in the same pass over the
        particles: the same operations per particle as ``first_half``, one memory pass less.

        ``dt`` = 0 is a probe: forces are evaluated, springs and energies are not advanced.
        eblock[b, :7] = (local damping, gravity work, external work, dashpot, slip, rolling,
        hysteresis) of this step; columns EB_* carry the next step's first half.

        Walls are evaluated per chunk of WCHUNK particles; with ``cull``, a wall is skipped
        for a chunk that cannot touch it and holds no history with it (``chunk_bounds``),
        and the wall contact flags ``wtouch`` are kept up to date.

        ``plain``: no DOF is prescribed and no external load is set (the common case, see
        ``is_plain``). The particle's update then skips those terms and their energy sums,
        and sums a particle's local damping terms before adding them to the block's: the
        same trajectory, with shorter dependent chains of additions.
        """
        n = x.shape[0]
        nw = wall_p.shape[0]
        nb = (n + BLOCK - 1) // BLOCK
        h = 0.5 * dt
        cpb = BLOCK // WCHUNK
        nchunk = (n + WCHUNK - 1) // WCHUNK
        if PERIODIC:  # free particles only, no walls (see particles.periodic_chunk)
            for b in prange(nb):
                eloc = eblock[b, EB_NEXT_LOCAL]
                wcell = eblock[b, EB_NEXT_CELL]
                eloc_next = 0.0
                wcell_next = 0.0
                disp2 = 0.0
                eloc, eloc_next, wcell_next, disp2 = periodic_chunk(
                    b * BLOCK, min(n, (b + 1) * BLOCK), x, v, theta, omega, force, torque, mass,
                    inertia, xbuild, cellv, alpha, h, dt, kick, drift, eloc, eloc_next,
                    wcell_next, disp2)
                eblock[b, EB_NEXT_LOCAL] = eloc_next
                eblock[b, EB_NEXT_CELL] = wcell_next
                eblock[b, EB_NEXT_EXT] = 0.0
                eblock[b, EB_DMAX] = disp2
                eblock[b, 0] = eloc
                for c in range(1, 7):
                    eblock[b, c] = 0.0
                eblock[b, EB_CELL] = wcell
            return
        for b in prange(nb):
            eloc = eblock[b, EB_NEXT_LOCAL]
            wg = 0.0
            wext = eblock[b, EB_NEXT_EXT]
            eloc_next = 0.0
            wext_next = 0.0
            disp2 = 0.0  # largest squared displacement since the last rebuild
            e_damp = 0.0
            e_slip = 0.0
            e_roll = 0.0
            e_hyst = 0.0
            for w in range(nw):
                wblock[b, w, 0] = 0.0
                wblock[b, w, 1] = 0.0
            for c in range(b * cpb, min(nchunk, (b + 1) * cpb)):
                i0 = c * WCHUNK
                i1 = min(n, i0 + WCHUNK)
                e_damp, e_slip, e_roll, e_hyst = wall_chunk(
                    LAW, cull, b, c, i0, i1, x, v, omega, force, torque, radius, mass, mat,
                    wall_p, wall_geo, wall_v, wall_mat, wall_hist, coef, dt, wblock, wchunk,
                    wtouch, e_damp, e_slip, e_roll, e_hyst)
                eloc, wg, wext, eloc_next, wext_next, disp2 = particle_chunk(
                    i0, i1, x, v, theta, omega, force, torque, mass, inertia, dof, fext, text,
                    xbuild, gravity, alpha, h, dt, kick, drift, plain, eloc, wg, wext,
                    eloc_next, wext_next, disp2)
            eblock[b, EB_NEXT_LOCAL] = eloc_next
            eblock[b, EB_NEXT_EXT] = wext_next
            eblock[b, EB_DMAX] = disp2
            eblock[b, 0] = eloc
            eblock[b, 1] = wg
            eblock[b, 2] = wext
            eblock[b, 3] = e_damp
            eblock[b, 4] = e_slip
            eblock[b, 5] = e_roll
            eblock[b, 6] = e_hyst

    return keyed(second_half, LAW, PERIODIC, SERIAL)


def kernels(LAW: int, PERIODIC: bool = False, SERIAL: bool = False) -> SimpleNamespace:
    """The step kernels of one contact law: ``LAW`` is a constant of the closures, so each law
    is compiled on its own, without the other laws' branches (and cached separately); so is
    ``PERIODIC``, the periodic cell's variant (images, affine field, boundary work).

    ``SERIAL``: the set for a one-thread run under a layer whose parallel regions cost more
    than the work (numba's workqueue: ``kernel_cache.serial_twin``): every kernel of the
    step compiled without ``parallel``, so a step launches no parallel region; the same
    operations in the same order, so the same trajectory, bitwise."""
    pair_forces = make_pair_forces(LAW, PERIODIC, SERIAL)
    second_half = make_second_half(LAW, PERIODIC, SERIAL)
    parallel = (first_half, first_half_periodic, wall_touch, chunk_bounds, bond_pass)
    if SERIAL:
        parallel = tuple(serial_twin(k) for k in parallel)
    first_half_, first_half_periodic_, wall_touch_, chunk_bounds_, bond_pass_ = parallel

    @njit(cache=True)
    def run_steps(nsteps, mid_step, dt, x, v, theta, omega, force, torque, radius, mass, inertia,
                  mat, pid, dof, fext, text, xbuild, wall_hist, skin, start, partner, hist,
                  pos_of_id, hist_flip, cell_start, strips, info,
                  coef, wall_p, wall_geo, wall_vt, wall_mat, wall_force, gravity, alpha,
                  energy, estrip, eblock, wblock, bint, brec, bst, blog, blog_info, benergy, bij,
                  bslot, boff, bacc, bev, bperm, step0, cs, wchunk, wtouch, cellv, img, pshift):
        """Advance ``nsteps`` velocity-Verlet steps; ``wall_vt[k]``: wall velocities of step k.

        PERIODIC: the cell advances with each drift (``cell.advance_cell``), the list's skin
        is measured about the affine map (``cell.half_skin2``), and the boundary's work is
        booked after each step's forces (``_cell_work``).

        Returns (steps completed, status). On OVERFLOW the current step has drifted but has no
        forces yet; call again with ``mid_step=True`` after growing the list. On LOG_FULL the
        steps are complete; flush the break log and call again.
        """
        half_skin2 = 0.25 * skin * skin
        # since the last build a particle moves at most half the skin plus one step; a step
        # longer than two radii is a blow-up (contacts would be jumped over)
        rmax = 0.0
        for i in range(radius.shape[0]):
            rmax = max(rmax, radius[i])
        blowup2 = (0.5 * skin + 2.0 * rmax) ** 2
        nw = wall_p.shape[0]
        nb = eblock.shape[0]
        fused = False  # the previous step's second half already did this step's first half
        plain = is_plain(dof, fext, text)
        cull = nw <= MAX_CULL_WALLS
        if cull:
            wall_touch_(wall_hist, wtouch)
            chunk_bounds_(xbuild, radius, wtouch, nw, skin, wchunk)
        for k in range(nsteps):
            if not (mid_step and k == 0):
                if fused:
                    dmax2 = eblock[:nb, EB_DMAX].max()
                elif PERIODIC:
                    advance_cell(cellv, dt)
                    dmax2 = first_half_periodic_(x, v, theta, omega, force, torque, mass,
                                                 inertia, xbuild, cellv, alpha, dt, eblock)
                else:
                    dmax2 = first_half_(x, v, theta, omega, force, torque, mass, inertia, dof,
                                        fext, text, xbuild, alpha, dt, eblock)
                for w in range(nw):
                    wall_p[w, 0] += dt * wall_vt[k, w, 0]
                    wall_p[w, 1] += dt * wall_vt[k, w, 1]
                if not dmax2 < blowup2:  # NaN compares false
                    return k, BLOWUP
                if PERIODIC:
                    need = dmax2 > affine_half_skin2(cellv, skin, rmax)
                else:
                    need = dmax2 > half_skin2
            else:
                need = True
            if need:
                # (the retry after an overflow comes after the particles were sorted)
                in_list_order = not mid_step or k > 0
                if not rebuild(x, v, theta, omega, force, torque, radius, mass, inertia, mat, pid,
                               dof, fext, text, xbuild, wall_hist, wtouch, cull, in_list_order,
                               skin, start, partner, hist, pos_of_id, hist_flip, cell_start,
                               strips, info, bint, brec, bij, boff, bperm, bslot, cellv,
                               pshift, img):
                    return k, OVERFLOW
                if cull:
                    chunk_bounds_(xbuild, radius, wtouch, nw, skin, wchunk)
            if PERIODIC:
                cell_images(cellv, img)
            bond_pass_(x, v, theta, omega, force, torque, radius, brec, bij, bint, bst, hist, dt,
                       step0 + k + 1, blog, blog_info, benergy, cs, k == nsteps - 1, LAW, coef,
                       mat, True, cellv, img, bslot, boff, bacc, bev, bperm)
            pair_forces(x, v, omega, force, torque, radius, mass, mat, start, partner, hist,
                        strips, info[I_NSTRIP], coef, dt, estrip, pshift, img, cellv, bslot,
                        boff)
            log_full = blog_info[0] > blog.shape[0] - bint.shape[0]
            fused = k < nsteps - 1 and not log_full
            if PERIODIC:
                _cell_work(cellv, estrip, info[I_NSTRIP], energy, dt)
                if fused:  # the next step's drift is fused into second_half
                    advance_cell(cellv, dt)
            second_half(x, v, theta, omega, force, torque, radius, mass, inertia, mat, dof, fext,
                        text, xbuild, wall_p, wall_geo, wall_vt[k], wall_mat, wall_hist, coef,
                        gravity, alpha, dt, True, fused, plain, cull, eblock, wblock, wchunk,
                        wtouch, cellv)
            _reduce(energy, estrip, info[I_NSTRIP], eblock, nb, wblock, wall_force, nw,
                    wall_vt[k], dt)
            if log_full:
                return k + 1, LOG_FULL
        return nsteps, DONE

    @njit(cache=True)
    def probe_forces(x, v, theta, omega, force, torque, radius, mass, inertia, mat, dof, fext, text,
                     wall_hist, start, partner, hist, strips, info, coef, wall_p, wall_geo,
                     wall_v, wall_mat, wall_force, gravity, estrip, eblock, wblock, pos_of_id,
                     bint, brec, bst, blog, blog_info, benergy, bij, bslot, boff, bacc, bev, bperm,
                     cs, wchunk, wtouch, step, failure, cellv, img, pshift):
        """Forces of the current configuration without advancing time or springs; with
        ``failure``, bonds fail (logged at ``step``), damage and yield at this state.
        PERIODIC: the virials of this state (the next step's trapezoid starts from them)."""
        n = x.shape[0]
        for i in range(n):
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            torque[i] = 0.0
        if PERIODIC:
            cell_images(cellv, img)
        bond_pass_(x, v, theta, omega, force, torque, radius, brec, bij, bint, bst, hist, 0.0,
                   step, blog, blog_info, benergy, cs, True, LAW, coef, mat, failure, cellv, img,
                   bslot, boff, bacc, bev, bperm)
        pair_forces(x, v, omega, force, torque, radius, mass, mat, start, partner, hist, strips,
                    info[I_NSTRIP], coef, 0.0, estrip, pshift, img, cellv, bslot, boff)
        if PERIODIC:
            w = _cell_virial(cellv, estrip, info[I_NSTRIP])
            for c in range(4):
                cellv[CV_VIRP + c] = w[c]
        eblock[:, EB_NEXT_LOCAL] = 0.0
        eblock[:, EB_NEXT_EXT] = 0.0
        eblock[:, EB_NEXT_CELL] = 0.0
        second_half(x, v, theta, omega, force, torque, radius, mass, inertia, mat, dof, fext,
                    text, x, wall_p, wall_geo, wall_v, wall_mat, wall_hist, coef, gravity,
                    0.0, 0.0, False, False, False, False, eblock, wblock, wchunk, wtouch, cellv)
        nw = wall_p.shape[0]
        for w in range(nw):
            fxw = 0.0
            fyw = 0.0
            for b in range(eblock.shape[0]):
                fxw += wblock[b, w, 0]
                fyw += wblock[b, w, 1]
            wall_force[w, 0] = fxw
            wall_force[w, 1] = fyw

    keyed(run_steps, LAW, PERIODIC, SERIAL)
    keyed(probe_forces, LAW, PERIODIC, SERIAL)
    return SimpleNamespace(pair_forces=pair_forces, second_half=second_half,
                           run_steps=run_steps, probe_forces=probe_forces)
