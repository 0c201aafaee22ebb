"""The 3D bond through the Simulation (issue 33): pure modes against closed forms, failure at
the criterion's load factor, objectivity of the loads and dashpots under rigid motions,
exchange of labels, damage and plasticity books, and the peers' bond bugs as regressions.
The kinematics and conjugate loads alone are tested in ``test_bond_geometry.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import bondem
from bondem.bonds import (
    Beam,
    BondModel,
    Damage,
    Elliptic,
    LinearElastic,
    LinearSum,
    Paraboloid,
    Plasticity,
    TensionOnly,
    Thresholds,
    Unbreakable,
)
from bondem.spheres import Simulation

R = 1e-3  # radius [m]
RHO = 2500.0  # density [kg/m³]
KN, KT, KB, KTW = 1e5, 4e4, 0.03, 0.05  # [N/m], [N/m], [N m/rad], [N m/rad]: k_b != k_tw
DT = 1e-7  # [s]: the pair's period 2π sqrt(m*/k_n) ≈ 4.6e-5 s, 460 steps


def quat(rotvec) -> np.ndarray:
    """bondem's (w, x, y, z) of a rotation vector [rad]."""
    return Rotation.from_rotvec(rotvec).as_quat()[[3, 0, 1, 2]]


def compose(*rotvecs) -> np.ndarray:
    """(w, x, y, z) of the rotations applied in the order given (the first acts first)."""
    r = Rotation.identity()
    for rv in rotvecs:
        r = Rotation.from_rotvec(rv) * r
    return r.as_quat()[[3, 0, 1, 2]]


def law(zeta=0.0):
    return LinearElastic(KN, KT, KB, damping_ratio=zeta, ktw=KTW)


def pair(criterion=None, zeta=0.0, r2=R, x2=(2 * R, 0.0, 0.0), q1=None, q2=None, swap=False,
         **model):
    """Two spheres bonded at their current configuration (the reference), both held (no
    motion: each ``run(1)`` evaluates the bond at the state set), no gravity."""
    sim = Simulation(bondem.contact.Linear(kn=1e4, friction=0.5), dt=DT)
    q = [quat([0, 0, 0]) if q1 is None else q1, quat([0, 0, 0]) if q2 is None else q2]
    sim.add_particles([[0.0, 0.0, 0.0], list(x2)], [R, r2], density=RHO, q=q)
    sim.bond([[1, 0]] if swap else [[0, 1]],
             BondModel(law(zeta), criterion if criterion is not None else Unbreakable(),
                       **model))
    sim.prescribe([0, 1], velocity=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0))
    return sim


def put(sim, x2=None, q1=None, q2=None, v=None, omega=None):
    """Set the state of the pair and evaluate the forces (a probe)."""
    p = sim.particles
    if x2 is not None:
        p.x[1] = x2
    if q1 is not None:
        p.q[0] = q1
    if q2 is not None:
        p.q[1] = q2
    if v is not None:
        p.v[:] = v
    if omega is not None:
        p.omega[:] = omega
    sim.compute_forces()
    return p.force.copy(), p.torque.copy()


