"""The 3D bond (issue 33) in chains of equal spheres against closed forms derived here: a
bonded cantilever chain (tip forces along y and z, tip torques about y and z, a twisting tip
torque: the discrete, statically determinate chain, not the continuum beam), and the normal
modes of a free-free chain (axial and torsional frequencies and wave speeds).

Geometry shared by both: n spheres of radius R, centres x_k = 2kR e_x (k = 0 ... n-1),
touching, bond k between spheres k and k+1 (bonded in that order: u = +e_x), its material
points I1 = I2 at the bond point (2k+1)R e_x (issue 33: lever lengths l1 = l2 = R).
Linearised measures of bond k, with u_k, θ_k the displacement and rotation vector of sphere
k: δt = P(u_{k+1} - u_k) + R e_x × (θ_k + θ_{k+1}) (P = 1 - e_x e_xᵀ), δn = e_x·(u_{k+1} - u_k),
φ = θ_k - θ_{k+1}; U = Σ ½k_n δn² + ½k_t|δt|² + ½k_b|φ_b|² + ½k_tw φ_t²."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import bondem
from bondem.bonds import BondModel, LinearElastic, Unbreakable
from bondem.spheres import Simulation

R = 1e-3  # radius [m]
RHO = 2500.0  # density [kg/m³]: m = 1.05e-5 kg, I = 2/5 m R² = 4.19e-12 kg m²
# k_t [N/m] and k_b [N m/rad] chosen so that shear and bending both matter in the cantilever
# (n = 6: shear compliance (n-1)/k_t = 5.0e-4 m/N, bending Σ a_k²/k_b = 5.5e-4 m/N); k_tw != k_b
KN, KT, KB, KTW = 1e5, 1e4, 0.3, 0.2
# dt [s]: the stiffest mode of these chains (rotation against k_t R² + k_b, ω ≈ 5.4e5 rad/s)
# has ω dt ≈ 0.5, well inside Verlet's stability limit 2
DT = 1e-6


def chain(n: int, zeta: float = 0.0, alpha: float = 0.0) -> Simulation:
    """n touching spheres along x, bond k = (k, k+1), no gravity; ζ the bonds' damping ratio,
    α Cundall's local damping."""
    sim = Simulation(bondem.contact.Linear(kn=1e4, friction=0.5), dt=DT, local_damping=alpha)
    x = np.zeros((n, 3))
    x[:, 0] = 2 * R * np.arange(n)
    sim.add_particles(x, R, density=RHO)
    law = LinearElastic(KN, KT, KB, damping_ratio=zeta, ktw=KTW)
    new = sim.bond([[k, k + 1] for k in range(n - 1)], BondModel(law, Unbreakable()))
    assert list(new) == list(range(n - 1))
    return sim


def rotvecs(q: np.ndarray) -> np.ndarray:
    """Rotation vectors [rad] of bondem's scalar-first quaternions (w, x, y, z)."""
    return Rotation.from_quat(np.asarray(q)[:, [1, 2, 3, 0]]).as_rotvec()


# ---------------------------------------------------------------------- cantilever
N_CANT = 6  # spheres; sphere 0 fixed in all six DOFs, the loads on sphere n-1
# Lever arm of bond k: from its bond point (2k+1)R to the tip centre 2(n-1)R where the tip
# force acts: a_k = (2n - 2k - 3)R, i.e. 9R, 7R, 5R, 3R, R.
ARMS = (2 * N_CANT - 2 * np.arange(N_CANT - 1) - 3) * R


def cantilever_closed_form(force, torque) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray]:
    """The discrete chain's tip displacement [m] and rotation [rad], and the loads carried by
    every bond, for a tip force F [N] at the last centre and a tip couple C [N m].

    Statics (determinate): the spheres beyond bond k are held by it alone, so bond k carries
    the shear T_k = (0, F_y, F_z) and the moment about its bond point M_k = a_k e_x × F + C
    = (C_x, C_y - a_k F_z, C_z + a_k F_y) (axial force F_x = 0 here). Complementary energy
    U* = Σ_k |T_k|²/(2k_t) + (M_ky² + M_kz²)/(2k_b) + M_kx²/(2k_tw); Castigliano: the tip
    displacement is ∂U*/∂F and the tip rotation ∂U*/∂C:
    y = Σ F_y/k_t + a_k M_kz/k_b,  z = Σ F_z/k_t - a_k M_ky/k_b,
    θ_x = Σ M_kx/k_tw,  θ_y = Σ M_ky/k_b,  θ_z = Σ M_kz/k_b.
    (For a tip force alone: y = F_y Σ(1/k_t + a_k²/k_b), θ_z = F_y Σ a_k/k_b; for a couple
    alone: θ_z = C_z (n-1)/k_b, y = C_z Σ a_k/k_b: Maxwell's reciprocity.)"""
    f, c = np.asarray(force, float), np.asarray(torque, float)
    shear = np.tile([0.0, f[1], f[2]], (len(ARMS), 1))
    moment = np.cross(ARMS[:, None] * np.array([1.0, 0.0, 0.0]), f) + c
    disp = np.array([0.0,
                     np.sum(f[1] / KT + ARMS * moment[:, 2] / KB),
                     np.sum(f[2] / KT - ARMS * moment[:, 1] / KB)])
    rot = np.array([moment[:, 0].sum() / KTW, moment[:, 1].sum() / KB,
                    moment[:, 2].sum() / KB])
    return disp, rot, shear, moment


