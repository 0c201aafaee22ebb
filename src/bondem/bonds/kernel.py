"""The compiled bond pass: kinematics (eqs. 4-6), cohesion law ψ (eq. 7), criterion κ (eq. 8),
damage / plasticity, break hand-over to the contact law, and the break log.

Bonds are evaluated before the pair contacts of the same step: a bond that breaks clears its
pair's flag in the contact list, so the contact law acts on that pair in the very same step.

Threads: the bonds are computed in parallel, one task per thread (``bonds.table``), each
bond writing only its own rows: its state, its energy terms into ``bacc`` and its events into
``bev``. Its loads on a particle whose bonds are all in its task are added in place, in bond
order; on another particle (a few, where the tasks meet), they go to the particle's slot
for this bond in ``bslot``, and the pair pass adds each particle's slots in order before
any pair load (``add_bond_loads``, phase 0 of ``engine.pairs``). Every force and torque is
thus the sum of the serial loop over the bonds, in its order, bitwise, for any thread
count, and the bonds cost one parallel region per step; on one thread the pass is that
loop. The dashpots' dissipation is summed per group of GROUP bonds, in bond order, by the
task that has the group, and the groups' sums in group order: a fixed order, whatever the
tasks. What else is shared — the damage's and plastic flow's dissipation, the break log,
the energy released at breaks, the pairs' flags in the contact list, the periodic cell's
virial — is done in one serial pass in bond order, which visits only the groups that had
such an event (damage, plastic flow, a break, a re-bond) and, outside a periodic cell,
only their bonds that had one.
"""

from __future__ import annotations

import math

from numba import njit, prange

from ..contact.normal import elastic_normal_energy
from ..contact.pair import C_KN, contact_reach
from ..kernel_cache import keyed
from ..periodic_cell.cell import CV_L, CV_VIRB
from ..trig import cos_sin_all
from . import layout as L
from .conjugates import conjugate_loads, conjugate_rates, lever_factor
from .criteria import failure_mode, kappa_terms, kappa_terms_inv
from .events import (
    A_DX,
    A_DY,
    A_E,
    A_ED,
    A_EI,
    A_FX,
    A_FY,
    EV_BREAK,
    EV_DAMAGE,
    EV_PLASTIC,
    EV_REBOND,
    NACC,
    NSLOT,
    SL_FX,
    SL_FY,
    SL_T,
    arms,
    shared_part,
)
from .inelastic import (
    BRITTLE,
    PLASTIC,
    damage_from_memory,
    damage_load_factor,
    plastic_return,
)
from .table import (
    GROUP,
    J_IMG,
    J_LAW,
    J_P1,
    J_P2,
    J_S1,
    J_S2,
    broken_offset,
    hot_row,
    set_reference,
)


@keyed
@njit(cache=True)
def handover_energy(law, c, r1, r2, d0, d):
    """Elastic energy [J] of the contact that replaces a bond broken at centre distance d,
    with the coefficients ``c`` of its contact law (its tangential spring starts at 0)."""
    ov = contact_reach(r1, r2, broken_offset(r1, r2, d0)) - d
    if ov <= 0.0:
        return 0.0
    return elastic_normal_energy(law, c[C_KN], ov, r1 * r2 / (r1 + r2))


@keyed
@njit(cache=True, inline="always")
def _no_loads(b, bij, bslot, bacc):
    """Bond b applies no loads this step (and adds nothing to the virial)."""
    for side in range(2):
        e = bij[b, J_S1 + side]
        if e >= 0:
            for c in range(NSLOT):
                bslot[e, c] = 0.0
    for c in range(NACC, bacc.shape[0]):
        bacc[c, b] = 0.0


