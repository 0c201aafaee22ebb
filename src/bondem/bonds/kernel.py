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
loop. What is shared — the energy sums, the break log, the pairs' flags in the contact
list, the periodic cell's virial — is done in one serial pass in bond order, which visits
only the groups of GROUP bonds that had an event (a dashpot, damage, plastic flow, a
break, a re-bond) and, outside a periodic cell, only their bonds that had one.
"""

from __future__ import annotations

import math

from numba import njit, prange

from ..contact.normal import elastic_normal_energy
from ..contact.pair import BONDED, C_KN, H_BOND, H_FD, contact_reach
from ..kernel_cache import keyed
from ..periodic_cell.cell import CV_L, CV_VIRB
from ..trig import cos_sin_all
from . import layout as L
from .conjugates import conjugate_loads, conjugate_rates, lever_factor
from .criteria import failure_mode, kappa_terms, kappa_terms_inv
from .inelastic import (
    BRITTLE,
    PLASTIC,
    damage_from_memory,
    damage_load_factor,
    plastic_return,
)
from .table import (
    GROUP,
    HOT_PAR,
    HOT_REF,
    J_IMG,
    J_LAW,
    J_P1,
    J_P2,
    J_S1,
    J_S2,
    broken_offset,
    hot_row,
    offsets_size,
    rot,
    set_reference,
)

# the load slots ``bslot`` (2 nb, NSLOT), zero for a bond that did not act
SL_FX = 0  # force on the particle [N]
SL_FY = 1
SL_T = 2  # torque on the particle [N m]
NSLOT = 3
# per-bond scratch ``bacc`` (nb, NACC; NACC_PERIODIC in a periodic cell)
A_E = 0  # EV_DAMP: the dashpots' dissipation of the step [J]; EV_BREAK: the energy released
A_EI = 1  # EV_DAMAGE / EV_PLASTIC: the damage's or plastic flow's dissipation [J]
A_DX = 2  # periodic, for the virial: x1 - (x2 + h s) [m] (0 for a bond that did not act)
A_DY = 3
A_FX = 4  # periodic: the force on particle 1 [N] (0 for a bond that did not act)
A_FY = 5
NACC = 2
NACC_PERIODIC = 6
# events of the step (bev[b], int8; bev[nb + g]: their union over group g of GROUP bonds)
EV_DAMP = 1
EV_DAMAGE = 2
EV_PLASTIC = 4
EV_BREAK = 8
EV_REBOND = 16


def scratch_shapes(n: int, nb: int, periodic: bool):
    """Shapes of ``bslot``, ``boff``, ``bacc`` and ``bev`` for n particles and nb bonds."""
    return ((2 * nb, NSLOT), (offsets_size(n, nb),),
            (nb, NACC_PERIODIC if periodic else NACC), (nb + (nb + GROUP - 1) // GROUP,))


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
def _arms(b, i, j, cs, bhot):
    """C1 -> I1 and C2 -> I2 of bond b at the particles' current rotations."""
    r1x, r1y = rot(cs[0, i], cs[1, i], bhot[b, HOT_REF + L.R_B1X], bhot[b, HOT_REF + L.R_B1Y])
    r2x, r2y = rot(cs[0, j], cs[1, j], bhot[b, HOT_REF + L.R_B2X], bhot[b, HOT_REF + L.R_B2Y])
    return r1x, r1y, r2x, r2y


@keyed
@njit(cache=True, inline="always")
def _no_loads(b, bij, bslot, bacc):
    """Bond b applies no loads this step (and adds nothing to the virial)."""
    for side in range(2):
        e = bij[b, J_S1 + side]
        if e >= 0:
            for c in range(NSLOT):
                bslot[e, c] = 0.0
    for c in range(NACC, bacc.shape[1]):
        bacc[b, c] = 0.0


