"""The 3D contact law (``bondem.spheres.pair``) on one contact: objectivity under rigid
rotations, the exchange of the pair's labels, the energy of the radial return, momentum and
angular momentum of a two-body integrator, and agreement with the 2D law in a plane.

The law is driven through its standalone kernel ``pair_loads`` with prescribed kinematics
(or the two-body velocity Verlet below): nothing here goes through the 3D engine.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import bondem
from bondem.contact import Hertz, Linear, Luding
from bondem.contact.pair import C_KN, NCOEF, contact_force
from bondem.spheres.pair import (
    H3_FT,
    H3_MR,
    H3_MTW,
    HIST3_FLIP,
    NCOEF3,
    nhist3,
    pair_energy,
    pair_loads,
)
from bondem.validation import BondemInputError

EPS = np.finfo(float).eps

LOADED = dict(friction=0.8, rolling_stiffness=3.0, rolling_friction=0.5,
              twisting_stiffness=2.0, twisting_friction=0.5)
SLIPPING = dict(friction=0.3, rolling_stiffness=3.0, rolling_friction=0.05,
                twisting_stiffness=2.0, twisting_friction=0.05)


def _a(x):
    return np.ascontiguousarray(x, dtype=float)


class Contact:
    """One 3D contact: its model's coefficient row and history row."""

    def __init__(self, model):
        self.model = model
        self.c = _a(model.table([bondem.Material()], dimension=3)[0, 0])
        self.h = np.zeros((1, nhist3(model)))

    def step(self, ov, n, li, lj, vi, vj, wi, wj, m_eff, r_eff, dt):
        """The 15 outputs of ``sphere_contact`` (force on i, torques on i and j, f_n, the
        five dissipations)."""
        return pair_loads(self.model.law, self.c, self.h, 0, float(ov), _a(n), float(li),
                          float(lj), _a(vi), _a(vj), _a(wi), _a(wj), float(m_eff),
                          float(r_eff), float(dt))

    def energy(self, ov, r_eff):
        return pair_energy(self.model.law, self.c, self.h, 0, float(ov), float(r_eff))


def _unit(v):
    return v / np.linalg.norm(v)


def test_tables_and_history_width():
    """3D rows add the twisting columns after the 2D ones; 2D refuses twisting."""
    lin = Linear(kn=1e5, twisting_stiffness=2.0, twisting_friction=0.1)
    mats = [bondem.Material()]
    c3 = lin.table(mats, dimension=3)
    assert c3.shape == (1, 1, NCOEF3)
    np.testing.assert_array_equal(c3[..., :NCOEF], Linear(kn=1e5).table(mats))
    with pytest.raises(BondemInputError, match="acts in 3D only"):
        lin.table(mats)
    with pytest.raises(BondemInputError, match="acts in 3D only"):
        Hertz(young=1e9, poisson=0.3, twisting_friction=0.2).check_dimension(2)
    assert nhist3(Linear(kn=1.0)) == 8
    assert nhist3(Linear(kn=1.0, rolling_stiffness=1.0)) == 12
    assert nhist3(Linear(kn=1.0, twisting_stiffness=1.0)) == 12
    assert nhist3(Luding(k1=1.0, k2=2.0)) == 13
    # a model saved before twisting existed (a checkpoint restores its __dict__) has none
    old = Linear.__new__(Linear)
    old.__dict__.update({k: v for k, v in vars(Linear(kn=1e5)).items()
                         if not k.startswith("twisting")})
    np.testing.assert_array_equal(old.table(mats), Linear(kn=1e5).table(mats))
    assert old.table(mats, dimension=3)[0, 0, NCOEF:].tolist() == [0.0, 0.0]


# two unequal spheres: R_i, R_j [m], overlap [m], masses for m* (only the dashpots read it)
RI, RJ, OV = 0.01, 0.015, 2e-4
D = RI + RJ - OV
R_EFF = RI * RJ / (RI + RJ)