@keyed
@njit(cache=True)
def _bonds(k0, k1, x, v, theta, omega, force, torque, radius, rec, bij, bint, bst, dt, cs,
           record, law, coef, mat, commit, cellv, img, bslot, bacc, bev, bperm):
    """The bonds bperm[k0 .. k1 - 1] of the pass (a task, whole groups of the visiting
    order, ``bonds.table``): their state, their loads (in place or in ``bslot``), their
    energy terms and events in ``bacc`` / ``bev``, and each group's union of events in its
    row; in index order (bperm[nb] != 0: bond k is bperm[k]) each group's dashpot
    dissipation too, summed in bond order, else each bond's in its A_ED row (module doc)."""
    periodic = cellv.shape[0] > 0
    nb = bint.shape[0]
    ordered = bperm[nb] != 0
    for grp in range(k0 // GROUP, (k1 + GROUP - 1) // GROUP):
        e_group = 0.0
        events = 0
        for k in range(grp * GROUP, min(k1, (grp + 1) * GROUP)):
            b = k if ordered else bperm[k]
            if not ordered:
                bacc[A_ED, b] = 0.0
            i = bij[b, J_P1]
            j = bij[b, J_P2]
            code = bij[b, J_LAW]
            ox = oy = 0.0
            if periodic:
                ox = img[bij[b, J_IMG], 0]
                oy = img[bij[b, J_IMG], 1]
            xj = x[j, 0] + ox
            yj = x[j, 1] + oy
            ev = 0
            if code < 0:  # broken
                _no_loads(b, bij, bslot, bacc)
                if bint[b, L.I_REBOND] == 1 and commit:
                    dx = x[i, 0] - xj
                    dy = x[i, 1] - yj
                    if dx * dx + dy * dy < (radius[i] + radius[j]) ** 2:
                        set_reference(b, i, j, x, theta, radius, bint,
                                      rec[:, L.REF:L.REF + L.NREF], ox, oy)
                        hot_row(b, bint, rec, bij)
                        for c in range(bst.shape[0]):
                            bst[c, b] = 0.0
                        bev[b] = EV_REBOND
                        events |= EV_REBOND
                continue
            # --- kinematics, eqs. 4-6: n = C2C1 / |C2C1|, t = n rotated by +90°
            dx = x[i, 0] - xj
            dy = x[i, 1] - yj
            d = math.sqrt(dx * dx + dy * dy)
            inv_d = 1.0 / d
            nx, ny = dx * inv_d, dy * inv_d
            tx, ty = -ny, nx
            r1x, r1y, r2x, r2y = arms(b, i, j, cs, rec)  # C1 -> I1, C2 -> I2
            i1x, i1y = x[i, 0] + r1x, x[i, 1] + r1y
            i2x, i2y = xj + r2x, yj + r2y
            dn = d - rec[b, L.REF + L.R_D0]
            dtt = (i2x - i1x) * tx + (i2y - i1y) * ty
            th = ((theta[i] - rec[b, L.REF + L.R_TH1])
                  - (theta[j] - rec[b, L.REF + L.R_TH2]))
            # --- cohesion law ψ (eq. 7): tension-positive conjugates N, T, W = M of δn, δt, θ
            kn = rec[b, L.PAR + L.P_KN]
            kt = rec[b, L.PAR + L.P_KT]
            kr = rec[b, L.PAR + L.P_KR]
            kind = code & 15
            inel = code >> 4
            broken = False
            if inel == BRITTLE:
                N, T, W = kn * dn, kt * dtt, kr * th
                kap, tn, tt, tm = kappa_terms_inv(kind, N, T, W, rec[b, L.Q_FN],
                                                  rec[b, L.Q_FC], rec[b, L.Q_FT],
                                                  rec[b, L.Q_MC])
                broken = kap >= 0.0
                e_release = 0.0
                if broken:
                    e_release = 0.5 * (kn * dn * dn + kt * dtt * dtt + kr * th * th)
            else:
                fn_c, fc_c = rec[b, L.PAR + L.P_FN], rec[b, L.PAR + L.P_FC]
                ft_c, m_c = rec[b, L.PAR + L.P_FT], rec[b, L.PAR + L.P_MC]
                if inel == PLASTIC:
                    q = 1.0 + rec[b, L.PAR + L.P_HARD] * bst[L.S_P, b]
                    Ntr = kn * (dn - bst[L.S_DPN, b])
                    Ttr = kt * (dtt - bst[L.S_DPT, b])
                    Wtr = kr * (th - bst[L.S_DPR, b])
                    kap, tn, tt, tm = kappa_terms(kind, Ntr, Ttr, Wtr, q * fn_c, q * fc_c, q * ft_c,
                                                  q * m_c)
                    N, T, W = Ntr, Ttr, Wtr
                    if kap > 0.0:
                        N, T, W = plastic_return(kind, Ntr, Ttr, Wtr, kn, kt, kr, q * fn_c,
                                                 q * fc_c, q * ft_c, q * m_c)
                    if kap > 0.0 and commit:
                        dpn = (Ntr - N) / kn
                        dpt = (Ttr - T) / kt if kt > 0.0 else 0.0
                        dpr = (Wtr - W) / kr if kr > 0.0 else 0.0
                        bst[L.S_DPN, b] += dpn
                        bst[L.S_DPT, b] += dpt
                        bst[L.S_DPR, b] += dpr
                        bacc[A_EI, b] = N * dpn + T * dpt + W * dpr
                        ev |= EV_PLASTIC
                        dp = 0.0
                        if fn_c < math.inf and N >= 0.0:
                            dp += abs(dpn) * kn / fn_c
                        if fc_c < math.inf and N < 0.0:
                            dp += abs(dpn) * kn / fc_c
                        if ft_c < math.inf:
                            dp += abs(dpt) * kt / ft_c
                        if m_c < math.inf:
                            dp += abs(dpr) * kr / m_c
                        bst[L.S_P, b] += dp
                        broken = bst[L.S_P, b] >= rec[b, L.PAR + L.P_PULT]
                        kap = 0.0
                    e_release = 0.5 * (N * N / kn + (T * T / kt if kt > 0.0 else 0.0)
                                       + (W * W / kr if kr > 0.0 else 0.0))
                else:  # damage
                    N0, T, W = kn * dn, kt * dtt, kr * th
                    s = damage_load_factor(kind, N0, T, W, fn_c, fc_c, ft_c, m_c)
                    if commit and s > bst[L.S_SMAX, b]:
                        bst[L.S_SMAX, b] = s
                    eta = damage_from_memory(inel, bst[L.S_SMAX, b], rec[b, L.PAR + L.P_SOFT])
                    e0 = 0.5 * ((kn * dn * dn if dn > 0.0 else 0.0) + kt * dtt * dtt + kr * th * th)
                    if commit and eta > bst[L.S_ETA, b]:
                        # dissipation E0 dη, E0 at mid-step (trapezoid with the last step's state)
                        dn0, dt0, th0 = bst[L.S_DN, b], bst[L.S_DT, b], bst[L.S_TH, b]
                        e_prev = 0.5 * ((kn * dn0 * dn0 if dn0 > 0.0 else 0.0) + kt * dt0 * dt0
                                        + kr * th0 * th0)
                        bacc[A_EI, b] = 0.5 * (e0 + e_prev) * (eta - bst[L.S_ETA, b])
                        ev |= EV_DAMAGE
                    bst[L.S_ETA, b] = eta
                    f = 1.0 - eta
                    N = N0 * f if N0 > 0.0 else N0
                    T *= f
                    W *= f
                    kap, tn, tt, tm = kappa_terms(kind, N0, kt * dtt, kr * th, fn_c, fc_c, ft_c,
                                                  m_c)
                    broken = eta >= 1.0
                    # compression: not damaged
                    e_release = 0.5 * (kn * dn * dn if dn < 0.0 else 0.0)
            keep = record or broken or inel != BRITTLE
            if keep:
                bst[L.S_DN, b] = dn
                bst[L.S_DT, b] = dtt
                bst[L.S_TH, b] = th
                bst[L.S_KAPPA, b] = kap
                bst[L.S_KN, b] = tn
                bst[L.S_KT, b] = tt
                bst[L.S_KM, b] = tm
            if broken and commit:
                # failure: the pair becomes a frictional contact without cohesion, this step;
                # the loads at failure wait in S_FN.. for the log (``events.shared_part``,
                # which clears them)
                bint[b, L.I_INTACT] = 0
                bij[b, J_LAW] = -1
                bint[b, L.I_MODE] = failure_mode(N, tn, tt, tm)
                bst[L.S_FN, b] = N
                bst[L.S_FT, b] = T
                bst[L.S_M, b] = W
                for c in range(3):  # a broken bond's dashpots carry nothing
                    bst[L.S_FDN + c, b] = 0.0
                # the bond's energy leaves the bond; what the contact stores at once stays stored
                # (a stiffer or softer contact makes this negative or larger: the force jump)
                e_release -= handover_energy(
                    law, coef[mat[i], mat[j]], radius[i], radius[j], rec[b, L.REF + L.R_D0], d)
                ev |= EV_BREAK
                _no_loads(b, bij, bslot, bacc)
                bacc[A_E, b] = e_release
                bev[b] = ev
                events |= ev
                continue
            # --- dashpots, then the loads on the particles: the work conjugates of (δn, δt, θ)
            # (conjugates.py), tension-positive N, T, M as the criteria read them
            g = lever_factor(nx, ny, d, r1x, r1y, r2x, r2y)
            cn = rec[b, L.PAR + L.P_CN]
            ct = rec[b, L.PAR + L.P_CT]
            cr = rec[b, L.PAR + L.P_CR]
            if cn != 0.0 or ct != 0.0 or cr != 0.0:  # (bonds without dashpots skip the rates)
                v2x, v2y = v[j, 0], v[j, 1]
                if periodic:  # relative velocity v1 - v2 + L d: the affine field's part
                    v2x -= cellv[CV_L] * dx + cellv[CV_L + 1] * dy
                    v2y -= cellv[CV_L + 2] * dx + cellv[CV_L + 3] * dy
                dn_dot, dt_dot, th_dot = conjugate_rates(
                    v[i, 0], v[i, 1], omega[i], v2x, v2y, omega[j], nx, ny, g,
                    r1x, r1y, r2x, r2y)
                nd = cn * dn_dot
                td = ct * dt_dot
                wd = cr * th_dot
                N += nd
                T += td
                W += wd
                if dt > 0.0:  # trapezoid of the last and new dashpot loads over the step
                    e_d = 0.5 * ((bst[L.S_FDN, b] + nd) * dn_dot
                                 + (bst[L.S_FDT, b] + td) * dt_dot
                                 + (bst[L.S_FDM, b] + wd) * th_dot) * dt
                    if ordered:
                        e_group += e_d
                    else:
                        bacc[A_ED, b] = e_d
                bst[L.S_FDN, b] = nd
                bst[L.S_FDT, b] = td
                bst[L.S_FDM, b] = wd
            if keep:
                bst[L.S_FN, b] = N
                bst[L.S_FT, b] = T
                bst[L.S_M, b] = W
            fx, fy, tau1, tau2 = conjugate_loads(N, T, W, nx, ny, g, r1x, r1y, r2x, r2y)
            e = bij[b, J_S1]
            if e < 0:
                force[i, 0] += fx
                force[i, 1] += fy
                torque[i] += tau1
            else:
                bslot[e, SL_FX] = fx
                bslot[e, SL_FY] = fy
                bslot[e, SL_T] = tau1
            e = bij[b, J_S2]
            if e < 0:
                force[j, 0] -= fx
                force[j, 1] -= fy
                torque[j] += tau2
            else:
                bslot[e, SL_FX] = -fx  # a + (-f) is a - f, bitwise
                bslot[e, SL_FY] = -fy
                bslot[e, SL_T] = tau2
            if periodic:
                bacc[A_DX, b] = dx
                bacc[A_DY, b] = dy
                bacc[A_FX, b] = fx
                bacc[A_FY, b] = fy
            if ev != 0:  # (0 already: the serial pass clears what it read)
                bev[b] = ev
            events |= ev
        if ordered:
            bacc[A_E, nb + grp] = e_group
        bev[nb + grp] = events


@keyed
@njit(cache=True, inline="always")
def add_bond_loads(p0, p1, force, torque, bslot, boff):
    """Add the bonds' loads on particles p0 .. p1 - 1 (their slots, in increasing bond index:
    module doc). The caller (the pair pass) does it before any pair load on them. A bond that
    did not act holds zeros, and adding +0 leaves any sum that started at +0 (forces are
    cleared before the pass) as it was. ``boff`` empty: no bonds."""
    if boff.shape[0] == 0 or boff[p0] == boff[p1]:  # (no slots there: most ranges)
        return
    for p in range(p0, p1):
        e0 = boff[p]
        e1 = boff[p + 1]
        if e0 == e1:
            continue
        fx = force[p, 0]
        fy = force[p, 1]
        tq = torque[p]
        for e in range(e0, e1):
            fx += bslot[e, SL_FX]
            fy += bslot[e, SL_FY]
            tq += bslot[e, SL_T]
        force[p, 0] = fx
        force[p, 1] = fy
        torque[p] = tq


@keyed
@njit(cache=True, parallel=True)
def bond_pass(x, v, theta, omega, force, torque, radius, rec, bij, bint, bst, hist, dt, step,
              log, info, benergy, cs, record, law, coef, mat, commit, cellv, img, bslot, boff,
              bacc, bev, bperm):
    """Bond forces of one step, or of a probe (``dt`` = 0: nothing is dissipated).

    ``cellv``, ``img``: the periodic cell (``bondem.cell``; empty without one): particle 2
    acts from its image x2 + img[code], the relative velocity has the affine part L d
    (SLLOD), and the bonds' virial Σ f1 ⊗ (x2 + h s - x1) goes to cellv[CV_VIRB:].

    ``commit``: apply the irreversible part — failure (break, hand-over, log), damage and
    plastic flow, re-bonding — at this state (every step does; a probe does only when asked,
    ``Simulation.compute_forces(failure=True)``); a probe without it breaks nothing.

    ``law``, ``coef``, ``mat``: the contact law that takes a broken pair over (its elastic
    energy at the hand-over is not released: see ``handover_energy``).

    ``rec``, ``bst``: the bonds' record (``bonds.layout``: the hot head of ``rec`` is read
    every step, ``bst`` is the state column-wise, (NSTATE, nb)).

    ``record``: store δn, δt, θ, κ and the loads of brittle bonds in ``bst`` (the last step
    of a chunk, a break, a probe); a brittle bond needs no state between steps but its last
    dashpot loads (S_FDN..S_FDM, three streams read and written every step), and not
    writing 10 numbers per bond per step is a third of the pass's memory traffic.

    ``bperm``: the visiting order (``bonds.table.bond_order``); the results are bitwise
    those of the index order.

    ``bslot``, ``boff``, ``bacc``, ``bev``: the tasks and slots (``bonds.table``) and the
    scratch of the pass (``events.scratch_shapes``): the loads in ``bslot`` on return are for
    the pair pass to add (``add_bond_loads``, module doc); the events in ``bev`` are cleared
    by the serial part as it reads them.

    info[0] counts the rows of ``log`` in use; a full log stops logging (the caller flushes
    it after every step chunk and sizes it so that this does not happen). ``cs`` (2, n) is
    scratch for the particles' cos θ and sin θ, computed once per step rather than twice per
    bond.
    """
    periodic = cellv.shape[0] > 0
    if periodic:
        for c in range(4):
            cellv[CV_VIRB + c] = 0.0
    nb = bint.shape[0]
    if nb == 0:
        return
    cos_sin_all(theta, cs)
    task = boff[boff.shape[0] - 1]  # bonds per task, a multiple of GROUP (``bonds.table``)
    for t in prange((nb + task - 1) // task):
        _bonds(t * task, min(nb, (t + 1) * task), x, v, theta, omega, force, torque, radius,
               rec, bij, bint, bst, dt, cs, record, law, coef, mat, commit, cellv, img, bslot,
               bacc, bev, bperm)
    if bperm[nb] == 0:  # out of index order: each group's dashpot dissipation, summed in
        # bond order, and its union of events, in its rows (as the tasks make them in index
        # order; a bond that did not act holds +0, and adding +0 to a sum that started at
        # +0 leaves it as it was)
        for g in prange((nb + GROUP - 1) // GROUP):
            e_group = 0.0
            events = 0
            for b in range(g * GROUP, min(nb, (g + 1) * GROUP)):
                e_group += bacc[A_ED, b]
                events |= bev[b]
            bacc[A_E, nb + g] = e_group
            bev[nb + g] = events
    shared_part(x, cs, radius, rec, bij, bint, bst, hist, step, log, info, benergy, cellv,
                img, bslot, bacc, bev)
