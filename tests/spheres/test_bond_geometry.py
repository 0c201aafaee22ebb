"""The 3D bond's kinematics and loads (issue 33, ``bondem.spheres.bonds.geometry``) from first
principles: an independent scipy reference of the measures, loads = -∂U/∂q by fourth-order
finite differences, momentum balance, rigid motions, exchange of labels, objective rates and
dashpots, zero work over closed loops, continuity of the Jacobian's series.

Every draw: unequal radii (a2 = 1.6 a1), bonded at a random angle across a gap, an overlap
or touching, both particles rotated before bonding; k_n, k_t, k_b, k_tw all different
(k_b != k_tw: the case where a pure couple is not the conjugate). Fixed seeds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from bond_reference import (
    C,
    K,
    L,
    along,
    bond_energy,
    bond_measures,
    bond_reference,
    bonded_pair,
    deform,
    dissipation,
    fd4,
    gradient,
    loop_state,
    qexp,
    qmul,
    rigid,
    unit,
)
from scipy.spatial.transform import Rotation

from bondem.spheres.bonds import geometry as G

EPS = np.finfo(float).eps
GAPS = (0.2, -0.1, 0.0)  # g / L: across a gap, with an overlap, touching
KN, KT, KB, KTW = K


def _ref(p):
    return G.reference(p["x1"], p["x2"], p["q1"], p["q2"], p["a1"], p["a2"])


def _xq(c):
    return c["x1"], c["x2"], c["q1"], c["q2"]


def _size(c) -> float:
    """The size X of the coordinates [m]: differences of O(X) numbers carry ~eps X errors."""
    return max(np.abs(c["x1"]).max(), np.abs(c["x2"]).max()) + 3 * L


def _err(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))


def _load_scale(F1, t1, t2) -> float:
    """One force scale [N] of a set of particle loads (torques over the length scale L)."""
    return float(np.linalg.norm(F1) + (np.linalg.norm(t1) + np.linalg.norm(t2)) / L)


def _mixed_phi(rng, p, twist=0.6, bend=0.6):
    """A relative rotation with a twist and a bending part about the bond's axis [rad]."""
    u0 = unit(p["x2"] - p["x1"])
    return twist * u0 + bend * unit(np.cross(u0, rng.normal(size=3)))


def _cases(seed, rots=(1.2, 0.4), stretch=0.05):
    """(pair, ref, deformed state) for every gap and relative-rotation magnitude [rad]."""
    rng = np.random.default_rng(seed)
    out = []
    for gap in GAPS:
        for rot in rots:
            p = bonded_pair(rng, gap)
            out.append((p, _ref(p), deform(rng, p, stretch if rot > 1e-3 else rot, rot)))
    return out


# --- 1. the measures and the energy against the independent reference -----------------------
def test_measures_and_energy_match_the_scipy_reference():
    """dn, dt, phi, phi_t, phi_b, u, d, s, r1, r2 and U against bond_reference (scipy's
    rotation log), at |phi| = 1.2, 0.4 and 1e-6 rad; and q -> -q changes nothing."""
    for p, ref, c in _cases(1, rots=(1.2, 0.4, 1e-6)):
        m = G.measures(*_xq(c), ref)
        r = bond_measures(*_xq(c), bond_reference(**p))
        # Same closed forms, different operation orders: lengths are differences of O(X)
        # coordinates (d - d0, I2 - I1), each good to a few eps X (64 eps X leaves room); phi
        # is the log of a product of four rotations, a few eps absolute (64 eps), which at
        # |phi| = 1e-6 is only ~1e-11 relative. Elsewhere 1e-12 relative.
        tl, ta = 64 * EPS * _size(c), 64 * EPS
        for key, t in (("dn", tl), ("dt", tl), ("d", tl), ("s", tl), ("r1", tl), ("r2", tl),
                       ("u", tl / L), ("phi", ta), ("phi_t", ta), ("phi_b", ta)):
            scale = np.max(np.abs(r[key]))
            assert _err(m[key], r[key]) <= 1e-12 * scale + t, (key, m[key], r[key])
        # U = ½ Σ k δ²: its error is Σ k |δ| (error of δ) plus 1e-12 relative
        U, Ur = G.energy(*_xq(c), ref, K), bond_energy(r, K)
        tU = (2e-12 * Ur + KN * abs(r["dn"]) * tl + KT * np.linalg.norm(r["dt"]) * tl
              + max(KB, KTW) * np.linalg.norm(r["phi"]) * ta)
        assert abs(U - Ur) <= tU, (U, Ur)
        # -q is the same rotation as q: nothing may change (before and after bonding)
        pm = dict(p, q1=-p["q1"], q2=-p["q2"])
        mm = G.measures(c["x1"], c["x2"], -c["q1"], c["q2"], _ref(pm))
        for key in ("dn", "dt", "phi"):
            assert _err(mm[key], m[key]) <= 1e-12 * np.max(np.abs(m[key])) + tl + ta, key


