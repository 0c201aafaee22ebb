"""The compiled 3D bond pass: kinematics (``geometry``), the linear cohesion law, the
criterion κ on (N, |T|, |M_b|, M_t) (``bondem.bonds.criteria``, shared with 2D), damage and
plasticity (the 2D laws on the four magnitudes), the hand-over to the contact law at
failure and the break log.

Bonds are evaluated before the pair contacts of the same step: a bond that breaks flags its
pair's row of the contact list (``H3_BOND``) so that the contact law acts on it in the very
same step, from where the bond stood (``broken_offset``).

A group of GROUP bonds runs in four loops (``batch``): its particles' state gathered into a
scratch block, the measures and the linear law in SIMD lanes, this module's law loop
(criterion, damage, plasticity, failure, dashpots, records; one bond at a time), then the
particle loads in SIMD lanes again; the same operations as one scalar loop, so the same bits.

Parallel and bitwise reproducible, as the sphere pairs (``spheres.forces``): compute, then
reduce. The groups run in tasks of TASK (``prange``); each bond writes its loads into its own
row of ``bload`` (force on particle 1, torques on 1 and 2), its energy terms into its
columns of ``bacc``, its events into ``bev``; the particle pass (``spheres.kick``) adds
each particle's bond rows in increasing bond index before any pair load (``bond_loads``).
On one thread (``spheres.serial``'s step) the groups run in order and add their loads to
the particles at once (``batch.add_loads``), the same sums in the same order as the rows'.
A group whose bonds have all failed for good is skipped (``_all_broken``): a failed part of
a sample costs the pass a scan of its codes.
The dashpots' dissipation is summed per group in bond order and the groups' sums in group
order; what the bonds share (the break log, the contact list's flags, the damage's and
plastic flow's books) is done in one serial pass in bond order over the groups that had an
event. The trajectory is thus bitwise the same for any thread count and threading layer.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ...bonds.criteria import (
    MODE_BENDING,
    MODE_TWIST,
    failure_mode4,
    kappa_terms4_inv,
    load_factor4,
)
from ...bonds.inelastic import BRITTLE, PLASTIC, damage_from_memory
from ...contact.normal import elastic_normal_energy
from ...contact.pair import C_KN
from ...kernel_cache import keyed
from ..pair import H3_BOND
from ..quaternion import qrotate
from . import batch as B
from . import layout as L
from .batch import GROUP, add_loads, elastic_stage, gather, loads_stage, redo_rotation, store_loads
from .geometry import objective_rates, set_reference
from .plasticity import A_EI, mid_frame, plastic_flow
from .table import BONDED, J_CODE, J_P1, J_P2, broken_offset, pair_row

TASK = 4  # groups of a task of the parallel pass: one scratch block each (``batch``)
# ``bacc`` rows (NACC, nb): per bond, its step's terms
A_E = 0  # EV_BREAK: the elastic energy released [J]
# A_EI = 1 (``plasticity``): EV_DAMAGE / EV_PLASTIC: the damage's or plastic flow's
# dissipation [J]
NACC = 2
EV_DAMAGE = 2
EV_PLASTIC = 4
EV_BREAK = 8
EV_REBOND = 16


@keyed
@njit(cache=True)
def handover_energy(law, c, r1, r2, d0, d):
    """Elastic energy [J] of the contact that replaces a bond broken at centre distance d,
    with the coefficients ``c`` of its contact law (its tangential spring starts at 0)."""
    ov = r1 + r2 - broken_offset(r1, r2, d0) - d
    if ov <= 0.0:
        return 0.0
    return elastic_normal_energy(law, c[C_KN], ov, r1 * r2 / (r1 + r2))


@keyed
@njit(cache=True)
def _group(g, x, v, q, omega, radius, rec, bij, bint, bst, dt, record, commit, law, coef,
           mat, bload, bacc, bev, w, direct, force, torque):
    """The bonds of group g (module doc; the stages of ``batch``, w their scratch block);
    returns (dashpot dissipation [J], events). ``direct``: the loads added to ``force`` and
    ``torque`` at once (``bond_pass``), else into ``bload``."""
    nb = bint.shape[0]
    e_group = 0.0
    events = 0
    lo = g * GROUP
    m = min(nb, lo + GROUP) - lo
    G = GROUP
    if _all_broken(lo, m, bij, bint):
        # nothing acts and nothing can re-form: the loads are zero (the parallel pass's rows
        # written so; the one-thread sums skip them: a sum started at +0.0 is never -0.0,
        # so adding +0.0 changes no bit), no event, no dissipation
        if not direct:
            for k in range(m):
                for c in range(L.NLOAD):
                    bload[lo + k, c] = 0.0
        return e_group, events
    gather(lo, m, bij, x, q, rec, w)
    elastic_stage(m, w)
    for k in range(m):
        b = lo + k
        i = bij[b, J_P1]
        j = bij[b, J_P2]
        code = bij[b, J_CODE]
        w[B.ACT * G + k] = 0.0
        if code < 0:  # broken
            if bint[b, L.I_REBOND] == 1 and commit:
                dx = x[i, 0] - x[j, 0]
                dy = x[i, 1] - x[j, 1]
                dz = x[i, 2] - x[j, 2]
                if dx * dx + dy * dy + dz * dz < (radius[i] + radius[j]) ** 2:
                    set_reference(b, i, j, x, q, radius, bint, rec[:, L.REF:L.REF + L.NREF])
                    for c in range(bst.shape[0]):
                        bst[c, b] = 0.0
                    bij[b, J_CODE] = bint[b, L.I_CRIT] | (bint[b, L.I_INELASTIC] << 4)
                    bev[b] = EV_REBOND
                    events |= EV_REBOND
            continue
        if w[B.SN * G + k] >= B.SERIES_SN:  # a rotation beyond the series: its exact log
            redo_rotation(w, k, q, i, j, rec, b)
        ux, uy, uz = w[B.U * G + k], w[(B.U + 1) * G + k], w[(B.U + 2) * G + k]
        d = w[B.D * G + k]
        dtx, dty, dtz = w[B.DT * G + k], w[(B.DT + 1) * G + k], w[(B.DT + 2) * G + k]
        px, py, pz = w[B.PHI * G + k], w[(B.PHI + 1) * G + k], w[(B.PHI + 2) * G + k]
        theta = w[B.TH * G + k]
        dn = w[B.DN * G + k]
        pt = w[B.PT * G + k]
        pbx, pby, pbz = w[B.PB * G + k], w[(B.PB + 1) * G + k], w[(B.PB + 2) * G + k]
        kn = rec[b, L.PAR + L.P_KN]
        kt = rec[b, L.PAR + L.P_KT]
        kb = rec[b, L.PAR + L.P_KB]
        ktw = rec[b, L.PAR + L.P_KTW]
        kind = code & 15
        inel = code >> 4
        ev = 0
        e0 = w[B.E0 * G + k]
        N = w[B.N * G + k]
        tx, ty, tz = w[B.T * G + k], w[(B.T + 1) * G + k], w[(B.T + 2) * G + k]
        bx, by, bz = w[B.MB * G + k], w[(B.MB + 1) * G + k], w[(B.MB + 2) * G + k]
        W = w[B.MT * G + k]
        if inel == PLASTIC:
            ew, ex, ey, ez = mid_frame(q, i, j, rec, b, px, py, pz)
            (N, tx, ty, tz, bx, by, bz, W, kap, tn, tt, tb, tw, broken, flowed, wtx, wty, wtz,
             wbx, wby, wbz) = plastic_flow(b, bst, rec, kind, kn, kt, kb, ktw, dn, dtx, dty, dtz,
                                           pbx, pby, pbz, pt, ux, uy, uz, ew, ex, ey, ez,
                                           commit, bacc)
            if flowed:
                ev |= EV_PLASTIC
            e_release = 0.5 * (N * N / kn + ((tx * tx + ty * ty + tz * tz) / kt if kt > 0.0
                                             else 0.0)
                               + ((bx * bx + by * by + bz * bz) / kb if kb > 0.0 else 0.0)
                               + (W * W / ktw if ktw > 0.0 else 0.0))
        else:
            kap, tn, tt, tb, tw = kappa_terms4_inv(
                kind, N, w[B.TM * G + k], w[B.BM * G + k], W, rec[b, L.Q_FN], rec[b, L.Q_FC],
                rec[b, L.Q_FT], rec[b, L.Q_MB], rec[b, L.Q_MT], rec[b, L.PAR + L.P_TANPHI])
            if inel == BRITTLE:
                broken = kap >= 0.0
                e_release = e0
            else:  # damage: η from the memory of the load factor (compression undamaged)
                sf = load_factor4(kind, N, tn, tt, tb, tw, rec[b, L.Q_FT],
                                  rec[b, L.PAR + L.P_TANPHI])
                if commit and sf > bst[L.S_SMAX, b]:
                    bst[L.S_SMAX, b] = sf
                eta = damage_from_memory(inel, bst[L.S_SMAX, b], rec[b, L.PAR + L.P_SOFT])
                e_pos = e0 - (0.5 * kn * dn * dn if dn < 0.0 else 0.0)
                if commit and eta > bst[L.S_ETA, b]:
                    # dissipation E0 dη, E0 at mid-step (trapezoid with the last step's)
                    bacc[A_EI, b] = 0.5 * (e_pos + bst[L.S_E0, b]) * (eta - bst[L.S_ETA, b])
                    ev |= EV_DAMAGE
                if commit:
                    bst[L.S_ETA, b] = eta
                    bst[L.S_E0, b] = e_pos
                f = 1.0 - eta
                if N > 0.0:
                    N *= f
                tx, ty, tz, bx, by, bz, W = f * tx, f * ty, f * tz, f * bx, f * by, f * bz, f * W
                broken = eta >= 1.0
                e_release = e0 - e_pos + f * e_pos  # what the damaged bond still stores
        if theta > L.PHI_LIMIT:  # beyond the documented limit of the rotation
            broken = True
        keep = record or broken or inel != BRITTLE
        if keep:
            bst[L.S_DN, b] = dn
            bst[L.S_DT, b], bst[L.S_DT + 1, b], bst[L.S_DT + 2, b] = dtx, dty, dtz
            bst[L.S_PHI, b], bst[L.S_PHI + 1, b], bst[L.S_PHI + 2, b] = px, py, pz
            bst[L.S_U, b], bst[L.S_U + 1, b], bst[L.S_U + 2, b] = ux, uy, uz
            bst[L.S_EEL, b] = e_release
            bst[L.S_KAPPA, b] = kap
            bst[L.S_KN, b] = tn
            bst[L.S_KT, b] = tt
            bst[L.S_KB, b] = tb
            bst[L.S_KW, b] = tw
        if broken and commit:
            # failure: the pair becomes a frictional contact this step; the loads at failure
            # wait in S_FN.. for the log (``shared_part``)
            bint[b, L.I_INTACT] = 0
            bij[b, J_CODE] = -1
            mode = failure_mode4(N, tn, tt, tb, tw)
            if theta > L.PHI_LIMIT:
                mode = MODE_TWIST if abs(pt) > math.sqrt(pbx * pbx + pby * pby + pbz * pbz) \
                    else MODE_BENDING
            bint[b, L.I_MODE] = mode
            bst[L.S_FN, b] = N
            bst[L.S_FT, b], bst[L.S_FT + 1, b], bst[L.S_FT + 2, b] = tx, ty, tz
            bst[L.S_MB, b], bst[L.S_MB + 1, b], bst[L.S_MB + 2, b] = bx, by, bz
            bst[L.S_MT, b] = W
            for c in range(7):  # a broken bond's dashpots carry nothing
                bst[L.S_FD + c, b] = 0.0
            # the bond's energy leaves it; what the contact stores at once stays stored
            bacc[A_E, b] = e_release - handover_energy(
                law, coef[mat[i], mat[j]], radius[i], radius[j], rec[b, L.REF + L.R_D0], d)
            ev |= EV_BREAK
            bev[b] = ev
            events |= ev
            continue
        # --- dashpots on the objective rates (geometry's module doc)
        cn = rec[b, L.PAR + L.P_CN]
        ct = rec[b, L.PAR + L.P_CT]
        cb = rec[b, L.PAR + L.P_CB]
        ctw = rec[b, L.PAR + L.P_CTW]
        yn = ytx = yty = ytz = yfx = yfy = yfz = 0.0
        if cn != 0.0 or ct != 0.0 or cb != 0.0 or ctw != 0.0:
            r1x, r1y, r1z = w[B.R1 * G + k], w[(B.R1 + 1) * G + k], w[(B.R1 + 2) * G + k]
            r2x, r2y, r2z = w[B.R2 * G + k], w[(B.R2 + 1) * G + k], w[(B.R2 + 2) * G + k]
            rn, rtx, rty, rtz, rfx, rfy, rfz = objective_rates(
                v[i, 0], v[i, 1], v[i, 2], v[j, 0], v[j, 1], v[j, 2], omega[i, 0],
                omega[i, 1], omega[i, 2], omega[j, 0], omega[j, 1], omega[j, 2], ux, uy, uz,
                d, r1x, r1y, r1z, r2x, r2y, r2z, dtx, dty, dtz, w[B.S * G + k], px, py, pz,
                w[B.CC * G + k])
            ru = rfx * ux + rfy * uy + rfz * uz
            yn = cn * rn
            ytx, yty, ytz = ct * rtx, ct * rty, ct * rtz
            yfx = cb * (rfx - ru * ux) + ctw * ru * ux
            yfy = cb * (rfy - ru * uy) + ctw * ru * uy
            yfz = cb * (rfz - ru * uz) + ctw * ru * uz
            o = L.S_FD
            if dt > 0.0:  # trapezoid of the last and new dashpot loads over the step
                e_group += 0.5 * dt * (
                    (bst[o, b] + yn) * rn + (bst[o + 1, b] + ytx) * rtx
                    + (bst[o + 2, b] + yty) * rty + (bst[o + 3, b] + ytz) * rtz
                    + (bst[o + 4, b] + yfx) * rfx + (bst[o + 5, b] + yfy) * rfy
                    + (bst[o + 6, b] + yfz) * rfz)
            if dt > 0.0 or record:  # a probe's loads are those the next half kick applies
                bst[o, b] = yn
                bst[o + 1, b], bst[o + 2, b], bst[o + 3, b] = ytx, yty, ytz
                bst[o + 4, b], bst[o + 5, b], bst[o + 6, b] = yfx, yfy, yfz
            w[B.Y * G + k] = yn
            w[(B.Y + 1) * G + k], w[(B.Y + 2) * G + k], w[(B.Y + 3) * G + k] = ytx, yty, ytz
            w[(B.Y + 4) * G + k], w[(B.Y + 5) * G + k], w[(B.Y + 6) * G + k] = yfx, yfy, yfz
        if keep:  # the user's loads: elastic plus dashpot, ⟂ u parts for T and M_b
            yu = ytx * ux + yty * uy + ytz * uz
            fu = yfx * ux + yfy * uy + yfz * uz
            bst[L.S_FN, b] = N + yn
            bst[L.S_FT, b] = tx + ytx - yu * ux
            bst[L.S_FT + 1, b] = ty + yty - yu * uy
            bst[L.S_FT + 2, b] = tz + ytz - yu * uz
            bst[L.S_MB, b] = bx + yfx - fu * ux
            bst[L.S_MB + 1, b] = by + yfy - fu * uy
            bst[L.S_MB + 2, b] = bz + yfz - fu * uz
            bst[L.S_MT, b] = W + fu
        w[B.ACT * G + k] = 1.0
        if inel != BRITTLE:  # the law loop's loads for the loads stage
            w[B.N * G + k] = N
            w[B.T * G + k], w[(B.T + 1) * G + k], w[(B.T + 2) * G + k] = tx, ty, tz
            w[B.MB * G + k], w[(B.MB + 1) * G + k], w[(B.MB + 2) * G + k] = bx, by, bz
            w[B.MT * G + k] = W
        if inel == PLASTIC:
            # the plastic vectors turn with the pair (their components are fixed in the mid
            # frame): the power of T on d(δt - w_t) has the term ω_m·(w_t × T), i.e. the
            # torque ½ w_t × T on each particle (and ½ w_b × M_b): with it the loads have no
            # net moment (T ∥ δt - w_t), as the elastic ones (w = 0)
            w[B.H * G + k] = 0.5 * (wty * tz - wtz * ty + wby * bz - wbz * by)
            w[(B.H + 1) * G + k] = 0.5 * (wtz * tx - wtx * tz + wbz * bx - wbx * bz)
            w[(B.H + 2) * G + k] = 0.5 * (wtx * ty - wty * tx + wbx * by - wby * bx)
            w[B.ACT * G + k] = 2.0
        if ev != 0:
            bev[b] = ev
        events |= ev
    loads_stage(m, w)
    if direct:
        add_loads(lo, m, w, bij, force, torque)
    else:
        store_loads(lo, m, w, bload)
    return e_group, events


@njit(cache=True, inline="always")
def _all_broken(lo, m, bij, bint):
    """Whether bonds lo .. lo + m - 1 are all broken and none may re-bond (a failed part of
    a sample, whose bonds are neighbours in index order: its groups are then skipped)."""
    for b in range(lo, lo + m):
        if bij[b, J_CODE] >= 0 or bint[b, L.I_REBOND] == 1:
            return False
    return True


@keyed
@njit(cache=True)
def shared_part(x, q, radius, rec, bij, bint, bst, start, partner, hist, pflag, step, log,
                info, benergy, bacc, bev, gev):
    """What the bonds of the step share, in bond order (module doc): the break log, the
    released and dissipated energy, the contact list's flags of broken and re-formed
    bonds. Only the groups with an event are visited."""
    nb = bint.shape[0]
    for g in range(gev.shape[0]):
        if gev[g] == 0:
            continue
        gev[g] = 0
        for b in range(g * GROUP, min(nb, (g + 1) * GROUP)):
            ev = bev[b]
            if ev == 0:
                continue
            bev[b] = 0
            i = bij[b, J_P1]
            j = bij[b, J_P2]
            if ev & EV_DAMAGE:
                benergy[L.B_DAMAGE] += bacc[A_EI, b]
            if ev & EV_PLASTIC:
                benergy[L.B_PLASTIC] += bacc[A_EI, b]
            if ev & EV_REBOND:
                k = pair_row(start, partner, i, j)
                if k >= 0:
                    hist[k, H3_BOND] = BONDED
                    pflag[k] = 1
            if ev & EV_BREAK:
                benergy[L.B_BREAK] += bacc[A_E, b]
                k = pair_row(start, partner, i, j)
                if k >= 0:
                    hist[k, H3_BOND] = broken_offset(radius[i], radius[j],
                                                     rec[b, L.REF + L.R_D0])
                    pflag[k] = 0
                r = info[0]
                if r < log.shape[0]:
                    _log_row(log, r, b, i, j, x, q, rec, bint, bst, step)
                    info[0] = r + 1
                for c in range(L.S_FN, L.S_MT + 1):  # a broken bond carries nothing
                    bst[c, b] = 0.0
            bacc[A_E, b] = 0.0
            bacc[A_EI, b] = 0.0


@njit(cache=True, inline="always")
def _log_row(log, r, b, i, j, x, q, rec, bint, bst, step):
    """Row r of the break log: step, bond, ids, the bond point (I1 + I2)/2, the mode, the
    loads (N, |T|, |M_b|, M_t) and the criterion's terms at failure."""
    o = L.REF
    log[r, L.L_STEP] = step
    log[r, L.L_BOND] = b
    log[r, L.L_ID1] = bint[b, L.I_ID1]
    log[r, L.L_ID2] = bint[b, L.I_ID2]
    for c in range(3):
        log[r, L.L_X + c] = 0.0
    for p, bc, lc in ((i, L.R_B1, L.R_L1), (j, L.R_B2, L.R_L2)):
        ax, ay, az = qrotate(q[p, 0], q[p, 1], q[p, 2], q[p, 3], rec[b, o + bc],
                             rec[b, o + bc + 1], rec[b, o + bc + 2])
        length = rec[b, o + lc]
        log[r, L.L_X] += 0.5 * (x[p, 0] + length * ax)
        log[r, L.L_X + 1] += 0.5 * (x[p, 1] + length * ay)
        log[r, L.L_X + 2] += 0.5 * (x[p, 2] + length * az)
    log[r, L.L_MODE] = bint[b, L.I_MODE]
    log[r, L.L_FN] = bst[L.S_FN, b]
    log[r, L.L_FT] = math.sqrt(bst[L.S_FT, b] ** 2 + bst[L.S_FT + 1, b] ** 2
                               + bst[L.S_FT + 2, b] ** 2)
    log[r, L.L_MB] = math.sqrt(bst[L.S_MB, b] ** 2 + bst[L.S_MB + 1, b] ** 2
                               + bst[L.S_MB + 2, b] ** 2)
    log[r, L.L_MT] = bst[L.S_MT, b]
    log[r, L.L_KN] = bst[L.S_KN, b]
    log[r, L.L_KT] = bst[L.S_KT, b]
    log[r, L.L_KB] = bst[L.S_KB, b]
    log[r, L.L_KW] = bst[L.S_KW, b]