# ---------------------------------------------------------------------- pure modes
def test_stretch_twist_and_bending_give_the_stiffnesses_exactly():
    """Pure modes are exact at any amplitude (not only small): a stretch δ gives N = k_n δ
    and ±N e_x on the centres; a twist β of particle 2 about the axis gives φ = -β e_x,
    M_t = -k_tw β and the couple ∓k_tw β e_x (φ ∥ g: the Jacobians act as the identity); a
    symmetric bend (q1 = R_y(α/2), q2 = R_y(-α/2), equal radii: I1 and I2 stay on a line
    parallel to u, δt = 0) gives φ = α e_y and the couple ∓k_b α e_y. Round-off: 1e-12."""
    sim = pair()
    d = 3e-6
    f, t = put(sim, x2=(2 * R + d, 0.0, 0.0))
    assert sim.bonds.fn[0] == pytest.approx(KN * d, rel=1e-9)  # (d - d0 rounds at 1e-13 R)
    np.testing.assert_allclose(f[0], [KN * d, 0, 0], rtol=1e-9, atol=1e-12 * KN * d)
    np.testing.assert_allclose(f[1], -f[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(t, 0.0, atol=1e-12 * KN * d * R)
    for beta in (1e-3, 0.4, 1.2):
        f, t = put(sim, x2=(2 * R, 0.0, 0.0), q2=quat([beta, 0, 0]))
        scale = KTW * beta
        assert sim.bonds.mt[0] == pytest.approx(-KTW * beta, rel=1e-12)
        np.testing.assert_allclose(t[1], [-scale, 0, 0], rtol=1e-12, atol=1e-12 * scale)
        np.testing.assert_allclose(t[0], [scale, 0, 0], rtol=1e-12, atol=1e-12 * scale)
        np.testing.assert_allclose(f, 0.0, atol=1e-12 * scale / R)
    for alpha, axis in ((2e-3, 1), (0.6, 1), (0.6, 2)):
        e = np.eye(3)[axis]
        f, t = put(sim, x2=(2 * R, 0.0, 0.0), q1=quat(0.5 * alpha * e),
                   q2=quat(-0.5 * alpha * e))
        scale = KB * alpha
        np.testing.assert_allclose(sim.bonds.mb[0], scale * e, rtol=1e-12,
                                   atol=1e-12 * scale)
        np.testing.assert_allclose(t[0], -scale * e, rtol=1e-12, atol=1e-12 * scale)
        np.testing.assert_allclose(t[1], scale * e, rtol=1e-12, atol=1e-12 * scale)
        np.testing.assert_allclose(f, 0.0, atol=1e-11 * scale / R)
        assert sim.bonds.fn[0] == pytest.approx(0.0, abs=1e-12 * KN * R)


@pytest.mark.parametrize("axis", [1, 2])
def test_shear_in_two_directions(axis):
    """Particle 2 moved by δ across the axis, orientations fixed: I2 - I1 = δ e (the arms
    stay along ±e_x), d = sqrt(4R² + δ²), u = (2R e_x + δ e)/d, s = δ²/d and
    δt = δ e - s u, exactly; T = k_t δt, N = k_n (d - 2R)."""
    sim = pair()
    delta = 2e-5
    e = np.eye(3)[axis]
    x2 = np.array([2 * R, 0, 0]) + delta * e
    put(sim, x2=x2)
    d = math.hypot(2 * R, delta)
    u = x2 / d
    dt = delta * e - delta**2 / d * u
    np.testing.assert_allclose(sim.bonds.ft[0], KT * dt, rtol=1e-9, atol=1e-9 * KT * delta)
    assert sim.bonds.fn[0] == pytest.approx(KN * (d - 2 * R), rel=1e-6)
    np.testing.assert_allclose(sim.bonds.mb[0], 0.0, atol=1e-15)


# ---------------------------------------------------------------------- criteria
def kappa(name, N, T, Mb, Mt, s):
    """The criteria of issue 33, written here from their formulas (s: strengths)."""
    if name == "tension":
        return N / s["fn"] - 1
    if name == "thresholds":
        tn = N / s["fn"] if N >= 0 else -N / s["fc"]
        return max(tn, T / s["ft"], Mb / s["mb"], abs(Mt) / s["mt"]) - 1
    if name == "elliptic":
        c = s["fn"] if N >= 0 else s["fc"]
        return (N / c) ** 2 + (T / s["ft"]) ** 2 + (Mb / s["mb"]) ** 2 + (Mt / s["mt"]) ** 2 - 1
    if name == "paraboloid":
        return (T / s["ft"]) ** 2 + (Mb / s["mb"]) ** 2 + (Mt / s["mt"]) ** 2 + N / s["fn"] - 1
    if name == "linear_sum":
        return max(N, 0) / s["fn"] + T / s["ft"] + Mb / s["mb"] + abs(Mt) / s["mt"] - 1
    # beam (PFC parallel bond): σ = N/A + β|M_b| r/I, τ = |T|/A + β|M_t| r/J vs c - σ_n tan φ
    rb = s["lam"] * R
    area, inertia = math.pi * rb**2, math.pi * rb**4 / 4
    sigma = N / area + s["beta"] * Mb * rb / inertia
    tau = T / area + s["beta"] * abs(Mt) * rb / (2 * inertia)
    return max(sigma / s["sigma_c"], tau / (s["c"] - N / area * math.tan(s["phi"]))) - 1


S = {"fn": 2.0, "fc": 5.0, "ft": 1.5, "mb": 2e-3, "mt": 3e-3, "lam": 0.5, "beta": 1.0,
     "sigma_c": 4e6, "c": 3e6, "phi": math.radians(30)}
CRITERIA = {
    "tension": TensionOnly(S["fn"]),
    "thresholds": Thresholds(fn_c=S["fn"], fc_c=S["fc"], ft_c=S["ft"], m_c=S["mb"],
                             mt_c=S["mt"]),
    "elliptic": Elliptic(fn_c=S["fn"], fc_c=S["fc"], ft_c=S["ft"], m_c=S["mb"], mt_c=S["mt"]),
    "paraboloid": Paraboloid(S["fn"], S["ft"], S["mb"], mt_c=S["mt"]),
    "linear_sum": LinearSum(S["fn"], S["ft"], S["mb"], S["mt"]),
    "beam": Beam(S["sigma_c"], S["c"], 30.0, moment_factor=S["beta"], radius_ratio=S["lam"]),
}


def path(lam):
    """A proportional path in all four modes: stretch, shear (y), bending and twist."""
    return (np.array([2 * R + lam * 1e-5, lam * 2e-5, 0.0]),
            compose([lam * 0.02, 0, 0], [0, 0, lam * 0.03]))


@pytest.mark.parametrize("name", list(CRITERIA))
def test_a_proportional_path_breaks_where_the_criterion_says(name):
    """Along a proportional path the bond breaks in the step where κ (written here from the
    criterion's formula, on the loads the bond reports) crosses 0: intact at λ*(1 - 1e-4),
    broken at λ*(1 + 1e-4) (the loads are smooth in λ; 1e-4 is far above the bisection's
    1e-12 and far below the loads' curvature over the path)."""
    sim = pair(CRITERIA[name])

    def k_of(lam):
        x2, q2 = path(lam)
        put(sim, x2=x2, q2=q2)
        b = sim.bonds
        return kappa(name, b.fn[0], np.linalg.norm(b.ft[0]), np.linalg.norm(b.mb[0]),
                     b.mt[0], S)

    lo, hi = 0.0, 1.0
    while k_of(hi) < 0:
        hi *= 2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if k_of(mid) < 0 else (lo, mid)
    for factor, broken in ((1 - 1e-4, False), (1 + 1e-4, True)):
        x2, q2 = path(hi * factor)
        put(sim, x2=x2, q2=q2)
        sim.run(1)
        assert (not sim.bonds.intact[0]) == broken, (name, factor)
    br = sim.breaks
    assert len(br["bond"]) == 1 and br["mode"][0] != "none"
    terms = np.array([br["kappa_n"][0], br["kappa_t"][0], br["kappa_b"][0], br["kappa_tw"][0]])
    assert np.all(np.isfinite(terms))


def test_failure_modes_are_named_by_the_dominant_term():
    """Pure twist past M_t^c breaks in "twist", pure bending in "bending", pure stretch in
    "tension", pure shear in "shear" (thresholds: the one term that reaches 1)."""
    crit = Thresholds(fn_c=1.0, fc_c=5.0, ft_c=0.1, m_c=1e-3, mt_c=1e-3)
    cases = {"twist": dict(q2=quat([0.05, 0, 0])),  # k_tw 0.05 rad = 2.5e-3 N m > 1e-3
             "bending": dict(q1=quat([0, 0.025, 0]), q2=quat([0, -0.025, 0])),
             "tension": dict(x2=(2 * R + 2e-5, 0, 0)),  # 2 N > 1 N
             "shear": dict(x2=(2 * R, 1e-5, 0))}  # k_t 1e-5 = 0.4 N > 0.1 N
    for mode, state in cases.items():
        sim = pair(crit)
        put(sim, **state)
        sim.run(1)
        assert not sim.bonds.intact[0]
        assert sim.breaks["mode"][0] == mode, mode


# ---------------------------------------------------------------------- objectivity
def preloaded():
    """A bond between unequal spheres made across a gap, at an angle, with both particles
    rotated before bonding, then loaded in all four modes (state C0)."""
    q1, q2 = quat([0.3, -0.2, 0.5]), quat([-0.4, 0.1, 0.2])
    x2 = np.array([1.9 * R, 0.3 * R, -0.2 * R])  # |x2| ≈ 1.93 R, gap 0.13 R (r2 = 0.8 R)
    sim = pair(zeta=0.5, r2=0.8 * R, x2=x2, q1=q1, q2=q2)
    x2_0 = x2 + np.array([4e-6, -3e-6, 5e-6])
    q2_0 = compose(Rotation.from_quat(q2[[1, 2, 3, 0]]).as_rotvec(), [0.05, -0.03, 0.04])
    return sim, x2_0, q2_0


def test_rigid_motions_of_a_preloaded_bond_keep_its_loads_and_damp_nothing():
    """C0 moved rigidly (rotation Rg about three axes composed, then a translation) with the
    rigid velocity field v_i = V + Ω × x_i, ω_i = Ω of a spin: the loads' magnitudes are those
    of C0 at rest and the particle loads are Rg times C0's, dashpots (ζ = 0.5) included:
    their objective rates vanish. Tolerance 1e-9 of the loads: the rotation of the state's
    coordinates rounds at 1e-16 of R, amplified by k/load ≈ 1e5."""
    sim, x2_0, q2_0 = preloaded()
    q1_0 = sim.particles.q[0].copy()
    f0, t0 = put(sim, x2=x2_0, q2=q2_0, v=0.0, omega=0.0)
    b = sim.bonds
    ref = (b.fn[0], np.linalg.norm(b.ft[0]), np.linalg.norm(b.mb[0]), b.mt[0])
    rg = Rotation.from_rotvec([0.7, 0, 0]) * Rotation.from_rotvec([0, -1.1, 0]) \
        * Rotation.from_rotvec([0, 0, 2.3])
    shift = np.array([0.4, -0.2, 0.9]) * R
    omega = np.array([30.0, -70.0, 50.0])  # [rad/s]
    vel = np.array([0.1, 0.2, -0.3])  # [m/s]
    x = np.array([np.zeros(3), x2_0])
    xr = rg.apply(x) + shift
    qs = [(rg * Rotation.from_quat(q[[1, 2, 3, 0]])).as_quat()[[3, 0, 1, 2]]
          for q in (q1_0, q2_0)]
    sim.particles.x[:] = xr
    f, t = put(sim, q1=qs[0], q2=qs[1], v=vel + np.cross(omega, xr), omega=omega)
    got = (b.fn[0], np.linalg.norm(b.ft[0]), np.linalg.norm(b.mb[0]), b.mt[0])
    np.testing.assert_allclose(got, ref, rtol=1e-9)
    np.testing.assert_allclose(f, rg.apply(f0), rtol=0, atol=1e-9 * np.abs(f0).max())
    np.testing.assert_allclose(t, rg.apply(t0), rtol=0, atol=1e-9 * np.abs(t0).max())


def test_exchanging_the_labels_changes_nothing():
    """The same configuration bonded as (0, 1) or (1, 0) (LAMMPS #4945: results depended on
    the order of the pair): the particle loads agree to round-off (1e-12 of the largest)."""
    out = []
    for swap in (False, True):
        sim, x2_0, q2_0 = preloaded()
        sim2 = pair(zeta=0.5, r2=0.8 * R, x2=sim.particles.x[1], q1=sim.particles.q[0],
                    q2=sim.particles.q[1], swap=swap)
        out.append(np.concatenate(put(sim2, x2=x2_0, q2=q2_0, v=[[0.01, 0, 0], [0, 0.02, 0]],
                                      omega=[[5.0, 0, 0], [0, -3.0, 8.0]])))
    scale = np.abs(out[0]).max()
    np.testing.assert_allclose(out[1], out[0], rtol=0, atol=1e-12 * scale)


# ---------------------------------------------------------------------- dynamics
def tetrahedron(zeta=0.0, dt=DT):
    """Four touching spheres bonded along the six edges, spinning about a non-principal
    axis and drifting, no gravity, no walls."""
    a = 2 * R
    x = np.array([[0, 0, 0], [a, 0, 0], [a / 2, a * math.sqrt(3) / 2, 0],
                  [a / 2, a * math.sqrt(3) / 6, a * math.sqrt(2 / 3)]])
    sim = Simulation(bondem.contact.Linear(kn=1e4, friction=0.5), dt=dt)
    omega = np.array([40.0, -90.0, 65.0])  # [rad/s]
    rng = np.random.default_rng(3)
    v = np.array([0.05, -0.02, 0.03]) + np.cross(omega, x - x.mean(0)) \
        + rng.normal(0, 0.01, (4, 3))
    sim.add_particles(x, R, density=RHO, v=v, omega=omega + rng.normal(0, 20.0, (4, 3)))
    sim.bond_touching(BondModel(law(zeta), Unbreakable()))
    return sim


def momenta(sim):
    p = sim.particles
    lin = (p.mass[:, None] * p.v).sum(0)
    ang = (p.mass[:, None] * np.cross(p.x, p.v) + p.inertia[:, None] * p.omega).sum(0)
    return lin, ang


def test_a_tumbling_bonded_cluster_conserves_momentum_and_energy():
    """Six bonds, undamped, a non-aligned spin: Σ m v and Σ (m x × v + I ω) are conserved to
    round-off (the bond loads have no net force nor moment at every step, and kick-drift-kick
    keeps both exactly), and the energy to O(dt²): halving dt divides the drift of the
    balance by about 4 (3 to 5: the error's second-order term dominates)."""
    drift = []
    for dt in (2e-7, 1e-7):
        sim = tetrahedron(dt=dt)
        assert len(sim.bonds) == 6
        l0, a0 = momenta(sim)
        b0 = sim.energy()["balance"]  # (the initial kinetic energy: no work done yet)
        sim.run(int(round(4e-4 / dt)))
        l1, a1 = momenta(sim)
        scale_l = np.abs(sim.particles.mass[:, None] * sim.particles.v).sum()
        np.testing.assert_allclose(l1, l0, rtol=0, atol=1e-13 * scale_l)
        scale_a = np.abs(sim.particles.inertia[:, None] * sim.particles.omega).sum()
        np.testing.assert_allclose(a1, a0, rtol=0, atol=1e-12 * scale_a)
        e = sim.energy()
        assert e["elastic_bonds"] > 0  # the spin stretches the bonds: they work
        drift.append(abs(e["balance"] - b0) / b0)
    assert 3.0 < drift[0] / drift[1] < 5.0, drift


def test_dashpots_dissipate_what_the_books_say():
    """The damped tumbling cluster (ζ = 0.3): the dashpots dissipate (a few % of the kinetic
    energy in 3000 steps: the random part of the velocities) and kinetic + elastic +
    dissipated stays at its start to O(dt²): measured 2.4e-4 of the dissipation at this dt
    and a quarter of it at dt/2 (the trapezoid of the old and new dashpot loads); bound
    1e-3."""
    sim = tetrahedron(zeta=0.3)
    e0 = sim.energy()
    sim.run(3000)
    e = sim.energy()
    assert e["dissipated_bond_damping"] > 0.01 * e0["kinetic"]
    assert abs(e["balance"] - e0["balance"]) < 1e-3 * e["dissipated_bond_damping"]


def test_a_prescribed_spin_turns_the_orientation_and_twists_the_bond():
    """LAMMPS #4021 / #4579 (user motions that did not rotate quaternions): particle 2 spun
    at ω about the axis for n steps twists the bond by ω n dt (the drift is the exact
    exponential), M_t = -k_tw ω n dt to 1e-9."""
    sim = pair()
    w = 200.0  # [rad/s]
    sim.prescribe([1], omega=(w, 0.0, 0.0))
    sim.run(500)
    assert sim.bonds.mt[0] == pytest.approx(-KTW * w * 500 * DT, rel=1e-9)


# ---------------------------------------------------------------------- inelastic books
def stretch_run(model_kw, criterion, steps, speed=0.2):
    """Particle 2 pulled along the axis at ``speed`` [m/s] from the reference."""
    sim = pair(criterion, **model_kw)
    sim.prescribe([1], velocity=(speed, 0.0, 0.0))
    out = []
    sim.run(steps, callback=lambda s: out.append((s.particles.x[1, 0] - 2 * R,
                                                  s.bonds.fn[0])), every=50)
    return sim, np.array(out)


def test_linear_softening_dissipates_the_area_under_the_curve():
    """Tension-only damage with linear softening (s_f = 3): the force rises to F_c at
    δ_c = F_c/k_n, falls linearly to 0 at s_f δ_c, and the energy dissipated by damage when
    the bond fails is the area under the curve, ½ F_c δ_c s_f. Tolerance 1 %: the path is
    sampled by steps of 2e-9 m against δ_c = 2e-5 m, and the damage's trapezoid is second
    order."""
    fc = 2.0
    dc = fc / KN
    sim, curve = stretch_run({"damage": Damage(3.0)}, TensionOnly(fc), 3500)
    peak = curve[:, 1].max()
    assert peak == pytest.approx(fc, rel=2e-3)
    assert not sim.bonds.intact[0]
    e = sim.energy()
    assert e["dissipated_bond_damage"] + e["released_bond_breaks"] == pytest.approx(
        0.5 * fc * dc * 3.0, rel=1e-2)


def test_perfect_plasticity_caps_the_load_and_dissipates_f_c_times_the_plastic_stretch():
    """Tension-only perfect plasticity: N = min(k_n δ, F_c), the plastic stretch is
    δ - F_c/k_n and the dissipation F_c (δ - F_c/k_n) (1 % tolerance: sampling, as above)."""
    fc = 2.0
    sim, curve = stretch_run({"plasticity": Plasticity()}, TensionOnly(fc), 2500)
    assert curve[-1, 1] == pytest.approx(fc, rel=1e-9)
    delta = sim.particles.x[1, 0] - 2 * R
    e = sim.energy()
    assert e["dissipated_bond_plastic"] == pytest.approx(fc * (delta - fc / KN), rel=1e-2)
    assert sim.bonds.intact[0]


def test_linear_hardening_follows_its_closed_form():
    """Tension-only plasticity with hardening h: the threshold is F_c (1 + h p), p = k_n δ_p /
    F_c, so along a monotonic stretch δ: δ_p = (k_n δ - F_c)/(k_n (1 + h)),
    N = F_c + h (k_n δ - F_c)/(1 + h), and the dissipation ∫N dδ_p = F_c δ_p + h k_n δ_p²/2
    (1 % tolerance: the path's sampling, as above). The threshold of a step is scaled by the
    p of the step before (explicit hardening, as 2D): N lags by at most one step's
    hardening, h k_n v dt (v the pulling speed)."""
    fc, h = 2.0, 0.5
    sim, curve = stretch_run({"plasticity": Plasticity(hardening=h)}, TensionOnly(fc), 2500)
    delta = sim.particles.x[1, 0] - 2 * R
    dp = (KN * delta - fc) / (KN * (1 + h))
    lag = h * KN * 0.2 * DT  # one step's hardening [N] (v = 0.2 m/s: stretch_run's)
    assert sim.bonds.fn[0] == pytest.approx(fc + h * (KN * delta - fc) / (1 + h), abs=lag)
    e = sim.energy()
    assert e["dissipated_bond_plastic"] == pytest.approx(fc * dp + h * KN * dp**2 / 2,
                                                          rel=1e-2)


def test_the_pass_applies_the_conjugate_and_dashpot_loads_of_the_geometry():
    """The bond pass's fused loads (``geometry.bond_particle_loads``) are the sum of the
    separately tested ``geometry.loads`` and ``geometry.dashpot_loads`` (their own tests:
    ``test_bond_geometry.py``), at a preloaded state with arbitrary velocities: to 1e-12 of
    the largest load (round-off of two orders of summation)."""
    from bondem.spheres.bonds import geometry as G
    from bondem.spheres.bonds import layout as BL

    sim, x2_0, q2_0 = preloaded()
    v = np.array([[0.01, -0.02, 0.005], [-0.01, 0.03, 0.02]])
    w = np.array([[5.0, -8.0, 3.0], [-2.0, 7.0, 9.0]])
    f, t = put(sim, x2=x2_0, q2=q2_0, v=v, omega=w)
    p, b = sim.particles, sim.bonds
    args = (p.x[0], p.x[1], p.q[0], p.q[1])
    k = b.par[0, BL.P_KN:BL.P_KTW + 1]
    c = b.par[0, BL.P_CN:BL.P_CTW + 1]
    f1, t1, t2 = G.loads(*args, b.ref[0], k)
    g1, s1, s2, _ = G.dashpot_loads(*args, v[0], v[1], w[0], w[1], b.ref[0], c)
    scale = max(np.abs(f).max(), np.abs(t).max() / R)
    np.testing.assert_allclose(f[0], f1 + g1, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(f[1], -(f1 + g1), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(t[0], t1 + s1, rtol=0, atol=1e-12 * scale * R)
    np.testing.assert_allclose(t[1], t2 + s2, rtol=0, atol=1e-12 * scale * R)
    assert np.abs(g1).max() > 1e-3 * np.abs(f1).max()  # the dashpots act in this state


def test_the_vector_stages_of_the_pass_are_the_scalar_geometry_bit_for_bit():
    """The pass computes its bonds in SIMD stages (``spheres.bonds.batch``); its measures are
    the operations of ``geometry.kinematics`` and must be its bits, for bonds whose rotation
    takes the series of the log (θ < 2e-3) and for those beyond it (the exact log), in
    several groups: 150 separate bonded pairs (3 groups of 64), every third rotated by
    ~0.3 rad after bonding, the others by ~1e-4 rad, all stretched and sheared at random.
    Their loads are the separately tested ``geometry.loads`` to round-off (1e-12 of the
    largest: the fused loads sum in another order), and no bond is left unloaded."""
    from bondem.spheres.bonds import geometry as G
    from bondem.spheres.bonds import layout as BL

    rng = np.random.default_rng(3)
    n = 150
    x1 = np.stack([np.arange(n) * 5 * R, np.zeros(n), np.zeros(n)], 1)
    x2 = x1 + [2 * R, 0.0, 0.0] + rng.uniform(-0.05 * R, 0.05 * R, (n, 3))
    q = [quat(rng.uniform(-1, 1, 3)) for _ in range(2 * n)]
    sim = Simulation(bondem.contact.Linear(kn=1e4, friction=0.5), dt=DT)
    sim.add_particles(np.vstack([x1, x2]), R * rng.uniform(0.8, 1.0, 2 * n), density=RHO,
                      q=q)
    sim.bond(np.stack([np.arange(n), np.arange(n) + n], 1), BondModel(law(), Unbreakable()))
    sim.prescribe(np.arange(2 * n), velocity=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0))
    p = sim.particles
    ref = sim.bonds.ref.copy()
    angle = np.where(np.arange(n) % 3 == 0, 0.3, 1e-4)
    for k in range(n):
        p.x[n + k] += rng.uniform(-2e-3, 2e-3, 3) * R
        axis = rng.normal(size=3)
        p.q[n + k] = compose(Rotation.from_quat(p.q[n + k][[1, 2, 3, 0]]).as_rotvec(),
                             angle[k] * axis / np.linalg.norm(axis))
    sim.compute_forces()
    b = sim.bonds
    k_law = (KN, KT, KB, KTW)
    scale = np.abs(p.force).max()
    assert scale > 0.0
    for k in range(n):
        # the compiled scalar kinematics on the raw state (``measures`` renormalises q)
        m = G._kin(p.x[k], p.x[n + k], p.q[k], p.q[n + k], G._row(ref[k]))
        assert b.dn[k] == m[3] - ref[k, BL.R_D0]
        assert np.array_equal(b.dt[k], m[10:13]) and np.array_equal(b.phi[k], m[14:17])
        f1, t1, t2 = G.loads(p.x[k], p.x[n + k], p.q[k], p.q[n + k], ref[k], k_law)
        np.testing.assert_allclose(p.force[k], f1, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(p.torque[k], t1, rtol=0, atol=1e-12 * scale * R)
        np.testing.assert_allclose(p.torque[n + k], t2, rtol=0, atol=1e-12 * scale * R)
    theta = np.linalg.norm(b.phi, axis=1)
    assert (theta > 0.2).sum() == 50 and (theta < 2e-3).sum() == 100  # both branches taken