def test_rotated_particles_bonded_at_an_angle_start_unstressed():
    """At bonding I1 = I2 and ΔQ_i = 1: every measure and load is zero to round-off."""
    rng = np.random.default_rng(2)
    for gap in GAPS:
        p = bonded_pair(rng, gap)
        ref = _ref(p)
        m = G.measures(*_xq(p), ref)
        # a few eps X for the lengths, a few eps for the angle (64 leaves room)
        assert max(abs(m["dn"]), _err(m["dt"], 0)) <= 64 * EPS * _size(p)
        assert _err(m["phi"], 0) <= 64 * EPS
        # I1 = I2 = the middle of the gap: |r1| = a1 + g/2, |r2| = a2 + g/2, r1 - r2 = d0 u0
        d0 = np.linalg.norm(p["x2"] - p["x1"])
        g = d0 - p["a1"] - p["a2"]
        assert abs(np.linalg.norm(m["r1"]) - (p["a1"] + g / 2)) <= 64 * EPS * L
        assert abs(np.linalg.norm(m["r2"]) - (p["a2"] + g / 2)) <= 64 * EPS * L
        assert _err(m["r1"] - m["r2"], p["x2"] - p["x1"]) <= 64 * EPS * _size(p)
        F1, t1, t2 = G.loads(*_xq(p), ref, K)
        # loads = k × (round-off of the measures): kn 64 eps X [N], kb 64 eps [N m]
        assert _err(F1, 0) <= 2 * KN * 64 * EPS * _size(p)
        assert max(_err(t1, 0), _err(t2, 0)) <= 64 * EPS * (KN * _size(p) * L + KB + KTW)


# --- 2. loads = -∂U/∂q by fourth-order central differences -----------------------------------
@pytest.mark.parametrize("rot", [1.2, 0.6, 1e-6])
def test_loads_are_minus_the_gradient_of_the_energy(rot):
    """h = 1e-3 of the scale (L for positions, 1 rad for rotations). The stencil's truncation
    is (h⁴/30) f⁽⁵⁾; U is analytic with a length scale λ >= L/2 (levers, d) and unit angular
    scale, so |f⁽⁵⁾| <~ 5! U/λ⁵ (Cauchy) and the error is <~ 4 (h/λ)⁴ U/λ ~ 6e-11 U/λ, with
    U/λ <= the load scale S for our deformations (|δ| <~ λ). Round-off: 1.5 eps U/h ~ 3e-13 S.
    Tolerance 1e-10 S; observed <= 4e-13 S (round-off dominated: halving h changes nothing).
    At |phi| = 1e-6 everything is displaced by ~1e-6 so that the bending/twist loads
    (~k_b 1e-6) are not drowned in the round-off of the others."""
    for _, ref, c in _cases(3 + int(rot * 10), rots=(rot,)):
        F1, t1, t2 = G.loads(*_xq(c), ref, K)

        def energy_of(cc, ref=ref):
            return G.energy(*_xq(cc), ref, K)

        gF1, gF2, gt1, gt2 = gradient(energy_of, c, 1e-3 * L, 1e-3)
        S = _load_scale(F1, t1, t2)
        tol = 1e-10 * S
        assert _err(F1, gF1) <= tol, (F1, gF1)
        assert _err(-F1, gF2) <= tol, (-F1, gF2)
        assert _err(t1, gt1) <= tol * L, (t1, gt1)
        assert _err(t2, gt2) <= tol * L, (t2, gt2)
        # the test would see the naive couple: the centre force (k_tw - k_b) φ_t φ_b / d
        m = G.measures(*_xq(c), ref)
        centre = (KTW - KB) * m["phi_t"] * np.linalg.norm(m["phi_b"]) / m["d"]
        if rot > 0.1:
            assert abs(centre) > 1e3 * tol


