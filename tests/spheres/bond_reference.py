"""An independent numpy/scipy reference of the 3D bond of issue 33, and the test helpers of
``test_bond_geometry.py`` (random bonded pairs, fourth-order finite differences).

Written from the issue's definitions only (not from ``bondem.spheres.bonds``): the rotation
matrices and the rotation log come from ``scipy.spatial.transform.Rotation`` (scalar LAST,
converted here), the quaternion products of the perturbations are written out by hand
(scalar FIRST, bondem's order, q_a ⊗ q_b = b then a).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

L = 1e-3  # the length scale of the draws: particle radii ~ 1 mm [m]
KN = 2.0e5  # normal stiffness [N/m]
# all four stiffnesses different, kb != ktw (the case that needs the log's Jacobian) [N/m, N m]
K = (KN, 0.7 * KN, 0.9 * KN * L**2, 0.35 * KN * L**2)
C = (3.0, 1.3, 2.0 * L**2, 0.6 * L**2)  # dashpots (cn, ct, cb, ctw) [N s/m, N m s]


def _rot(q) -> Rotation:
    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(q[[1, 2, 3, 0]])


def matrix(q) -> np.ndarray:
    """Q(q), the active rotation matrix of a scalar-first quaternion q."""
    return _rot(q).as_matrix()


def qmul(a, b) -> np.ndarray:
    """The Hamilton product a ⊗ b, scalar first (rotation b, then a)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def qexp(v) -> np.ndarray:
    """exp(v): the unit quaternion of the rotation vector v [rad], scalar first."""
    v = np.asarray(v, dtype=float)
    t = np.linalg.norm(v)
    # sin(t/2)/t = sinc(t/(2 pi))/2: no 0/0 at t = 0
    return np.concatenate([[np.cos(0.5 * t)], 0.5 * np.sinc(t / (2 * np.pi)) * v])


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def bond_reference(x1, x2, q1, q2, a1, a2) -> dict:
    """The state stored at bonding (issue 33, "Reference"): d0, the levers, b1, b2, q1⁰, q2⁰."""
    dx = np.asarray(x2, float) - np.asarray(x1, float)
    d0 = np.linalg.norm(dx)
    u0 = dx / d0
    g = d0 - a1 - a2
    return dict(d0=d0, l1=a1 + 0.5 * g, l2=a2 + 0.5 * g, b1=matrix(q1).T @ u0,
                b2=-(matrix(q2).T @ u0), q10=np.array(q1, float), q20=np.array(q2, float))


def bond_measures(x1, x2, q1, q2, ref) -> dict:
    """dn, dt, phi, phi_t, phi_b (and u, d, s, r1, r2) from the issue's definitions."""
    x1 = np.asarray(x1, float)
    x2 = np.asarray(x2, float)
    dx = x2 - x1
    d = np.linalg.norm(dx)
    u = dx / d
    r1 = ref["l1"] * (matrix(q1) @ ref["b1"])
    r2 = ref["l2"] * (matrix(q2) @ ref["b2"])
    w = (x2 + r2) - (x1 + r1)
    s = u @ w
    dt = w - s * u
    # R = ΔQ1 ΔQ2ᵀ, ΔQi = Q(qi) Q(qi⁰)ᵀ, composed as rotations (scipy picks |angle| <= pi)
    dq1 = _rot(q1) * _rot(ref["q10"]).inv()
    dq2 = _rot(q2) * _rot(ref["q20"]).inv()
    phi = (dq1 * dq2.inv()).as_rotvec()
    phi_t = phi @ u
    return dict(dn=d - ref["d0"], dt=dt, phi=phi, phi_t=phi_t, phi_b=phi - phi_t * u, u=u, d=d,
                s=s, r1=r1, r2=r2)


def bond_energy(m: dict, k=K) -> float:
    """U = ½ kn dn² + ½ kt |dt|² + ½ kb |phi_b|² + ½ ktw phi_t² [J]."""
    kn, kt, kb, ktw = k
    return 0.5 * (kn * m["dn"] ** 2 + kt * m["dt"] @ m["dt"] + kb * m["phi_b"] @ m["phi_b"]
                  + ktw * m["phi_t"] ** 2)


def rigid(R: Rotation, c, x, q):
    """The image of a particle (centre x, orientation q) under the rigid motion y -> R y + c."""
    qr = R.as_quat()[[3, 0, 1, 2]]
    return R.apply(x) + np.asarray(c, float), qmul(qr, q)


# -- random bonded pairs ----------------------------------------------------------------------