@keyed
@njit(cache=True, parallel=True)
def bond_pass(x, v, q, omega, radius, rec, bij, bint, bst, dt, record, commit, law, coef, mat,
              start, partner, hist, pflag, step, log, info, benergy, bload, bacc, bev, gev,
              direct, force, torque):
    """The bond loads of one step into ``bload`` (or of a probe: ``dt`` = 0 and no
    ``commit``: nothing dissipated, nothing breaks), with the dashpots' dissipation, the
    events and the break log (module doc). ``record``: store the measures and loads of
    brittle bonds in ``bst`` (the last step of a chunk, a probe). ``gev`` (groups,) int8:
    scratch for each group's events. info[0] counts the rows of ``log`` in use.

    ``direct`` (one thread, ``spheres.serial``): ``force`` and ``torque`` start at zero and
    receive the loads group after group, bond after bond (``batch.add_loads``): the sums
    ``bond_loads`` would make of the rows, in the same order, without writing ``bload``
    and reading it back (a particle's rows are anywhere in it: ~15 % of a bonded3d step
    went to that gather)."""
    nb = bint.shape[0]
    if nb == 0:
        return
    ng = gev.shape[0]
    egroup = np.zeros(ng)
    if direct:
        for i in range(force.shape[0]):
            for c in range(3):
                force[i, c] = 0.0
                torque[i, c] = 0.0
        w = np.empty(B.NROW * GROUP)
        for g in range(ng):  # in order: each particle's loads in increasing bond index
            e, ev = _group(g, x, v, q, omega, radius, rec, bij, bint, bst, dt, record,
                           commit, law, coef, mat, bload, bacc, bev, w, True, force, torque)
            egroup[g] = e
            gev[g] = ev
    else:
        for t in prange((ng + TASK - 1) // TASK):  # (any split gives the same bits)
            w = np.empty(B.NROW * GROUP)  # the task's scratch block (``batch``)
            for g in range(t * TASK, min(ng, (t + 1) * TASK)):
                e, ev = _group(g, x, v, q, omega, radius, rec, bij, bint, bst, dt, record,
                               commit, law, coef, mat, bload, bacc, bev, w, False, force,
                               torque)
                egroup[g] = e
                gev[g] = ev
    for g in range(ng):
        benergy[L.B_DAMP] += egroup[g]
    shared_part(x, q, radius, rec, bij, bint, bst, start, partner, hist, pflag, step, log,
                info, benergy, bacc, bev, gev)


@keyed
@njit(cache=True, inline="always")
def bond_loads(i, pstart, pent, bload, fx, fy, fz, tx, ty, tz):
    """(fx .. tz) plus the loads of particle i's bonds, in increasing bond index."""
    for e in range(pstart[i], pstart[i + 1]):
        ent = pent[e]
        b = ent >> 1
        if ent & 1 == 0:
            fx += bload[b, 0]
            fy += bload[b, 1]
            fz += bload[b, 2]
            tx += bload[b, 3]
            ty += bload[b, 4]
            tz += bload[b, 5]
        else:
            fx -= bload[b, 0]
            fy -= bload[b, 1]
            fz -= bload[b, 2]
            tx += bload[b, 6]
            ty += bload[b, 7]
            tz += bload[b, 8]
    return fx, fy, fz, tx, ty, tz