# --- 3. momentum balance --------------------------------------------------------------------
def test_no_net_force_nor_moment():
    """F2 = -F1 by construction; Σ(x × F + τ) = (x1 - x2) × F1 + τ1 + τ2 must vanish: the
    energy is invariant under rigid rotations about the origin. Round-off: products of
    O(X S) terms, 64 eps (X S + |τ|). The pairs are put far (~10 L) from the origin."""
    rng = np.random.default_rng(4)
    for gap in GAPS:
        for rot in (1.2, 0.3, 1e-6):
            p = bonded_pair(rng, gap, x0=rng.uniform(-10, 10, 3) * L)
            c = deform(rng, p, 0.05, rot)
            F1, t1, t2 = G.loads(*_xq(c), _ref(p), K)
            mom = np.cross(c["x1"], F1) + np.cross(c["x2"], -F1) + t1 + t2
            tau = np.linalg.norm(t1) + np.linalg.norm(t2)
            assert _err(mom, 0) <= 64 * EPS * (_size(c) * np.linalg.norm(F1) + tau), mom


# --- 4. rigid motions -----------------------------------------------------------------------
def _big_rotation(a):
    """Large rotations composed about three axes: Rz(a0) Ry(a1) Rx(a2)."""
    R = [Rotation.from_rotvec(t * np.eye(3)[k]) for k, t in zip((2, 1, 0), a, strict=True)]
    return R[0] * R[1] * R[2]


MOTIONS = [((2.1, -1.3, 0.9), (4.0, -3.0, 5.0)), ((-2.9, 2.2, 2.7), (-1.0, 7.0, 2.0)),
           ((0.5, 3.0, -1.7), (0.0, 0.0, 0.0))]


def _move(c, R, t):
    x1, q1 = rigid(R, np.asarray(t) * L, c["x1"], c["q1"])
    x2, q2 = rigid(R, np.asarray(t) * L, c["x2"], c["q2"])
    return dict(x1=x1, x2=x2, q1=q1, q2=q2)


def test_rigid_motions_of_a_bond_in_its_reference_state_load_nothing():
    rng = np.random.default_rng(5)
    for gap in GAPS:
        p = bonded_pair(rng, gap)
        ref = _ref(p)
        for a, t in MOTIONS:
            c = _move(p, _big_rotation(a), t)
            m = G.measures(*_xq(c), ref)
            # the same round-off budget as at bonding (64 eps X; 64 eps for the angle)
            tl = 64 * EPS * _size(c)
            assert max(abs(m["dn"]), _err(m["dt"], 0)) <= tl, (m["dn"], m["dt"])
            assert _err(m["phi"], 0) <= 64 * EPS, m["phi"]
            F1, t1, t2 = G.loads(*_xq(c), ref, K)
            # relative to the load scale k_n L: 2 kn tl (and torques × the lever ~ 3 L)
            assert _err(F1, 0) <= 2 * KN * tl
            assert max(_err(t1, 0), _err(t2, 0)) <= 2 * KN * tl * 3 * L + 64 * EPS * KTW