def bonded_pair(rng, gap: float, x0=None) -> dict:
    """A pair bonded at a random angle, unequal radii (a2 = 1.6 a1), a gap g = ``gap`` L
    (negative: an overlap), both particles rotated before bonding (random q⁰)."""
    a1, a2 = 1.0 * L, 1.6 * L
    u0 = unit(rng.normal(size=3))
    x1 = (np.asarray(x0, float) if x0 is not None else rng.uniform(-3, 3, 3) * L)
    x2 = x1 + (a1 + a2 + gap * L) * u0
    q1 = Rotation.random(random_state=rng).as_quat()[[3, 0, 1, 2]]
    q2 = Rotation.random(random_state=rng).as_quat()[[3, 0, 1, 2]]
    return dict(x1=x1, x2=x2, q1=q1, q2=q2, a1=a1, a2=a2)


def deform(rng, p: dict, stretch: float, rot: float, phi=None) -> dict:
    """Move a bonded pair: random centre displacements of size ``stretch`` L and a relative
    rotation phi (random direction, |phi| = ``rot`` [rad], unless given) on top of a common
    random rotation of both particles (|w| = 0.6 rad): ΔQ1 ΔQ2ᵀ = exp(phi) exactly."""
    if phi is None:
        phi = rot * unit(rng.normal(size=3))
    w2 = 0.6 * unit(rng.normal(size=3))
    e2 = qexp(w2)
    return dict(x1=p["x1"] + stretch * L * rng.normal(size=3),
                x2=p["x2"] + stretch * L * rng.normal(size=3),
                q1=qmul(qexp(phi), qmul(e2, p["q1"])), q2=qmul(e2, p["q2"]))


# -- fourth-order central differences ---------------------------------------------------------

FD4 = ((-2.0, 1.0), (-1.0, -8.0), (1.0, 8.0), (2.0, -1.0))  # f' ~ Σ w f(x + j h) / (12 h)


def fd4(f, h: float) -> float:
    """f'(0) by the five-point stencil; error (h⁴/30) f⁽⁵⁾ + round-off ~ 1.5 eps |f| / h."""
    return sum(w * f(j * h) for j, w in FD4) / (12.0 * h)


def gradient(energy, cfg: dict, hx: float, hr: float):
    """-∂U/∂x1, -∂U/∂x2 (positions moved directly) and -∂U/∂θ1, -∂U/∂θ2 (q_i <- exp(h e_k) ⊗ q_i,
    the world-frame virtual rotation δQ = [δθ]× Q) by fourth-order differences."""
    out = []
    for key, h in (("x1", hx), ("x2", hx), ("q1", hr), ("q2", hr)):
        g = np.zeros(3)
        for kk in range(3):
            e = np.eye(3)[kk]

            def f(t, key=key, e=e):
                c = dict(cfg)
                if key[0] == "x":
                    c[key] = cfg[key] + t * e
                else:
                    c[key] = qmul(qexp(t * e), cfg[key])
                return energy(c)

            g[kk] = -fd4(f, h)
        out.append(g)
    return out


# -- motions ----------------------------------------------------------------------------------

def along(c, v, t):
    """The state at time t [s] of the exact motion x_i + v_i t, q_i <- exp(ω_i t) ⊗ q_i."""
    return dict(x1=c["x1"] + v[0] * t, x2=c["x2"] + v[1] * t, q1=qmul(qexp(v[2] * t), c["q1"]),
                q2=qmul(qexp(v[3] * t), c["q2"]))


def dissipation(rn, rt, rp, u, c=C):
    """D = ½c_n ρ_n² + ½c_t|ρ_t|² + ½c_b|P ρ_φ|² + ½c_tw (u·ρ_φ)² [W] (issue 33)."""
    pt = rp @ u
    pb = rp - pt * u
    return 0.5 * (c[0] * rn**2 + c[1] * rt @ rt + c[2] * pb @ pb + c[3] * pt**2)


def loop_state(c, a, b):
    """The state at (α, β) of the two-parameter family: q1 = Ry(β) Rx(α) q1, q2 = Rz(β/2)
    Rx(3α/10) q2, x1, x2 moved by ~0.05 L α, β; and its derivatives (x1', x2', ω1, ω2) per
    unit (α', β') as functions (da, db) -> vectors."""
    ex, ey, ez = np.eye(3)
    q1 = qmul(qexp(b * ey), qmul(qexp(a * ex), c["q1"]))
    q2 = qmul(qexp(0.5 * b * ez), qmul(qexp(0.3 * a * ex), c["q2"]))
    x1 = c["x1"] + L * np.array([0.02 * b, -0.03 * a, 0.01 * a])
    x2 = c["x2"] + L * np.array([0.03 * a, 0.02 * b, 0.05 * a * b])

    def rates(da, db):
        w1 = db * ey + da * matrix(qexp(b * ey)) @ ex
        w2 = 0.5 * db * ez + 0.3 * da * matrix(qexp(0.5 * b * ez)) @ ex
        v1 = L * np.array([0.02 * db, -0.03 * da, 0.01 * da])
        v2 = L * np.array([0.03 * da, 0.02 * db, 0.05 * (da * b + a * db)])
        return v1, v2, w1, w2

    return dict(x1=x1, x2=x2, q1=q1, q2=q2), rates