def relaxed_cantilever(force, torque, steps: int = 20000) -> Simulation:
    """The chain with sphere 0 fixed and the tip loads as constant external loads, relaxed
    with Cundall's local damping α = 0.7 and bond dashpots ζ = 0.3 (neither acts at rest:
    the static state is the undamped one). The slowest mode (the first bending mode,
    ω ≈ 8e3 rad/s, ~800 steps a period) loses most of its amplitude per period: after 20 000
    steps the unbalanced loads are at round-off (measured 1e-14 of the load; asserted
    below)."""
    sim = chain(N_CANT, zeta=0.3, alpha=0.7)
    sim.fix([0])
    sim.particles.ext_force[-1] = force
    sim.particles.ext_torque[-1] = torque
    sim.run(steps)
    return sim


def test_cantilever_chain_tip_forces_and_couples_give_the_discrete_chain_solution():
    """Two load cases on the same chain: tip forces along y and z, and tip couples about z
    and y. Loads small: tip rotations ≈ 1e-4 rad. The problem is symmetric under the mirror
    y -> -y (F_y, C_z change sign, F_z, C_y do not) and z -> -z, so every response is odd in
    its own in-plane loads and the first geometric correction is O(θ²) relative: measured
    1.0e-8 here, growing ×100 for ten times the load (it is the nonlinearity, not the
    relaxation). Tolerance 1e-6 on displacements, rotations, and the bonds' shear and moment
    across the axis (also second order: the bond frame turns by O(θ), which moves the
    components along the axis only, bounded by 1e-3 of the scale). The unbalanced loads
    (1e-10 of P asserted) cost ~1e-10 of the displacements."""
    p_load, c_load = 1e-3, 2e-6  # [N], [N m]: C/(P R) = 2, so the couples matter in θ
    cases = {"forces": ((0.0, p_load, -0.7 * p_load), (0.0, 0.0, 0.0)),
             "couples": ((0.0, 0.0, 0.0), (0.0, -0.75 * c_load, c_load))}
    measured = {}
    for name, (force, torque) in cases.items():
        sim = relaxed_cantilever(force, torque)
        p = sim.particles
        scale_f = max(np.abs(force).max(), np.abs(torque).max() / R)
        assert np.abs(p.force[1:]).max() < 1e-10 * scale_f, name
        assert np.abs(p.torque[1:]).max() < 1e-10 * scale_f * R, name
        disp_c, rot_c, shear_c, moment_c = cantilever_closed_form(force, torque)
        disp = p.x[-1] - np.array([2 * (N_CANT - 1) * R, 0.0, 0.0])
        rot = rotvecs(p.q)[-1]
        d_scale, r_scale = np.abs(disp_c).max(), np.abs(rot_c).max()
        np.testing.assert_allclose(disp[1:], disp_c[1:], rtol=1e-6, atol=1e-9 * d_scale)
        np.testing.assert_allclose(rot[1:], rot_c[1:], rtol=1e-6, atol=1e-9 * r_scale)
        # along the axis: stretch and twist are second-order effects of bending (O(θ) of
        # the scale at most; measured 7e-5 and 0 of it)
        assert abs(disp[0]) < 1e-3 * d_scale and abs(rot[0]) < 1e-3 * r_scale, name
        # every bond's loads: T = k_t δt is the shear carried (tension-positive, the load on
        # the outer part); M_b = k_b φ with φ = θ_k - θ_{k+1} is minus the moment carried
        b = sim.bonds
        t_scale = max(np.abs(shear_c).max(), 1e-12)
        m_scale = np.abs(moment_c).max()
        np.testing.assert_allclose(b.ft[:, 1:], shear_c[:, 1:], rtol=1e-6,
                                   atol=1e-6 * max(t_scale, m_scale / R))
        np.testing.assert_allclose(b.mb[:, 1:], -moment_c[:, 1:], rtol=1e-6,
                                   atol=1e-6 * m_scale)
        assert np.abs(b.fn).max() < 1e-3 * max(t_scale, m_scale / R)
        # global equilibrium of the bonds' loads (no net force nor moment): the fixed sphere
        # takes the whole load, the force exactly, the moment about its centre with the
        # deformed tip position
        np.testing.assert_allclose(p.force[0], force, rtol=0, atol=1e-10 * scale_f)
        np.testing.assert_allclose(p.torque[0], np.asarray(torque) + np.cross(p.x[-1], force),
                                   rtol=0, atol=1e-9 * scale_f * R)
        measured[name] = (disp, rot)
    # Maxwell's reciprocity: y per unit C_z = θ_z per unit F_y (= Σ a_k/k_b), and
    # -z per unit C_y = -θ_y per unit F_z, all equal to the cross compliance Σ a_k/k_b
    cross = ARMS.sum() / KB
    (_, rot_f), (disp_c, rot_c) = measured["forces"], measured["couples"]
    fy, fz = cases["forces"][0][1:]
    cy, cz = cases["couples"][1][1:]
    assert rot_f[2] / fy == pytest.approx(cross, rel=1e-6)
    assert disp_c[1] / cz == pytest.approx(cross, rel=1e-6)
    assert -rot_f[1] / fz == pytest.approx(cross, rel=1e-6)
    assert -disp_c[2] / cy == pytest.approx(cross, rel=1e-6)