def test_a_preloaded_bond_moved_rigidly_keeps_its_loads():
    """Pre-loaded in stretch, shear, bending and twist, then moved by large composed rotations
    and translations: the scalars (dn, |dt|, phi_t, |phi_b|, U) stay, the vectors (dt, phi,
    F1, τ1, τ2) turn with the motion. 1e-12 relative plus the 64 eps X of the coordinates."""
    rng = np.random.default_rng(6)
    for gap in GAPS:
        p = bonded_pair(rng, gap)
        ref = _ref(p)
        c0 = deform(rng, p, 0.05, 0.0, phi=_mixed_phi(rng, p))
        m0 = G.measures(*_xq(c0), ref)
        # all four modes present
        assert abs(m0["dn"]) > 1e-3 * L and np.linalg.norm(m0["dt"]) > 1e-3 * L
        assert abs(m0["phi_t"]) > 0.05 and np.linalg.norm(m0["phi_b"]) > 0.05
        L0 = G.loads(*_xq(c0), ref, K)
        U0 = G.energy(*_xq(c0), ref, K)
        for a, t in MOTIONS:
            R = _big_rotation(a)
            c = _move(c0, R, t)
            m = G.measures(*_xq(c), ref)
            tl = 64 * EPS * _size(c) + 1e-12 * L
            ta = 64 * EPS + 1e-12
            assert abs(m["dn"] - m0["dn"]) <= tl
            assert _err(m["dt"], R.apply(m0["dt"])) <= tl
            assert _err(m["phi"], R.apply(m0["phi"])) <= ta
            assert abs(m["phi_t"] - m0["phi_t"]) <= ta
            assert abs(G.energy(*_xq(c), ref, K) - U0) <= 1e-12 * U0 + KN * L * tl
            F1, t1, t2 = G.loads(*_xq(c), ref, K)
            S = _load_scale(*L0)
            tol = 1e-12 * S + 2 * KN * tl
            assert _err(F1, R.apply(L0[0])) <= tol
            assert _err(t1, R.apply(L0[1])) <= tol * 3 * L
            assert _err(t2, R.apply(L0[2])) <= tol * 3 * L
            # the user-facing loads: N, |T|, |M_b|, M_t
            for key, k in (("dt", KT), ("phi_b", KB)):
                assert abs(k * np.linalg.norm(m[key]) - k * np.linalg.norm(m0[key])) <= k * tl


# --- 5. exchange of labels ------------------------------------------------------------------
def _swap(c):
    return dict(x1=c["x2"], x2=c["x1"], q1=c["q2"], q2=c["q1"])


def test_exchanging_the_labels_changes_nothing():
    """Particle 1 <-> 2, the reference taken in the swapped order: u -> -u, I2 - I1 -> -(I2 -
    I1), ΔQ1 ΔQ2ᵀ -> its transpose, so dn, phi_t, U stay, dt -> -dt, phi -> -phi (|dt|,
    |phi_b| stay), F1 -> F2 = -F1, τ1 <-> τ2; ω_m is symmetric, so ρ_n stays, ρ_t -> -ρ_t,
    ρ_φ -> -ρ_φ, and the dashpot loads swap like the elastic ones. Round-off as in test 1."""
    rng = np.random.default_rng(7)
    for gap in GAPS:
        p = bonded_pair(rng, gap)
        ps = dict(x1=p["x2"], x2=p["x1"], q1=p["q2"], q2=p["q1"], a1=p["a2"], a2=p["a1"])
        ref, refs = _ref(p), _ref(ps)
        c = deform(rng, p, 0.05, 0.0, phi=_mixed_phi(rng, p, 0.7, 0.8))
        cs = _swap(c)
        m, ms = G.measures(*_xq(c), ref), G.measures(*_xq(cs), refs)
        tl, ta = 64 * EPS * _size(c) + 1e-12 * L, 64 * EPS + 1e-12
        assert abs(ms["dn"] - m["dn"]) <= tl
        assert _err(ms["dt"], -m["dt"]) <= tl
        assert _err(ms["phi"], -m["phi"]) <= ta
        assert abs(ms["phi_t"] - m["phi_t"]) <= ta
        assert _err(ms["phi_b"], -m["phi_b"]) <= ta
        U, Us = G.energy(*_xq(c), ref, K), G.energy(*_xq(cs), refs, K)
        assert abs(U - Us) <= 1e-12 * U + KN * L * tl
        F1, t1, t2 = G.loads(*_xq(c), ref, K)
        G1, s1, s2 = G.loads(*_xq(cs), refs, K)
        tol = 1e-12 * _load_scale(F1, t1, t2) + 2 * KN * tl
        assert _err(G1, -F1) <= tol
        assert _err(s1, t2) <= tol * 3 * L and _err(s2, t1) <= tol * 3 * L
        v = rng.normal(size=(4, 3)) * np.array([[0.1], [0.1], [100.0], [100.0]])
        rn, rt, rp = G.rates(*_xq(c), v[0], v[1], v[2], v[3], ref)
        sn, st, sp = G.rates(*_xq(cs), v[1], v[0], v[3], v[2], refs)
        # rates: 1e-12 relative to the rate scale |v| + |ω| X
        tr = 1e-12 * (np.abs(v[:2]).max() + np.abs(v[2:]).max() * 3 * L)
        assert abs(sn - rn) <= tr and _err(st, -rt) <= tr
        assert _err(sp, -rp) <= 1e-12 * np.abs(v[2:]).max()
        D1 = G.dashpot_loads(*_xq(c), v[0], v[1], v[2], v[3], ref, C)
        D2 = G.dashpot_loads(*_xq(cs), v[1], v[0], v[3], v[2], refs, C)
        td = 1e-12 * _load_scale(*D1[:3])
        assert _err(D2[0], -D1[0]) <= td
        assert _err(D2[1], D1[2]) <= td * L and _err(D2[2], D1[1]) <= td * L
        assert abs(D2[3] - D1[3]) <= 1e-12 * abs(D1[3])