@keyed
@njit(cache=True)
def _bonds(b0, b1, x, v, theta, omega, force, torque, radius, bhot, bij, bint, bref, bpar, bst,
           dt, cs, record, law, coef, mat, commit, cellv, img, bslot, bacc, bev):
    """Bonds b0 .. b1 - 1 of the pass (a task): their state, their loads (in place or in
    ``bslot``), their energy terms and events in ``bacc`` / ``bev`` (module doc)."""
    periodic = cellv.shape[0] > 0
    for b in range(b0, b1):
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
                    set_reference(b, i, j, x, theta, radius, bint, bref, ox, oy)
                    hot_row(b, bint, bref, bpar, bhot, bij)
                    for c in range(bst.shape[1]):
                        bst[b, c] = 0.0
                    ev = EV_REBOND
            bev[b] = ev
            continue
        # --- kinematics, eqs. 4-6: n = C2C1 / |C2C1|, t = n rotated by +90°
        dx = x[i, 0] - xj
        dy = x[i, 1] - yj
        d = math.sqrt(dx * dx + dy * dy)
        inv_d = 1.0 / d
        nx, ny = dx * inv_d, dy * inv_d
        tx, ty = -ny, nx
        r1x, r1y, r2x, r2y = _arms(b, i, j, cs, bhot)  # C1 -> I1, C2 -> I2
        i1x, i1y = x[i, 0] + r1x, x[i, 1] + r1y
        i2x, i2y = xj + r2x, yj + r2y
        dn = d - bhot[b, HOT_REF + L.R_D0]
        dtt = (i2x - i1x) * tx + (i2y - i1y) * ty
        th = (theta[i] - bhot[b, HOT_REF + L.R_TH1]) - (theta[j] - bhot[b, HOT_REF + L.R_TH2])
        # --- cohesion law ψ (eq. 7): tension-positive conjugates N, T, W = M of δn, δt, θ
        kn, kt, kr = bhot[b, HOT_PAR + L.P_KN], bhot[b, HOT_PAR + L.P_KT], bhot[b, HOT_PAR + L.P_KR]
        kind = code & 15
        inel = code >> 4
        broken = False
        if inel == BRITTLE:
            N, T, W = kn * dn, kt * dtt, kr * th
            kap, tn, tt, tm = kappa_terms_inv(
                kind, N, T, W, bhot[b, HOT_PAR + L.P_FN], bhot[b, HOT_PAR + L.P_FC],
                bhot[b, HOT_PAR + L.P_FT], bhot[b, HOT_PAR + L.P_MC])
            broken = kap >= 0.0
            e_release = 0.0
            if broken:
                e_release = 0.5 * (kn * dn * dn + kt * dtt * dtt + kr * th * th)
        else:
            fn_c, fc_c = bpar[b, L.P_FN], bpar[b, L.P_FC]
            ft_c, m_c = bpar[b, L.P_FT], bpar[b, L.P_MC]
            if inel == PLASTIC:
                q = 1.0 + bpar[b, L.P_HARD] * bst[b, L.S_P]
                Ntr = kn * (dn - bst[b, L.S_DPN])
                Ttr = kt * (dtt - bst[b, L.S_DPT])
                Wtr = kr * (th - bst[b, L.S_DPR])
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
                    bst[b, L.S_DPN] += dpn
                    bst[b, L.S_DPT] += dpt
                    bst[b, L.S_DPR] += dpr
                    bacc[b, A_EI] = N * dpn + T * dpt + W * dpr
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
                    bst[b, L.S_P] += dp
                    broken = bst[b, L.S_P] >= bpar[b, L.P_PULT]
                    kap = 0.0
                e_release = 0.5 * (N * N / kn + (T * T / kt if kt > 0.0 else 0.0)
                                   + (W * W / kr if kr > 0.0 else 0.0))
            else:  # damage
                N0, T, W = kn * dn, kt * dtt, kr * th
                s = damage_load_factor(kind, N0, T, W, fn_c, fc_c, ft_c, m_c)
                if commit and s > bst[b, L.S_SMAX]:
                    bst[b, L.S_SMAX] = s
                eta = damage_from_memory(inel, bst[b, L.S_SMAX], bpar[b, L.P_SOFT])
                e0 = 0.5 * ((kn * dn * dn if dn > 0.0 else 0.0) + kt * dtt * dtt + kr * th * th)
                if commit and eta > bst[b, L.S_ETA]:
                    # dissipation E0 dη, E0 at mid-step (trapezoid with the last step's state)
                    dn0, dt0, th0 = bst[b, L.S_DN], bst[b, L.S_DT], bst[b, L.S_TH]
                    e_prev = 0.5 * ((kn * dn0 * dn0 if dn0 > 0.0 else 0.0) + kt * dt0 * dt0
                                    + kr * th0 * th0)
                    bacc[b, A_EI] = 0.5 * (e0 + e_prev) * (eta - bst[b, L.S_ETA])
                    ev |= EV_DAMAGE
                bst[b, L.S_ETA] = eta
                f = 1.0 - eta
                N = N0 * f if N0 > 0.0 else N0
                T *= f
                W *= f
                kap, tn, tt, tm = kappa_terms(kind, N0, kt * dtt, kr * th, fn_c, fc_c, ft_c, m_c)
                broken = eta >= 1.0
                e_release = 0.5 * (kn * dn * dn if dn < 0.0 else 0.0)  # compression: not damaged
        keep = record or broken or inel != BRITTLE
        if keep:
            bst[b, L.S_DN] = dn
            bst[b, L.S_DT] = dtt
            bst[b, L.S_TH] = th
            bst[b, L.S_KAPPA] = kap
            bst[b, L.S_KN] = tn
            bst[b, L.S_KT] = tt
            bst[b, L.S_KM] = tm
        if broken and commit:
            # failure: the pair becomes a frictional contact without cohesion, this step;
            # the loads at failure wait in S_FN.. for the log (``_shared``), which clears them
            bint[b, L.I_INTACT] = 0
            bij[b, J_LAW] = -1
            bint[b, L.I_MODE] = failure_mode(N, tn, tt, tm)
            bst[b, L.S_FN] = N
            bst[b, L.S_FT] = T
            bst[b, L.S_M] = W
            # the bond's energy leaves the bond; what the contact stores at once stays stored
            # (a stiffer or softer contact makes this negative or larger: the force jump)
            e_release -= handover_energy(
                law, coef[mat[i], mat[j]], radius[i], radius[j], bref[b, L.R_D0], d)
            ev |= EV_BREAK
            _no_loads(b, bij, bslot, bacc)
            bacc[b, A_E] = e_release
            bev[b] = ev
            continue
        # --- dashpots, then the loads on the particles: the work conjugates of (δn, δt, θ)
        # (conjugates.py), tension-positive N, T, M as the criteria read them
        g = lever_factor(nx, ny, d, r1x, r1y, r2x, r2y)
        cn = bhot[b, HOT_PAR + L.P_CN]
        ct = bhot[b, HOT_PAR + L.P_CT]
        cr = bhot[b, HOT_PAR + L.P_CR]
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
                bacc[b, A_E] = 0.5 * ((bst[b, L.S_FDN] + nd) * dn_dot
                                      + (bst[b, L.S_FDT] + td) * dt_dot
                                      + (bst[b, L.S_FDM] + wd) * th_dot) * dt
                ev |= EV_DAMP
            bst[b, L.S_FDN] = nd
            bst[b, L.S_FDT] = td
            bst[b, L.S_FDM] = wd
        if keep:
            bst[b, L.S_FN] = N
            bst[b, L.S_FT] = T
            bst[b, L.S_M] = W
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
            bacc[b, A_DX] = dx
            bacc[b, A_DY] = dy
            bacc[b, A_FX] = fx
            bacc[b, A_FY] = fy
        bev[b] = ev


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
@njit(cache=True)
def _shared(x, cs, radius, bhot, bij, bint, bref, bst, hist, step, log, info, benergy,
            cellv, img, bslot, bacc, bev):
    """The serial part of the pass, in bond order (module doc): energy sums, breaks (the
    pair's flag in the contact list, the log, the energy released), re-bonds, the virial."""
    periodic = cellv.shape[0] > 0
    nb = bint.shape[0]
    e_dashpot = 0.0  # summed in a register, in bond order
    vxx = vxy = vyx = vyy = 0.0
    for g in range((nb + GROUP - 1) // GROUP):
        if bev[nb + g] == 0 and not periodic:
            continue
        for b in range(g * GROUP, min(nb, (g + 1) * GROUP)):
            if periodic:  # f1 ⊗ r12, r12 = -d (zero for a bond that did not act)
                fx = bacc[b, A_FX]
                fy = bacc[b, A_FY]
                vxx -= fx * bacc[b, A_DX]
                vxy -= fx * bacc[b, A_DY]
                vyx -= fy * bacc[b, A_DX]
                vyy -= fy * bacc[b, A_DY]
            ev = bev[b]
            if ev == 0:
                continue
            if ev & EV_DAMP:
                e_dashpot += bacc[b, A_E]
            if ev & EV_DAMAGE:
                benergy[L.B_DAMAGE] += bacc[b, A_EI]
            if ev & EV_PLASTIC:
                benergy[L.B_PLASTIC] += bacc[b, A_EI]
            slot = bint[b, L.I_SLOT]
            if ev & EV_REBOND and slot >= 0:
                hist[slot, H_BOND] = BONDED
            if ev & EV_BREAK:
                _log_break(b, x, cs, radius, bhot, bij, bint, bref, bst, hist, step, log,
                           info, benergy, cellv, img, bacc, slot)
    benergy[L.B_DAMP] += e_dashpot
    if periodic:
        cellv[CV_VIRB] = vxx
        cellv[CV_VIRB + 1] = vxy
        cellv[CV_VIRB + 2] = vyx
        cellv[CV_VIRB + 3] = vyy


@keyed
@njit(cache=True)
def _log_break(b, x, cs, radius, bhot, bij, bint, bref, bst, hist, step, log, info, benergy,
               cellv, img, bacc, slot):
    """The shared part of bond b's break: the contact list's flag, the energy, the log."""
    i = bij[b, J_P1]
    j = bij[b, J_P2]
    if slot >= 0:
        hist[slot, H_BOND] = broken_offset(radius[i], radius[j], bref[b, L.R_D0])
        # the contact's dashpot did not act while the bond stood: its trapezoid starts from
        # 0 (a value from before the bond was made is stale)
        hist[slot, H_FD] = 0.0
    benergy[L.B_BREAK] += bacc[b, A_E]
    row = info[0]
    if row < log.shape[0]:  # logged at the bond point, the middle of I1 and I2
        ox = oy = 0.0
        if cellv.shape[0] > 0:
            ox = img[bij[b, J_IMG], 0]
            oy = img[bij[b, J_IMG], 1]
        xj = x[j, 0] + ox
        yj = x[j, 1] + oy
        r1x, r1y, r2x, r2y = _arms(b, i, j, cs, bhot)  # as the pass computed them
        i1x, i1y = x[i, 0] + r1x, x[i, 1] + r1y
        i2x, i2y = xj + r2x, yj + r2y
        log[row, L.L_STEP] = step
        log[row, L.L_BOND] = b
        log[row, L.L_ID1] = bint[b, L.I_ID1]
        log[row, L.L_ID2] = bint[b, L.I_ID2]
        log[row, L.L_X] = 0.5 * (i1x + i2x)
        log[row, L.L_Y] = 0.5 * (i1y + i2y)
        log[row, L.L_MODE] = bint[b, L.I_MODE]
        log[row, L.L_FN] = bst[b, L.S_FN]
        log[row, L.L_FT] = bst[b, L.S_FT]
        log[row, L.L_M] = bst[b, L.S_M]
        log[row, L.L_KN] = bst[b, L.S_KN]
        log[row, L.L_KT] = bst[b, L.S_KT]
        log[row, L.L_KM] = bst[b, L.S_KM]
        info[0] = row + 1
    bst[b, L.S_FN] = 0.0
    bst[b, L.S_FT] = 0.0
    bst[b, L.S_M] = 0.0


@keyed
@njit(cache=True, parallel=True)
def bond_pass(x, v, theta, omega, force, torque, radius, bhot, bij, bint, bref, bpar, bst,
              hist, dt, step, log, info, benergy, cs, record, law, coef, mat, commit, cellv,
              img, bslot, boff, bacc, bev):
    """Bond forces of one step, or of a probe (``dt`` = 0: nothing is dissipated).

    ``cellv``, ``img``: the periodic cell (``bondem.cell``; empty without one): particle 2
    acts from its image x2 + img[code], the relative velocity has the affine part L d
    (SLLOD), and the bonds' virial Σ f1 ⊗ (x2 + h s - x1) goes to cellv[CV_VIRB:].

    ``commit``: apply the irreversible part — failure (break, hand-over, log), damage and
    plastic flow, re-bonding — at this state (every step does; a probe does only when asked,
    ``Simulation.compute_forces(failure=True)``); a probe without it breaks nothing.

    ``law``, ``coef``, ``mat``: the contact law that takes a broken pair over (its elastic
    energy at the hand-over is not released: see ``handover_energy``).

    ``record``: store δn, δt, θ, κ and the forces of brittle bonds in ``bst`` (the last step
    of a chunk, a break, a probe); a brittle bond needs no state between steps, and not
    writing 10 numbers per bond per step is a third of the pass's memory traffic.

    ``bslot``, ``boff``, ``bacc``, ``bev``: the tasks and slots (``bonds.table``) and the
    scratch of the pass (``scratch_shapes``): the loads in ``bslot`` on return are for the
    pair pass to add (``add_bond_loads``, module doc).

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
        b0 = t * task
        b1 = min(nb, b0 + task)
        _bonds(b0, b1, x, v, theta, omega, force, torque, radius, bhot, bij, bint, bref, bpar,
               bst, dt, cs, record, law, coef, mat, commit, cellv, img, bslot, bacc, bev)
        for g in range(b0 // GROUP, (b1 + GROUP - 1) // GROUP):
            f = 0
            for b in range(g * GROUP, min(b1, (g + 1) * GROUP)):
                f |= bev[b]
            bev[nb + g] = f
    _shared(x, cs, radius, bhot, bij, bint, bref, bst, hist, step, log, info, benergy, cellv,
            img, bslot, bacc, bev)