def test_cantilever_chain_tip_twist_is_exact_at_finite_angles():
    """A tip couple C_x alone: every bond carries M_t = C_x, so sphere k turns by k C_x/k_tw
    about the axis; the tip by (n-1) C_x/k_tw = 0.5 rad here (0.1 rad per bond). No
    linearisation: rotations about e_x leave the arms ±R e_x in place, so δt = 0, δn = 0 and
    φ = log(R_x(β_k) R_x(β_{k+1})ᵀ) = (β_k - β_{k+1}) e_x exactly (φ_b = 0: the centre force
    (k_tw - k_b) φ_t φ_b/d vanishes and the Jacobians act on φ ∥ u as the identity). So the
    relaxed state is exact to round-off and the relaxation's residual (1e-9 relative
    asserted, measured at round-off); the spheres do not move and no bending appears
    (1e-12 of R and of the twist: round-off of the quaternion products)."""
    twist = 0.5  # [rad] at the tip
    c_x = twist * KTW / (N_CANT - 1)  # [N m]
    sim = relaxed_cantilever((0.0, 0.0, 0.0), (c_x, 0.0, 0.0))
    p = sim.particles
    assert np.abs(p.torque[1:]).max() < 1e-10 * c_x
    rot = rotvecs(p.q)
    np.testing.assert_allclose(rot[:, 0], np.arange(N_CANT) * c_x / KTW, rtol=1e-9,
                               atol=1e-12 * twist)
    np.testing.assert_allclose(rot[:, 1:], 0.0, atol=1e-12 * twist)
    x0 = np.zeros((N_CANT, 3))
    x0[:, 0] = 2 * R * np.arange(N_CANT)
    np.testing.assert_allclose(p.x, x0, rtol=0, atol=1e-12 * R)
    np.testing.assert_allclose(sim.bonds.mt, -c_x, rtol=1e-9)  # M_t = k_tw (β_k - β_{k+1})
    np.testing.assert_allclose(sim.bonds.mb, 0.0, atol=1e-12 * c_x)
    np.testing.assert_allclose(sim.bonds.ft, 0.0, atol=1e-12 * c_x / R)


# ---------------------------------------------------------------------- waves
N_WAVE = 8  # spheres of the free-free chain


def mode(j: int) -> np.ndarray:
    """Free-free chain mode j: cos(jπ(k+½)/N) (satisfies the free ends: the ghost values
    u_{-1} = u_0 and u_N = u_{N-1})."""
    return np.cos(j * math.pi * (np.arange(N_WAVE) + 0.5) / N_WAVE)


def harmonic_frequency(samples: np.ndarray, h: float) -> tuple[float, float]:
    """ω [rad/s] of a sampled harmonic (spacing h [s]) by least squares on the recurrence
    q_{n+1} + q_{n-1} = 2 cos(ωh) q_n that any sampled A cos(ωt + ψ) obeys exactly, over all
    samples; and the recurrence's largest residual relative to the amplitude (0 for a pure
    harmonic: anything else, another frequency or a nonlinearity, shows there)."""
    q = samples
    c = np.sum(q[1:-1] * (q[2:] + q[:-2])) / (2 * np.sum(q[1:-1] ** 2))
    residual = np.abs(q[2:] + q[:-2] - 2 * c * q[1:-1]).max() / np.abs(q).max()
    return math.acos(c) / h, residual