# --- 6. objective rates and dashpots --------------------------------------------------------
def _preloaded(seed, rot=1.0):
    """Bonds pre-loaded in the four modes, |phi| ~ ``rot`` [rad] (twist 0.7, bending 0.8)."""
    rng = np.random.default_rng(seed)
    for gap in GAPS:
        p = bonded_pair(rng, gap)
        phi = _mixed_phi(rng, p, 0.7 * rot, 0.8 * rot)
        yield rng, _ref(p), deform(rng, p, 0.05 * min(rot, 1.0), 0.0, phi=phi)


VS, WS = 0.1, 100.0  # velocity [m/s] and spin [rad/s] scales of the draws (WS L = VS / 1)


def test_a_rigid_velocity_field_has_zero_rates_and_dissipates_nothing():
    """v_i = V + Ω × x_i, ω_i = Ω on a bond pre-loaded in all four modes: dt and phi co-rotate
    (their rates are Ω × dt and Ω × phi), so the objective rates are sums of O(VS + WS X)
    terms that cancel: 64 eps (VS + WS X) [m/s], 64 eps WS (1 + |phi|) [rad/s]."""
    for rng, ref, c in _preloaded(8):
        V, Om = VS * rng.normal(size=3), WS * rng.normal(size=3)
        v = (V + np.cross(Om, c["x1"]), V + np.cross(Om, c["x2"]), Om, Om)
        rn, rt, rp = G.rates(*_xq(c), *v, ref)
        tv = 64 * EPS * 3 * (VS + WS * _size(c))
        tw = 64 * EPS * 3 * WS * 3
        assert abs(rn) <= tv and _err(rt, 0) <= tv and _err(rp, 0) <= tw, (rn, rt, rp)
        F1, t1, t2, P = G.dashpot_loads(*_xq(c), *v, ref, C)
        # loads = c × (round-off of the rates); power against a generic one ~ c VS² + c WS²
        assert _err(F1, 0) <= 2 * (C[0] + C[1]) * tv
        assert max(_err(t1, 0), _err(t2, 0)) <= 2 * ((C[0] + C[1]) * tv * 3 * L
                                                     + (C[2] + C[3]) * tw)
        assert abs(P) <= 64 * EPS * ((C[0] + C[1]) * VS**2 + (C[2] + C[3]) * WS**2)