def test_hertz_mindlin_stiffnesses():
    """Hertz–Mindlin from E and ν alone: two spheres of one material have
    1/E* = 2 (1 - ν²)/E and 1/G* = 2 · 2 (2 - ν)(1 + ν)/E; at overlap δ the normal force is
    4/3 E* sqrt(R*) δ^{3/2} and a small tangential displacement s (one step of v_t dt,
    below the Coulomb cap) loads the spring with 8 G* a s, a = sqrt(R* δ) (Mindlin, no
    slip). Same formulas evaluated in another order: a few ulps."""
    E, nu = 7e9, 0.25
    con = Contact(Hertz(young=E, poisson=nu, friction=0.5))
    e_star = E / (2 * (1 - nu**2))
    g_star = E / (4 * (2 - nu) * (1 + nu))
    ov, s = 1e-5, 1e-8
    a = np.sqrt(R_EFF * ov)
    out = con.step(ov, [0.0, 0.0, 1.0], RI - ov / 2, RJ - ov / 2, [s / 1e-6, 0.0, 0.0],
                   [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 1.0, R_EFF, 1e-6)
    np.testing.assert_allclose(out[9], 4.0 / 3.0 * e_star * np.sqrt(R_EFF) * ov**1.5,
                               rtol=1e-14)
    np.testing.assert_allclose(out[0:3], [-8 * g_star * a * s, 0.0, -out[9]], rtol=1e-14)
    assert 8 * g_star * a * s < 0.5 * out[9]  # below the cap


def _geometry(xi, xj):
    """(ov, n, l_i, l_j) of the pair at centres xi, xj (the caller's convention)."""
    dv = xj - xi
    d = np.linalg.norm(dv)
    ov = RI + RJ - d
    return ov, dv / d, RI - 0.5 * ov, RJ - 0.5 * ov


def _load(con, n0, dt):
    """Five steps that load the tangential, rolling and twisting springs (below their caps)
    at a fixed geometry; returns the last outputs."""
    t1 = _unit(np.cross(n0, [0.0, 0.0, 1.0]))
    t2 = np.cross(n0, t1)
    for _ in range(5):
        out = con.step(OV, n0, RI - OV / 2, RJ - OV / 2, 0.2 * t1 - 0.1 * t2, 0.05 * t2,
                       14.0 * t2 + 12.0 * n0, -14.0 * t1 - 8.0 * n0, 1.0, R_EFF, dt)
        assert out[11] == 0.0 and out[12] == 0.0 and out[13] == 0.0  # no slip yet
    return out


def _spin_rigidly(n0, e, angle, nstep, dt=1e-4):
    """Load a contact of normal n0, then turn the pair rigidly by ``angle`` [rad] about the
    axis e through an off-centre point in ``nstep`` steps (positions, velocities Ω × (x - p)
    and spins Ω of each step's time); returns (contact, loads and history after loading,
    loads after the turn, the turn)."""
    con = Contact(Linear(kn=1e5, kt=4e4, **LOADED))
    xi0 = np.array([0.001, 0.002, -0.001])
    xj0 = xi0 + D * n0
    out0 = _load(con, n0, dt)
    h0 = con.h[0].copy()
    big_omega = angle / (nstep * dt)  # [rad/s]
    p = np.array([0.004, -0.003, 0.002])  # a point of the rotation axis
    for m in range(1, nstep + 1):
        rot = Rotation.from_rotvec(big_omega * m * dt * e)
        xi = p + rot.apply(xi0 - p)
        xj = p + rot.apply(xj0 - p)
        ov, n, li, lj = _geometry(xi, xj)
        w = big_omega * e
        out = con.step(ov, n, li, lj, np.cross(w, xi - p), np.cross(w, xj - p), w, w, 1.0,
                       R_EFF, dt)
    return con, out0, h0, out, rot


@pytest.mark.parametrize("axis", ["normal", "perpendicular"])
def test_rigid_rotation_keeps_and_rotates_the_loads(axis):
    """A loaded contact (normal, tangential, rolling and twisting history) spun rigidly,
    about n or about an axis perpendicular to n through an off-centre point, keeps its load
    magnitudes and its loads turn with the pair.

    Exact in real arithmetic for both axes: about n the rotation taking n_old to n is the
    identity and the spin ½(ω_i + ω_j)·n dt is the step's rotation angle; about e ⊥ n the
    rotation taking n_old to n is the rigid one (about n_old × n ∥ e) and the spin is 0.
    The relative velocity of the contact points, Ω × (x_i - x_j) + (l_i + l_j) Ω × n, is
    0 since l_i + l_j = d. Projection and rescaling alone (LAMMPS GRANULAR) would leave
    f_t fixed in space under the spin about n. What remains is round-off: each step
    rotates, projects and rescales with ~10 roundings of relative size eps, on loads of
    O(1) relative size, so after N steps the loads are off by <~ 10 N eps relative
    (N = 300: 7e-13); the tolerance 20 N eps leaves a factor 2.
    """
    n0 = _unit(np.array([1.0, 0.4, -0.3]))
    e = n0 if axis == "normal" else _unit(np.cross(n0, [0.0, 1.0, 0.0]))
    nstep = 300  # 0.01 rad per step, 3 rad in all
    con, out0, h0, out, rot = _spin_rigidly(n0, e, 3.0, nstep)
    ft0, mr0, mtw0 = h0[H3_FT:H3_FT + 3], h0[H3_MR:H3_MR + 3], h0[H3_MTW]
    assert np.linalg.norm(ft0) > 1.0 and np.linalg.norm(mr0) > 1e-2 and abs(mtw0) > 1e-2
    tol = 20 * nstep * EPS
    h = con.h[0]
    for now, before in ((h[H3_FT:H3_FT + 3], ft0), (h[H3_MR:H3_MR + 3], mr0),
                        (out[0:3], out0[0:3]), (out[3:6], out0[3:6]), (out[6:9], out0[6:9])):
        scale = np.linalg.norm(before)
        assert abs(np.linalg.norm(now) - scale) <= tol * scale
        np.testing.assert_allclose(now, rot.apply(before), rtol=0, atol=tol * scale)
    assert abs(h[H3_MTW] - mtw0) <= tol * abs(mtw0)
    assert abs(out[9] - out0[9]) <= tol * out0[9]  # f_n
    assert np.all(out[10:] == 0.0)  # no dashpot, no slip


def test_rigid_rotation_about_any_axis_is_second_order():
    """About an axis at 45° to n the split of a step's rigid rotation θ into the rotation
    taking n_old to n and a twist about n by θ (e·n) is exact to O(θ³) only, so after a
    fixed total turn the loads' directions are off by O(θ²): halving the step divides the
    error by 4 (within 2.5 %, the next order's share at θ = 0.01). Their magnitudes, which
    the transport rescales, stay exact to round-off (10 eps per step, as above)."""
    n0 = _unit(np.array([1.0, 0.4, -0.3]))
    e = _unit(n0 + np.cross(n0, [0.0, 1.0, 0.0]))
    errors = []
    for nstep in (100, 200):
        con, _, h0, _, rot = _spin_rigidly(n0, e, 1.0, nstep)
        h = con.h[0]
        for a, b in ((H3_FT, H3_FT + 3), (H3_MR, H3_MR + 3)):
            scale = np.linalg.norm(h0[a:b])
            assert abs(np.linalg.norm(h[a:b]) - scale) <= 20 * nstep * EPS * scale
        errors.append(np.linalg.norm(h[H3_FT:H3_FT + 3] - rot.apply(h0[H3_FT:H3_FT + 3]))
                      / np.linalg.norm(h0[H3_FT:H3_FT + 3]))
    assert 1e-7 < errors[1] < 1e-5  # a real, small error
    assert abs(errors[0] / errors[1] - 4.0) <= 0.1


def _models(**kw):
    """A linear, a Hertz and a Luding contact (damped, slipping easily) with ``kw``."""
    kw = {**SLIPPING, **kw}
    return [Linear(kn=1e5, kt=4e4, damping_ratio=0.3, **kw),
            Hertz(young=1e8, poisson=0.3, damping_ratio=0.3, **kw),
            Luding(k1=1e5, k2=3e5, kc=2e4, kt=4e4, damping_ratio=0.2, **kw)]


MODELS = _models()
PLANAR = _models(twisting_stiffness=0.0, twisting_friction=0.0)  # 2D takes them too


def _random_path(rng, nstep):
    """A smooth random path of a pair in contact: centres, velocities and spins per step."""
    xi = rng.normal(size=3) * 1e-3
    n = _unit(rng.normal(size=3))
    steps = []
    for m in range(nstep):
        n = _unit(n + 0.05 * rng.normal(size=3))
        ov = 1e-4 * (2.0 + np.sin(0.1 * m)) * (1.0 + 0.1 * rng.normal())
        xi = xi + 1e-5 * rng.normal(size=3)
        xj = xi + (RI + RJ - ov) * n
        steps.append((xi, xj, rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.3,
                      rng.normal(size=3) * 20.0, rng.normal(size=3) * 20.0))
    return steps


@pytest.mark.parametrize("model", MODELS, ids=["linear", "hertz", "luding"])
def test_exchanging_labels_changes_nothing(model):
    """The same contact computed as (i, j) and as (j, i), along a random path that slips,
    rolls and twists: the force on j is minus the force on i, the torques swap, f_n and the
    dissipations are the same, the histories differ by ``HIST3_FLIP``.

    Exact, not to a tolerance: under the swap every operation of the law is the same
    operation on negated operands (n, v_i - v_j, f_t, M_r) or a sum in the other order
    (ω_i + ω_j, l_i ω_i + l_j ω_j), and IEEE round-to-nearest is symmetric under negation
    and commutative, so each rounding is the same up to the sign.
    """
    rng = np.random.default_rng(7)
    a, b = Contact(model), Contact(model)
    flip = np.array(HIST3_FLIP[: a.h.shape[1]])
    dt = 2e-5
    nslip = 0
    for xi, xj, vi, vj, wi, wj in _random_path(rng, 60):
        ov, n, li, lj = _geometry(xi, xj)
        oa = a.step(ov, n, li, lj, vi, vj, wi, wj, 0.5, R_EFF, dt)
        ob = b.step(ov, -n, lj, li, vj, vi, wj, wi, 0.5, R_EFF, dt)
        assert ob[0:3].tolist() == (-oa[0:3]).tolist()
        assert ob[3:6].tolist() == oa[6:9].tolist()
        assert ob[6:9].tolist() == oa[3:6].tolist()
        assert ob[9:].tolist() == oa[9:].tolist()
        assert b.h[0].tolist() == (flip * a.h[0]).tolist()
        nslip += oa[11] > 0.0 and oa[12] > 0.0 and oa[13] > 0.0
    assert nslip > 5  # the path did reach the three caps


def test_radial_return_energy():
    """Slip dissipation = work into the spring - change of its stored energy, step by step,
    for the tangential, rolling and twisting springs of a linear contact that slips, rolls
    and twists back and forth under a cap that varies with the overlap.

    The work is booked by the trapezoid, W = -½ (f_old + f)·v_t dt (rolling: M·θ_r,
    twisting: M_tw θ·n), the stored energy is ½|f|²/k (as ``pair_energy`` reports), and the
    identity W = ΔU + e_slip is exact algebra for the radial return with a constant k (see
    ``bondem.spheres.pair``). The normal is fixed and the spin ½(ω_i + ω_j)·n is 0, so the
    transported old load is the stored one. Each side is ~10 roundings of terms of size
    (|f_old| + |f|)²/k: a tolerance of 1e-13 of that scale (450 eps) is ample.
    """
    con = Contact(Linear(kn=1e5, kt=4e4, **SLIPPING))
    n = _unit(np.array([0.3, -1.0, 0.5]))
    t1 = _unit(np.cross(n, [1.0, 0.0, 0.0]))
    t2 = np.cross(n, t1)
    kt, kr, ktw = 4e4, 3.0, 2.0
    dt = 1e-4
    total = np.zeros(3)
    hist = con.h[0]
    for m in range(400):
        ov = 1e-4 * (2.0 + np.sin(0.05 * m))
        li, lj = RI - ov / 2, RJ - ov / 2
        s, co = np.sin(0.03 * m), np.cos(0.021 * m)
        vi, vj = 0.3 * s * t1 + 0.2 * co * t2 + 0.01 * n, -0.1 * co * t1
        a = 8.0 * co  # ω_i·n = a, ω_j·n = -a: no spin about n, a twist of 2a dt
        wi, wj = 30.0 * s * t2 + a * n, -20.0 * co * t1 - a * n
        ft_old, mr_old, mtw_old = hist[0:3].copy(), hist[8:11].copy(), hist[11]
        u = vi - vj + np.cross(li * wi + lj * wj, n)
        vt = u - (u @ n) * n
        th = (wi - wj) * dt
        th_r = th - (th @ n) * n
        out = con.step(ov, n, li, lj, vi, vj, wi, wj, 1.0, R_EFF, dt)
        ft, mr, mtw = hist[0:3], hist[8:11], hist[11]
        for e, w, du, scale in (
                (out[11], -0.5 * (ft_old + ft) @ vt * dt, (ft @ ft - ft_old @ ft_old) / (2 * kt),
                 (np.linalg.norm(ft_old) + np.linalg.norm(ft)) ** 2 / kt),
                (out[12], -0.5 * (mr_old + mr) @ th_r, (mr @ mr - mr_old @ mr_old) / (2 * kr),
                 (np.linalg.norm(mr_old) + np.linalg.norm(mr)) ** 2 / kr),
                (out[13], -0.5 * (mtw_old + mtw) * (th @ n), (mtw**2 - mtw_old**2) / (2 * ktw),
                 (abs(mtw_old) + abs(mtw)) ** 2 / ktw)):
            assert e >= 0.0
            assert abs(e - (w - du)) <= 1e-13 * scale
        total += out[11:14]
    assert np.all(total > 0.0)  # all three slipped
    en = con.energy(ov, R_EFF)  # the stored energies of the last state
    # the same formulas, rounded in another order: a few ulps
    np.testing.assert_allclose(en[1:], [ft @ ft / (2 * kt), mr @ mr / (2 * kr),
                                        mtw**2 / (2 * ktw)], rtol=1e-14)
    np.testing.assert_allclose(en[0], 0.5 * 1e5 * ov**2, rtol=1e-14)


def test_two_body_momentum_and_angular_momentum():
    """An oblique, spinning collision of two unequal spheres integrated by velocity Verlet
    (kick-drift-kick, forces at the drifted positions with the half-step velocities) keeps
    the total momentum and the angular momentum about the origin, Σ m x × v + I ω, to
    round-off.

    Exact in real arithmetic: the drift leaves x × v unchanged (v × v = 0), a kick changes
    Σ m x × v + I ω by (Σ x × F + τ) dt/2 = 0 because F_j = -F_i and
    τ_i + τ_j = (l_i + l_j) n × f_t = d n × f_t = (x_j - x_i) × f_t. Round-off: each step
    adds ~10 roundings of terms of size |x| |F| dt to L (and of |F| dt to P); over the
    N steps that is <~ 10 N eps of the largest term's sum; the tolerance is 100 N eps of
    the scale Σ m |x| |v| + I |ω| (and Σ m |v|).
    """
    model = Hertz(young=1e8, poisson=0.3, damping_ratio=0.3, **SLIPPING)
    con = Contact(model)
    rho = 2500.0
    r = np.array([RI, RJ])
    m = 4.0 / 3.0 * np.pi * r**3 * rho
    inertia = 0.4 * m * r**2
    x = np.array([[0.0, 0.0, 0.0], [RI + RJ + 1e-5, 0.004, -0.003]])
    v = np.array([[0.5, 0.1, -0.2], [-0.3, -0.2, 0.1]])
    w = np.array([[10.0, -40.0, 25.0], [-30.0, 5.0, 60.0]])
    f = np.zeros((2, 3))
    tq = np.zeros((2, 3))
    m_eff = m[0] * m[1] / (m[0] + m[1])

    def moments():
        return (m[:, None] * v).sum(0), (np.cross(x, m[:, None] * v)
                                         + inertia[:, None] * w).sum(0)

    p0, l0 = moments()
    pscale = (m * np.linalg.norm(v, axis=1)).sum()
    lscale = (m * np.linalg.norm(x, axis=1) * np.linalg.norm(v, axis=1)
              + inertia * np.linalg.norm(w, axis=1)).sum()
    dt = 2e-6  # ~500 steps in contact (Hertz duration 2.94 δmax/v ~ 1e-3 s)
    touched = 0
    nstep = 1500
    for _ in range(nstep):
        v += 0.5 * dt * f / m[:, None]
        w += 0.5 * dt * tq / inertia[:, None]
        x += dt * v
        ov, n, li, lj = _geometry(x[0], x[1])
        f[:] = 0.0
        tq[:] = 0.0
        if ov > 0.0:
            touched += 1
            out = con.step(ov, n, li, lj, v[0], v[1], w[0], w[1], m_eff, R_EFF, dt)
            f[0], f[1] = out[0:3], -out[0:3]
            tq[0], tq[1] = out[3:6], out[6:9]
        v += 0.5 * dt * f / m[:, None]
        w += 0.5 * dt * tq / inertia[:, None]
    assert touched > 50 and _geometry(x[0], x[1])[0] < 0.0  # it touched and separated
    p1, l1 = moments()
    assert np.all(np.abs(p1 - p0) <= 100 * nstep * EPS * pscale)
    assert np.all(np.abs(l1 - l0) <= 100 * nstep * EPS * lscale)
    assert np.linalg.norm(l1 - l0) < 1e-6 * lscale  # (a loose sanity bound on the scale)


@pytest.mark.parametrize("model", PLANAR, ids=["linear", "hertz", "luding"])
def test_in_a_plane_it_is_the_2d_law(model):
    """A contact whose normals, velocities and spins stay in the plane z = 0 (spins along
    z) follows the 2D law (``contact.pair.contact_force``): the same f_n, f_t (the vector
    f_t t, t = n2 turned by +90° with n2 = -n the 2D normal from j to i), rolling moment and
    dissipations, step by step along a random in-plane path that slips. The 3D transport
    turns f_t with the normal exactly as the 2D frame does (about z, no spin about n), so
    the two differ by round-off only: a few roundings per step on loads carried over 60
    steps, relative 1e-12 of the largest load is a wide bound (60 · 10 eps = 1.3e-13).
    """
    rng = np.random.default_rng(3)
    con = Contact(model)
    c2 = _a(model.table([bondem.Material()])[0, 0])
    dt = 2e-5
    ft2 = mr2 = dm2 = fd2 = 0.0
    th = 0.3
    fmax = mmax = 0.0
    for mstep in range(60):
        th += 0.05 * rng.normal()
        n = np.array([np.cos(th), np.sin(th), 0.0])
        ov = 1e-4 * (2.0 + np.sin(0.1 * mstep))
        li, lj = RI - ov / 2, RJ - ov / 2
        vi = np.append(rng.normal(size=2) * 0.3, 0.0)
        vj = np.append(rng.normal(size=2) * 0.3, 0.0)
        wi = np.array([0.0, 0.0, rng.normal() * 20.0])
        wj = np.array([0.0, 0.0, rng.normal() * 20.0])
        out = con.step(ov, n, li, lj, vi, vj, wi, wj, 0.5, R_EFF, dt)
        n2 = -n
        t = np.array([-n2[1], n2[0], 0.0])
        dv = vi - vj
        fn2, ft2, mr2, dm2, fd2, ed, es, er, eh = contact_force(
            model.law, c2, ov, dv @ n2, dv @ t - li * wi[2] - lj * wj[2], wi[2] - wj[2], 0.5,
            R_EFF, ft2, mr2, dm2, fd2, dt)
        fmax = max(fmax, abs(fn2), abs(ft2))
        mmax = max(mmax, abs(mr2), abs(ft2) * RJ)
        tol_f, tol_m = 1e-12 * fmax, 1e-12 * mmax
        np.testing.assert_allclose(out[0:3], fn2 * n2 + ft2 * t, rtol=0, atol=tol_f)
        np.testing.assert_allclose(out[5], mr2 - li * ft2, rtol=0, atol=tol_m)
        np.testing.assert_allclose(out[8], -mr2 - lj * ft2, rtol=0, atol=tol_m)
        assert abs(out[9] - fn2) <= tol_f
        np.testing.assert_allclose(out[10:15], [ed, es, er, 0.0, eh], rtol=1e-9,
                                   atol=1e-12 * fmax * 1e-4)
    assert abs(ft2) > 0.0 and model.table([bondem.Material()])[0, 0, C_KN] > 0.0


@pytest.mark.parametrize("top", ["rough", "smooth"])
def test_two_materials_slide_at_the_smaller_friction(top):
    """A sphere pressed (F_n) onto a fixed one and pushed sideways (F_t = 0.5 F_n), held from
    rolling, each sphere of its own material (μ 0.2 and 0.8, either on top): the pair's
    friction is the smaller μ (``ContactModel.table``: min), so it slides with
    |f_t| = 0.2 N; the materials' rows as the engine reads them (coefficient table rows
    (mat_i, mat_j), either order). A smooth sphere pushed on a rough wall slides the same
    way (the wall's row). Tolerance 3 %: the normal dashpot's share while the top sphere
    slides over the curved surface (its normal tilts by ~0.05 rad over the run)."""
    from bondem import Material
    from bondem.spheres import PlaneWall, Simulation

    fn, r = 1e-2, 1e-3
    smooth, rough = Material(density=2500.0, friction=0.2), Material(density=2500.0,
                                                                     friction=0.8)
    sim = Simulation(Linear(kn=1e4, damping_ratio=0.7), dt=2e-6)
    low, high = (smooth, rough) if top == "rough" else (rough, smooth)
    sim.add_particles([[0.0, 0.0, 4 * r]], r, material=low)  # 3 r above the wall
    sim.add_particles([[0.0, 0.0, 6 * r]], r, material=high)
    sim.add_particles([[10 * r, 0.0, r]], r, material=smooth)  # on the wall
    sim.add_wall(PlaneWall((0, 0, 0), (0, 0, 1), material=rough))
    sim.fix([0])
    sim.prescribe([1, 2], omega=(0.0, 0.0, 0.0))
    sim.particles.ext_force[1] = (0.5 * fn, 0.0, -fn)
    sim.particles.ext_force[2] = (0.5 * fn, 0.0, -fn)
    sim.run(400)  # 0.8 ms, 4 normal periods: the normal dashpot has settled (ζ 0.7); the
    # top sphere has slid ~0.1 r (at (F_t - μ F_n)/m ≈ 290 m/s²)
    c = sim.contacts()
    assert len(c["i"]) == 1
    ft = np.linalg.norm(c["ft"][0])
    assert abs(ft / (1e4 * c["overlap"][0]) - 0.2) < 0.03 * 0.2
    assert sim.particles.v[1, 0] > 0.0  # sliding, not stuck (0.8 would hold 0.5 F_n)
    w = sim.walls[0].force
    assert abs(abs(w[0]) / abs(w[2]) - 0.2) < 0.03 * 0.2 and sim.particles.v[2, 0] > 0.0