def test_free_chain_axial_and_torsional_modes_and_wave_speeds():
    """A free-free chain of N = 8 spheres, undamped, started at rest in a superposition of
    axial modes j = 1, 3 (amplitudes 0.02 R, 0.01 R) and torsional modes j = 1, 3 (0.2 rad,
    0.1 rad about e_x).

    Exact decoupling: with every centre on the axis and every rotation about e_x, the arms
    ±R e_x stay on the axis, so δt = 0, u = e_x, φ = (β_k - β_{k+1}) e_x = φ_t e_x, φ_b = 0:
    the bond's loads are N e_x on the centres (F1 = N u + (1 - s/d) T + (M_t φ_b - φ_t M_b)/d)
    and the couples ∓k_tw φ_t e_x (J⁻¹ φ = φ); N = k_n δn is linear in the centres' axial
    displacements at any amplitude. Twist does not couple to shear (the material points stay
    on the axis) nor to stretch. So m ü_k = k_n(u_{k+1} - 2u_k + u_{k-1}) and
    I β̈_k = k_tw(β_{k+1} - 2β_k + β_{k-1}) with free ends, whose modes cos(jπ(k+½)/N) have
    ω_j = 2 sqrt(k/m) sin(jπ/(2N)) (the dispersion ω(κ) = 2 sqrt(k/m) sin(κd/2), d = 2R,
    at κ_j = jπ/(Nd)); phase speed ω_j/κ_j = c sin(jπ/2N)/(jπ/2N) with the long-wave speed
    c = d sqrt(k/m). The mode shapes are orthogonal (equal masses): the projections on the
    modes not excited stay at round-off (1e-12 of the amplitude asserted).

    Velocity Verlet (kick-drift-kick; the quaternion drift is the exact exponential, so β
    drifts by ω dt exactly) advances each mode as a single oscillator whose samples are
    A cos(ω̃ n dt) exactly, sin(ω̃ dt/2) = ω dt/2: ω̃/ω - 1 = (ω dt)²/24 + 3(ω dt)⁴/640 + ...
    (6e-5 to 2.5e-3 here: resolved). Asserted: the measured ω against ω̃ to 1e-10 (the fit
    of 2000 samples of positions rounding at 1e-13 of the amplitude; measured 5e-14), and
    the error against the exact ω between (ω dt)²/24 and (ω dt)²/24 (1 + 0.12 (ω dt)²)."""
    sim = chain(N_WAVE)
    p = sim.particles
    x_ref = p.x[:, 0].copy()
    m, inertia = p.mass[0], p.inertia[0]
    p.x[:, 0] += 0.02 * R * mode(1) + 0.01 * R * mode(3)
    beta0 = 0.2 * mode(1) + 0.1 * mode(3)
    p.q[:] = Rotation.from_rotvec(np.outer(beta0, [1.0, 0.0, 0.0])).as_quat()[:, [3, 0, 1, 2]]
    axial, twist, off_axis = [], [], []

    def record(s):
        axial.append(s.particles.x[:, 0] - x_ref)
        twist.append(rotvecs(s.particles.q)[:, 0])
        off_axis.append(max(np.abs(s.particles.x[:, 1:]).max(),
                            np.abs(s.particles.omega[:, 1:]).max() * R))

    record(sim)
    sim.run(2000, callback=record, every=1)  # 12 periods of the slowest mode (axial j = 1)
    assert max(off_axis) < 1e-15 * R  # (exactly 0 measured: nothing acts across the axis)
    d = 2 * R
    for name, history, k, mass, amp in (("axial", np.array(axial), KN, m, 0.02 * R),
                                         ("torsion", np.array(twist), KTW, inertia, 0.2)):
        c_long = d * math.sqrt(k / mass)  # [m/s]
        for j in range(1, N_WAVE):
            q = history @ mode(j) / (mode(j) @ mode(j))
            if j not in (1, 3):
                assert np.abs(q).max() < 1e-12 * amp, (name, j)
                continue
            w_meas, residual = harmonic_frequency(q, DT)
            assert residual < 1e-10, (name, j, residual)
            w = 2 * math.sqrt(k / mass) * math.sin(j * math.pi / (2 * N_WAVE))
            w_verlet = 2 / DT * math.asin(w * DT / 2)
            assert w_meas == pytest.approx(w_verlet, rel=1e-10), (name, j)
            err, wdt2 = w_meas / w - 1, (w * DT) ** 2
            assert wdt2 / 24 * (1 - 1e-6) < err < wdt2 / 24 * (1 + 0.12 * wdt2), (name, j)
            # phase speed against the dispersion's: c sinc(κd/2), Verlet's factor removed
            kappa = j * math.pi / (N_WAVE * d)
            sinc = math.sin(kappa * d / 2) / (kappa * d / 2)
            assert w_meas * (w / w_verlet) / kappa == pytest.approx(c_long * sinc, rel=1e-10)