@pytest.mark.parametrize(("spin", "rot"), [(True, 1.0), (False, 1.0), (True, 1e-6)])
def test_rates_are_the_co_rotated_time_derivatives_of_the_measures(spin, rot):
    """ρ_n = dn', ρ_t = dt' - ω_m × dt, ρ_φ = phi' - ω_m × phi, the derivatives taken by the
    fourth-order stencil along the exact motion (h = 1e-3 of the time the motion takes to move
    by L or turn by 1 rad: truncation <~ 4 (2e-3)⁴ ~ 6e-11 of the rate scale, round-off
    eps X / h ~ 3e-13 of it; tolerance 1e-10). With ω1 = ω2 = 0 they are the plain derivatives
    and ρ_φ = 0. Then the dashpots: their power (returned, and Σ F·v + τ·ω) is -2D <= 0 with
    D from these independent rates, their loads are -∂D/∂q̇ (D is quadratic in the velocities:
    central differences with a step of the velocity scale are exact but for round-off,
    1e-11), and they exert no net force nor net moment (D vanishes on rigid motions).
    |phi| ~ 1e-6: the series of the rotation log and of the Jacobians."""
    for rng, ref, c in _preloaded(9 + spin, rot):
        v = [VS * rng.normal(size=3), VS * rng.normal(size=3),
             WS * spin * rng.normal(size=3), WS * spin * rng.normal(size=3)]
        h = 1e-3 * min(L / VS, 1.0 / WS)

        def meas(t, key, v=v, c=c, ref=ref):
            return G.measures(*_xq(along(c, v, t)), ref)[key]

        dn_dot = fd4(lambda t: meas(t, "dn"), h)
        dt_dot = fd4(lambda t: meas(t, "dt"), h)
        phi_dot = fd4(lambda t: meas(t, "phi"), h)
        m = G.measures(*_xq(c), ref)
        wm = 0.5 * (v[2] + v[3])
        want = (dn_dot, dt_dot - np.cross(wm, m["dt"]), phi_dot - np.cross(wm, m["phi"]))
        rn, rt, rp = G.rates(*_xq(c), *v, ref)
        scale = VS + WS * 3 * L
        assert abs(rn - want[0]) <= 1e-10 * scale, (rn, want[0])
        assert _err(rt, want[1]) <= 1e-10 * scale, (rt, want[1])
        assert _err(rp, want[2]) <= 1e-10 * WS, (rp, want[2])
        if not spin:
            assert _err(rp, 0) <= 64 * EPS * VS / L
        D = dissipation(*want, m["u"])
        F1, t1, t2, P = G.dashpot_loads(*_xq(c), *v, ref, C)
        assert abs(P - (F1 @ (v[0] - v[1]) + t1 @ v[2] + t2 @ v[3])) <= 1e-12 * D
        assert P <= 0.0 and abs(P + 2 * D) <= 1e-9 * D, (P, -2 * D)
        grads = []
        for i in range(4):
            g = np.zeros(3)
            for k in range(3):
                step = np.zeros((4, 3))
                step[i, k] = VS if i < 2 else WS

                def diss(sign, step=step, v=v, c=c, ref=ref, u=m["u"]):
                    w = [v[j] + sign * step[j] for j in range(4)]
                    return dissipation(*G.rates(*_xq(c), *w, ref), u)

                g[k] = -(diss(1) - diss(-1)) / (2 * step[i, k])
            grads.append(g)
        S = _load_scale(F1, t1, t2)
        assert _err(F1, grads[0]) <= 1e-11 * S and _err(-F1, grads[1]) <= 1e-11 * S
        assert _err(t1, grads[2]) <= 1e-11 * S * L and _err(t2, grads[3]) <= 1e-11 * S * L
        mom = np.cross(c["x1"] - c["x2"], F1) + t1 + t2
        assert _err(mom, 0) <= 64 * EPS * S * _size(c)


def test_dashpots_never_deliver_power():
    """Σ F·v + τ·ω = -2D <= 0 for any velocities (D >= 0 a sum of squares)."""
    rng = np.random.default_rng(11)
    for _, ref, c in _preloaded(12):
        for _ in range(20):
            v = [s * rng.normal(size=3) for s in (VS, VS, WS, WS)]
            F1, t1, t2, P = G.dashpot_loads(*_xq(c), *v, ref, C)
            D = dissipation(*G.rates(*_xq(c), *v, ref), G.measures(*_xq(c), ref)["u"])
            assert P <= 0.0 and abs(P + 2 * D) <= 1e-12 * D


# --- 7. closed loops do no work -------------------------------------------------------------
def _power(st, ref, v) -> float:
    """dW/ds = F1·x1' + F2·x2' + τ1·ω1 + τ2·ω2 (F2 = -F1)."""
    F1, t1, t2 = G.loads(*_xq(st), ref, K)
    return float(F1 @ (v[0] - v[1]) + t1 @ v[2] + t2 @ v[3])


def _square_loop_work(c, ref, n, A=0.9, B=0.8):
    """Trapezoid-rule work around (0,0) -> (A,0) -> (A,B) -> (0,B) -> (0,0) with n steps a
    side, the orientations advanced by increments q <- exp(Δθ) ⊗ q as an integrator does
    (each side turns about a fixed axis, so the increments are exact). Returns W, U_peak and
    the end state."""
    corners = [(0, 0), (A, 0), (A, B), (0, B), (0, 0)]
    cur = loop_state(c, 0.0, 0.0)[0]
    W, peak = 0.0, G.energy(*_xq(cur), ref, K)
    for (a0, b0), (a1, b1) in zip(corners[:-1], corners[1:], strict=True):
        da, db = a1 - a0, b1 - b0
        f = []
        for k in range(n + 1):
            s = k / n
            exact, rates = loop_state(c, a0 + s * da, b0 + s * db)
            v = rates(da, db)
            if k > 0:  # advance the orientations by the step's (constant-axis) rotations
                cur = dict(exact, q1=qmul(qexp(v[2] / n), cur["q1"]),
                           q2=qmul(qexp(v[3] / n), cur["q2"]))
            f.append(_power(cur, ref, v))
            peak = max(peak, G.energy(*_xq(cur), ref, K))
        f = np.array(f)
        W += (f.sum() - 0.5 * (f[0] + f[-1])) / n
    return W, peak, cur


def test_a_closed_loop_of_rotations_does_no_work_and_restores_the_loads():
    """∮ = 0 exactly (the loads are -∂U/∂q); the trapezoid rule's residual on the piecewise
    loop is W_N = C2/N² + C4/N⁴ + ... (C2 = (1/12) Σ_sides [f'], ~6e-3 U_peak here), so
    W_N / W_2N = 4 + 3 (C4/C2)/N²: with derivative ratios C4/C2 ~ (A, B ~ 1 rad)⁻² ~ 1,
    within 4 ± 0.01 from N = 32 on. Richardson's (4 W_2N - W_N)/3 removes C2: ~C4/N⁴
    ~ 4e-10 U_peak at N = 64, below 1e-9 U_peak. Every load comes back to its start value:
    the incremental orientations carry ~4N eps of round-off (tolerance 16·4N eps)."""
    for _, ref, c in _preloaded(13):
        start = loop_state(c, 0.0, 0.0)[0]
        L0 = G.loads(*_xq(start), ref, K)
        W, ends = {}, {}
        for n in (32, 64, 128):
            W[n], peak, ends[n] = _square_loop_work(c, ref, n)
        assert W[128] != 0.0 and abs(W[128]) <= 1e-5 * peak  # h²/12 × O(1): the rule's own
        for n in (32, 64):
            assert 3.99 <= W[n] / W[2 * n] <= 4.01, (n, W[n], W[2 * n], W[n] / W[2 * n])
        assert abs(4 * W[128] - W[64]) / 3 <= 1e-9 * peak, ((4 * W[128] - W[64]) / 3, peak)
        for n, e in ends.items():
            got = G.loads(*_xq(e), ref, K)
            tol = 16 * 4 * n * EPS * _load_scale(*L0)
            assert _err(got[0], L0[0]) <= tol
            assert max(_err(got[1], L0[1]), _err(got[2], L0[2])) <= tol * 3 * L


def test_a_smooth_closed_loop_does_no_work_to_round_off():
    """On a smooth periodic loop (α, β) = (A sin 2πs, B (1 - cos 2πs)) (it encloses the area
    π A B) the trapezoid rule converges faster than any power of N: with N = 256 the work is
    round-off, |W| <= 1e-9 U_peak (the summed round-off is ~N eps U_peak ~ 6e-14)."""
    for _, ref, c in _preloaded(14):
        n, A, B = 256, 0.9, 0.8
        f, peak = [], 0.0
        for k in range(n):
            t = 2 * np.pi * k / n
            st, rates = loop_state(c, A * np.sin(t), B * (1 - np.cos(t)))
            f.append(_power(st, ref, rates(2 * np.pi * A * np.cos(t), 2 * np.pi * B * np.sin(t))))
            peak = max(peak, G.energy(*_xq(st), ref, K))
        W = sum(f) / n
        assert abs(W) <= 1e-9 * peak, (W, peak)
        assert max(np.abs(f)) > 1e-2 * peak  # the loop does work on the way: not a trivial test


# --- 8. the Jacobian's series ---------------------------------------------------------------
# the two switches of ``relative_rotation``: c(θ) by its series below θ = SERIES_BELOW; φ and
# c(θ) by the series of atan below |v| = sin(θ/2) = 1e-3
SWITCHES = [pytest.param(G.SERIES_BELOW, id="c-series"),
            pytest.param(2.0 * math.asin(1e-3), id="atan-series")]


@pytest.mark.parametrize("theta_s", SWITCHES)
def test_loads_are_continuous_across_the_series_switch(theta_s):
    """θ = |phi| = θ_s (1 + kδ), k = -3, -1, 1, 3, δ = 1e-9: two states below a switch to a
    series, two above. The loads are smooth in θ, so their third difference
    L3 - 3 L1 + 3 L-1 - L-3 is (2δθ)³ L''' ~ 0 while a jump J at the switch gives 2J. With
    q1⁰ = q2⁰ = 1 the relative rotation is exp(phi) without rounding of the products: phi,
    and the rotational loads (k_n = k_t = 0), are good to a few eps relative: the 8 ulps of
    the difference stay below 1e-12 of the load scale (c(θ) θ² >= 3e-7: the test sees series
    errors δc >~ 1e-5). With k_n, k_t too, dt ~ θ L is a difference of O(X) coordinates,
    eps X / (θ L) ~ 6e-12 relative a state: 8 of those, 5e-11."""
    rng = np.random.default_rng(15)
    a1, a2 = L, 1.6 * L
    u0 = unit(rng.normal(size=3))
    one = np.array([1.0, 0.0, 0.0, 0.0])
    p = dict(x1=np.zeros(3), x2=(a1 + a2 + 0.2 * L) * u0, q1=one, q2=one, a1=a1, a2=a2)
    ref = _ref(p)
    n = unit(0.6 * u0 + unit(np.cross(u0, rng.normal(size=3))))  # twist and bending
    for k_, tol in (((0, 0, KB, KTW), 1e-12), ((0, 0, KTW, KB), 1e-12), (K, 5e-11)):
        out = []
        for k in (-3, -1, 1, 3):
            c = dict(p, q1=qexp(theta_s * (1 + k * 1e-9) * n))
            f1, t1, t2 = G.loads(*_xq(c), ref, k_)
            out.append(np.concatenate([f1, t1 / L, t2 / L]))
        out = np.array(out)
        S = np.abs(out).max()
        third = out[3] - 3 * out[2] + 3 * out[1] - out[0]
        assert np.abs(third).max() <= tol * S, (third, S)
        # and the states straddle the switch as intended
        th = [np.linalg.norm(G.measures(*_xq(dict(p, q1=qexp(theta_s * (1 + k * 1e-9) * n))),
                                        ref)["phi"]) for k in (-1, 1)]
        assert th[0] < theta_s < th[1]
