"""3D closed forms through the facade ``bondem.spheres.Simulation``: head-on collisions
(linear with its clipped dashpot, Hertz), an oblique impact in gross sliding, a sphere on an
incline (rolling, sliding), rolling and twisting resistance stopping a rolling and a
spinning sphere, and the energy balance of a settling pile closing at second order in dt.

Every expected number is derived in the test's comments from rigid-body mechanics and the
contact law's definition, not from the code; each tolerance is the size of an effect the
closed form leaves out (the discrete contact onset, the lever arm R - δ/2 instead of R, the
undamped tangential or rolling spring's oscillation), bounded from first principles.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import beta

from bondem.contact import Hertz, Linear
from bondem.spheres import PlaneWall, Simulation

R, RHO, G = 0.01, 2500.0, 9.81
M = 4.0 / 3.0 * math.pi * R**3 * RHO  # sphere mass [kg]
INERTIA = 0.4 * M * R**2


def _head_on(model, m_eff, v0, dt, steps):
    """Two equal spheres approaching along x at relative speed ``v0``, 3 steps apart;
    returns (relative velocity after, steps with a contact force, largest overlap)."""
    sim = Simulation(contact=model, dt=dt)
    sim.add_particles(x=[[0.0, 0.0, 0.0], [2 * R + 3 * v0 * dt, 0.0, 0.0]], radius=R,
                      density=RHO, v=[[0.5 * v0, 0.0, 0.0], [-0.5 * v0, 0.0, 0.0]])
    rec = {"n": 0, "ov": 0.0}

    def cb(s):
        p = s.particles
        if np.any(p.force[0] != 0.0):
            rec["n"] += 1
        rec["ov"] = max(rec["ov"], 2 * R - float(np.linalg.norm(p.x[1] - p.x[0])))

    sim.run(steps, callback=cb, every=1)
    p = sim.particles
    assert 2 * R < np.linalg.norm(p.x[1] - p.x[0])  # over
    return float(p.v[1, 0] - p.v[0, 0]), rec["n"], rec["ov"]


def _zeta_of(e):
    """The damping ratio whose clipped collision restitutes ``e`` (``_clipped_linear``)."""
    return brentq(lambda z: _clipped_linear(z)[0] - e, 1e-9, 0.7)


def _clipped_linear(zeta):
    """Restitution and duration ω0 t* of the linear spring-dashpot whose total force is
    clipped at 0. Overlap x(t) = v0/ωd e^{-ζω0 t} sin ωd t (ωd = ω0 sqrt(1-ζ²)) while
    f = k x + c x' > 0; f = 0 when tan ωd t = -2ζ sqrt(1-ζ²)/(1-2ζ²) (ζ < 1/√2: ωd t* in
    (π/2, π)); then the spheres fly apart freely at x'(t*):
    e = -x'(t*)/v0 = e^{-ζω0 t*} (ζω0/ωd sin ωd t* - cos ωd t*)."""
    s = math.sqrt(1.0 - zeta**2)
    wt = math.pi - math.atan(2.0 * zeta * s / (1.0 - 2.0 * zeta**2))
    e = math.exp(-zeta * wt / s) * (zeta / s * math.sin(wt) - math.cos(wt))
    return e, wt / s


def test_linear_head_on_restitution_and_duration():
    """ζ = 0.2: the clipped collision restitutes e = 0.572 in ω0 t* = 2.79 (the unclipped
    dashpot would give exp(-ζπ/sqrt(1-ζ²)) = 0.527 in π/sqrt(1-ζ²) = 3.21: the test tells
    them apart). Linear(restitution=0.5) restitutes 0.5.

    Tolerances: the dashpot force c v0 starts with a jump, which the step of first contact
    catches anywhere within its dt: an impulse error <= c v0 dt, so |Δe| <= c dt/m* =
    2ζ ω0 dt; the count of steps in contact is off by at most one at each end (2 dt);
    velocity Verlet's own error, O((ω0 dt)²) = 1e-5, is below both.
    """
    kn = 1e5
    m_eff = M / 2
    w0 = math.sqrt(kn / m_eff)
    dt = math.pi / w0 / 1000
    zeta = 0.2
    e_th, wt = _clipped_linear(zeta)
    assert abs(e_th - math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))) > 0.04
    v_after, n, _ = _head_on(Linear(kn=kn, kt=0.0, damping_ratio=zeta), m_eff, 1.0, dt, 1100)
    assert abs(v_after / 1.0 - e_th) <= 2 * zeta * w0 * dt
    assert abs(n * dt - wt / w0) <= 2 * dt
    # the model's restitution target, with ζ(e) solved from the clipped closed form above
    zeta_e = _zeta_of(0.5)
    v_after, _, _ = _head_on(Linear(kn=kn, kt=0.0, restitution=0.5), m_eff, 1.0, dt, 1100)
    assert abs(v_after - 0.5) <= 2 * zeta_e * w0 * dt


def test_hertz_head_on_duration():
    """Elastic Hertz: ½ m* v² = 8/15 E* sqrt(R*) δmax^{5/2} gives
    δmax = (15 m* v²/(16 E* sqrt(R*)))^{2/5}, and the duration is
    t = 2 ∫_0^δmax dδ / sqrt(v² - v² (δ/δmax)^{5/2}) = 2 δmax/v ∫_0^1 (1 - x^{5/2})^{-1/2} dx
      = (4/5) B(2/5, 1/2) δmax / v = 2.9433 δmax/v, so t ∝ v^{4/5 - 1} = v^{-1/5}.

    Tolerances: the force is continuous at contact (∝ δ^{3/2}), so the steps in contact
    count the duration to ±1 step at each end (2 dt = t/500 here); the sampled δmax misses
    the peak by at most ½ |δ''| dt², |δ''| <= f_max/m* = (5/4) v²/δmax (f_max = 4/3 E*
    sqrt(R*) δmax^{3/2} = 5/2 · ½ m* v²/δmax), a relative 0.63 (v dt/δmax)² < 1e-5, and
    velocity Verlet's error is O((ω dt)²) ~ 1e-5; the restitution is 1 to the same order.
    """
    E, nu = 1e8, 0.3
    e_star = E / (2 * (1 - nu**2))  # 1/E* = 2 (1 - ν²)/E, two spheres of one material
    r_eff, m_eff = R / 2, M / 2
    factor = 0.8 * beta(0.4, 0.5)
    assert abs(factor - 2.94) < 0.005
    durations = []
    for v0 in (1.0, 0.2):
        dmax = (15 * m_eff * v0**2 / (16 * e_star * math.sqrt(r_eff))) ** 0.4
        t_th = factor * dmax / v0
        dt = t_th / 1000
        v_after, n, ov = _head_on(Hertz(young=E, poisson=nu, damping_ratio=0.0), m_eff, v0,
                                  dt, 1100)
        assert abs(n * dt - t_th) <= 2 * dt
        assert abs(ov - dmax) <= 1e-4 * dmax
        assert abs(v_after / v0 - 1.0) <= 1e-4
        durations.append(n * dt)
    # t ∝ v^{-1/5}: (0.2/1)^{-1/5} = 1.380, each duration to ±2 dt (0.2 %)
    assert abs(durations[1] / durations[0] - 5.0**0.2) <= 5e-3 * 5.0**0.2


def test_oblique_impact_in_gross_sliding():
    """A sphere hits a frictional wall with v_n0 = 0.1 m/s, v_t0 = 5 m/s, no spin. Gross
    sliding (v_t0 >= 7/2 μ (1 + e) v_n0 = 0.16 m/s: the contact point still slides when the
    impact ends) makes the friction force μ f_n at every instant, so the tangential impulse
    is μ times the normal one: Δv_t = μ (1 + e) v_n0 and Δω = J_t R / I
    = (5/2) μ (1 + e) v_n0 / R.

    In the discrete law the cap holds from the first step in contact when the trial force
    exceeds the cap there, k_t v_t dt >= μ (k_n v_n dt + c v_n) (the dashpot's onset):
    v_t >= μ v_n (k_n/k_t + 2ζ/(ω0 dt)) = 3.8 m/s here (ζ = 0.2 for e = 0.5, k_t = k_n,
    ω0 dt = π/1000), and the trial keeps ahead of it (k_t v_t > μ |df_n/dt|). Then Σ f_t dt =
    μ Σ f_n dt step by step: Δv_t = μ (1 + e_measured) v_n0 to round-off. e_measured is e
    to 2ζω0 dt (the dashpot's onset, as head-on). Δω has the lever arm of the contact
    point, R - δ/2 (the middle of the overlap) or R - δ (on the plane), instead of R: a
    relative deficit <= δmax/R, δmax <= v_n0/ω0 (the undamped amplitude).
    """
    kn, mu, e = 1e6, 0.3, 0.5
    w0 = math.sqrt(kn / M)
    dt = math.pi / w0 / 1000
    vn0, vt0 = 0.1, 5.0
    assert vt0 >= mu * vn0 * (1.0 + 2 * _zeta_of(e) / (w0 * dt))
    sim = Simulation(contact=Linear(kn=kn, kt=kn, friction=mu, restitution=e), dt=dt)
    sim.add_particles(x=[[0.0, 0.0, R + 2 * vn0 * dt]], radius=R, density=RHO,
                      v=[[vt0, 0.0, -vn0]])
    sim.add_wall(PlaneWall(point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0)))
    sim.run(1300)
    p = sim.particles
    assert p.x[0, 2] > R  # it left the wall
    e_meas = p.v[0, 2] / vn0
    assert abs(e_meas - e) <= 2 * _zeta_of(e) * w0 * dt
    dvt = vt0 - p.v[0, 0]
    assert abs(dvt - mu * (1 + e_meas) * vn0) <= 1e-10 * dvt
    dw_th = 2.5 * mu * (1 + e_meas) * vn0 / R
    assert 0.0 <= dw_th - p.omega[0, 1] <= (vn0 / w0) / R * dw_th + 1e-10 * dw_th
    assert abs(p.omega[0, 0]) + abs(p.omega[0, 2]) + abs(p.v[0, 1]) < 1e-12
    assert vt0 - dvt - R * p.omega[0, 1] > 0.0  # still sliding at the end


def _incline(mu, alpha, steps, dt, **kw):
    """A sphere on a plane under gravity tilted by ``alpha`` (the incline's frame: x down
    the slope, z its normal), started at rest at the static overlap δ0 = m g cos α / k_n;
    returns (sim, times, x positions, ω_y) sampled every 50 steps, and δ0."""
    kn = 1e5
    d0 = M * G * math.cos(alpha) / kn
    sim = Simulation(contact=Linear(kn=kn, kt=kn, friction=mu, restitution=0.5, **kw),
                     gravity=(G * math.sin(alpha), 0.0, -G * math.cos(alpha)), dt=dt)
    sim.add_particles(x=[[0.0, 0.0, R - d0]], radius=R, density=RHO)
    sim.add_wall(PlaneWall(point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0)))
    t, x, w = [], [], []

    def cb(s):
        t.append(s.time)
        x.append(float(s.particles.x[0, 0]))
        w.append(float(s.particles.omega[0, 1]))

    sim.run(steps, callback=cb, every=50)
    return sim, np.array(t), np.array(x), np.array(w), d0


def test_incline_rolling_without_slip():
    """tan α = tan 20° = 0.36 <= (7/2) μ = 1.05: the sphere rolls without slipping. With the
    friction f up the slope, m a = m g sin α - f, I ω̇ = l f and the contact point at rest,
    a = l ω̇, so a = g sin α / (1 + I/(m l²)) = (5/7) g sin α for l = R (f = (2/7) m g sin α
    <= μ m g cos α is the condition above).

    Tolerances: the lever arm is l = R - δ0/2, which lowers a by (2/7) δ0/R (relative);
    the tangential spring starts unloaded, so the slip s = x - l θ oscillates, undamped,
    about s_eq = g sin α/ω_t² (ω_t² = k_t (1/m + l²/I)) with amplitude s_eq, which moves x
    by A_x = (k_t/m) s_eq/ω_t² = (2/7) g sin α/ω_t² and ω by A_ω = (5/7) g sin α/(l ω_t).
    A least-squares fit is linear in the samples: an error <= A in each moves a fitted
    coefficient by <= A Σ|w_i| (w the fit's row of weights), the bound used here.
    """
    mu, alpha = 0.3, math.radians(20.0)
    dt, steps = 2e-5, 5000
    sim, t, x, w, d0 = _incline(mu, alpha, steps, dt)
    a_th = 5.0 / 7.0 * G * math.sin(alpha)
    a_fit = 2.0 * np.polyfit(t, x, 2)[0]
    w_t = math.sqrt(1e5 * (1 / M + R**2 / INERTIA))
    amp_x = 2.0 / 7.0 * G * math.sin(alpha) / w_t**2
    amp_w = 5.0 / 7.0 * G * math.sin(alpha) / ((R - d0) * w_t)
    weights_q = np.linalg.pinv(np.vander(t, 3))[0]  # x = c2 t² + c1 t + c0: a = 2 c2
    weights_l = np.linalg.pinv(np.vander(t, 2))[0]
    tol = 2 * amp_x * np.abs(weights_q).sum() + 2.0 / 7.0 * d0 / R * a_th
    assert abs(a_fit - a_th) <= tol
    assert sim.energy()["dissipated_friction"] == 0.0  # it never slipped
    # rolling: ω_y l = v_x, so ω̇ R = a R/l, within δ0/R of a
    wdot = np.polyfit(t, w, 1)[0]
    assert abs(wdot * R - a_th) <= tol + R * amp_w * np.abs(weights_l).sum() + d0 / R * a_th


def test_incline_sliding():
    """tan α = tan 30° = 0.58 > (7/2) μ = 0.35: the sphere slides, the friction is μ f_n =
    μ m g cos α throughout, a = g (sin α - μ cos α) and ω̇ = μ m g cos α R / I
    = 5 μ g cos α / (2R).

    The tangential spring reaches the cap after t_s = sqrt(2 μ g cos α/(k_t/m · a_slip))
    (~1e-4 s, a few steps): from then the force on the sphere is constant and velocity
    Verlet integrates it exactly, so a least-squares fit after 0.01 s gives a and ω̇ to
    round-off (1e-9 relative); ω̇ has the lever arm R - δ0/2 (or R - δ0) instead of R (a
    relative deficit <= δ0/R).
    """
    mu, alpha = 0.1, math.radians(30.0)
    dt, steps = 2e-5, 5000
    sim, t, x, w, d0 = _incline(mu, alpha, steps, dt)
    late = t > 0.01
    a_th = G * (math.sin(alpha) - mu * math.cos(alpha))
    wdot_th = 5 * mu * G * math.cos(alpha) / (2 * R)
    a_fit = 2.0 * np.polyfit(t[late], x[late], 2)[0]
    wdot = np.polyfit(t[late], w[late], 1)[0]
    assert abs(a_fit - a_th) <= 1e-9 * a_th
    assert 0.0 <= wdot_th - wdot <= (d0 / R + 1e-9) * wdot_th
    assert sim.energy()["dissipated_friction"] > 0.0


def test_rolling_resistance_stops_a_rolling_sphere():
    """A sphere rolling without slip at v0 on a horizontal plane, against a rolling moment
    capped at M = μ_r R* f_n (R* = R on a plane, f_n = m g): with v = l ω, m v̇ = f and
    I ω̇ = -l f - M, v̇ = -M / (m l + I/l) (= -(5/7) μ_r g for l = R), and it stops after
    s = v0² / (2 |v̇|) (= 7 v0² / (10 μ_r g)): the work M s/l of the moment takes the
    kinetic energy ½ (m + I/l²) v0².

    Tolerances (angles turned into distances by R): the incremental spring starts
    unloaded, so the first half-kick has no moment and the spring then takes the angle
    θ_c = M/k_r to reach its cap: a lost work <= M (ω0 dt/2 + θ_c/2), an overshoot
    <= ω0 dt/2 + θ_c/2. At the stop the spring is wound by θ_c, and it rocks the sphere,
    undamped, about its relaxed angle with an amplitude <= θ_c: the rest position is within
    [s - R (3/2) θ_c, s + R (θ_c/2 + ω0 dt/2)] (here ± 2.5e-6 m, 4e-4 of s).
    """
    kn, mu_r, k_r = 1e5, 0.1, 1.0
    d0 = M * G / kn
    lev = R - d0 / 2
    mom = mu_r * R * M * G
    v0 = 0.1
    s_th = v0**2 / (2 * mom / (M * lev + INERTIA / lev))
    assert abs(s_th - 7 * v0**2 / (10 * mu_r * G)) < 1e-3 * s_th
    dt = 2e-5
    sim = Simulation(contact=Linear(kn=kn, kt=kn, friction=0.5, restitution=0.5,
                                    rolling_stiffness=k_r, rolling_friction=mu_r),
                     gravity=(0.0, 0.0, -G), dt=dt)
    sim.add_particles(x=[[0.0, 0.0, R - d0]], radius=R, density=RHO, v=[[v0, 0.0, 0.0]],
                      omega=[[0.0, v0 / lev, 0.0]])
    sim.add_wall(PlaneWall(point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0)))
    sim.run(int(1.1 * (2 * s_th / v0) / dt))  # the stop takes 2 s / v0
    # at rest, rocking on the spring: speed amplitude <= R θ ω_r, ω_r = sqrt(k_r/(I + m R²))
    assert abs(sim.particles.v[0, 0]) <= R * mom / k_r * math.sqrt(k_r / (INERTIA + M * R**2))
    assert abs(sim.particles.x[0, 0] - s_th) <= R * (1.5 * mom / k_r + 0.5 * v0 / lev * dt)
    assert sim.energy()["dissipated_rolling"] > 0.9 * 0.5 * (M + INERTIA / lev**2) * v0**2


def test_twisting_resistance_stops_a_spinning_sphere():
    """A sphere resting on a plane spins about the normal at ω0: the contact point does not
    slide (ω ∥ n), and the twisting moment capped at M = μ_tw R* f_n (R* = R, f_n = m g)
    decelerates it, I ω̇ = -M: it stops after turning θ = I ω0² / (2M), which its
    orientation (the quaternion's angle about z) shows.

    Tolerances as for rolling: no moment in the first half-kick, then the angle
    θ_c = M/k_tw to reach the cap (an overshoot <= ω0 dt/2 + θ_c/2), and after the stop
    the spring rocks the sphere about its relaxed angle with amplitude <= θ_c (speed
    <= θ_c sqrt(k_tw/I)): |θ - θ_th| <= 3/2 θ_c + ω0 dt/2 (4e-4 of θ).
    """
    kn, mu_tw, k_tw, w0 = 1e5, 0.1, 1.0, 20.0
    d0 = M * G / kn
    mom = mu_tw * R * M * G
    th_th = INERTIA * w0**2 / (2 * mom)
    dt = 2e-5
    sim = Simulation(contact=Linear(kn=kn, kt=kn, friction=0.5, restitution=0.5,
                                    twisting_stiffness=k_tw, twisting_friction=mu_tw),
                     gravity=(0.0, 0.0, -G), dt=dt)
    sim.add_particles(x=[[0.0, 0.0, R - d0]], radius=R, density=RHO, omega=[[0.0, 0.0, w0]])
    sim.add_wall(PlaneWall(point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0)))
    sim.run(int(1.1 * (INERTIA * w0 / mom) / dt))  # the stop takes I ω0 / M
    p = sim.particles
    th_c = mom / k_tw
    assert abs(p.omega[0, 2]) <= th_c * math.sqrt(k_tw / INERTIA)
    q = p.q[0]  # (w, x, y, z): a turn by θ about z is (cos θ/2, 0, 0, sin θ/2)
    assert abs(q[1]) + abs(q[2]) < 1e-12
    assert abs(2.0 * math.atan2(q[3], q[0]) - th_th) <= 1.5 * th_c + 0.5 * w0 * dt
    assert sim.energy()["dissipated_twisting"] > 0.9 * 0.5 * INERTIA * w0**2
    assert sim.energy()["dissipated_friction"] == 0.0


@pytest.fixture(scope="module")
def pile_residuals():
    """|balance(T) - balance(0)| of a pile of 8 spheres dropped into a box, at dt and dt/2."""
    out = []
    rng = np.random.default_rng(11)
    r = R * (1.0 + 0.1 * rng.random(8))
    base = np.array([[i, j, k] for i in range(2) for j in range(2) for k in range(2)], float)
    x = 0.026 * base + 0.002 * rng.random((8, 3)) + [0.012, 0.012, 0.02]  # apart
    v = rng.normal(0.0, 0.2, (8, 3))
    w = rng.normal(0.0, 20.0, (8, 3))
    model = Linear(kn=1e5, friction=0.4, restitution=0.6, rolling_stiffness=1e-3,
                   rolling_friction=0.05, twisting_stiffness=1e-3, twisting_friction=0.05)
    t_end = 0.15
    for dt in (4e-5, 2e-5):
        sim = Simulation(contact=model, gravity=(0.0, 0.0, -G), dt=dt)
        sim.add_particles(x=x, radius=r, density=RHO, v=v, omega=w)
        for point, normal in (((0, 0, 0), (0, 0, 1)), ((0, 0, 0), (1, 0, 0)),
                              ((0, 0, 0), (0, 1, 0)), ((0.06, 0.06, 0), (-1, 0, 0)),
                              ((0.06, 0.06, 0), (0, -1, 0))):
            sim.add_wall(PlaneWall(point=point, normal=normal))
        b0 = sim.energy()["balance"]
        sim.run(int(round(t_end / dt)))
        e = sim.energy()
        out.append((abs(e["balance"] - b0), e))
    m = 4.0 / 3.0 * math.pi * r**3 * RHO
    w_max = math.sqrt(1e5 / (0.5 * m.min()))  # the stiffest two-body normal frequency
    k0 = 0.5 * float(np.sum(m * np.sum(v**2, 1)) + np.sum(0.4 * m * r**2 * np.sum(w**2, 1)))
    return out, w_max, k0


def test_settling_pile_energy_balance_second_order(pile_residuals):
    """The balance kinetic + elastic + dissipated - work of a settling pile (dashpots,
    slip, rolling, twisting, walls, gravity) closes at second order in dt: velocity Verlet
    moves the kinetic energy by the trapezoid of the step's forces up to a telescoping
    O(dt²) term, and every work and dissipation is booked by the trapezoid, so halving dt
    divides the residual by ~4. Over a short run (0.15 s: the impacts on the floor and
    among the spheres, the start of the settling) both runs follow the same sequence of
    contacts, so the leading coefficients agree: a ratio in [3, 5.3] (an order 2 ± 0.4;
    measured 4.4 for 4e-5 -> 2e-5 s, 4.1 for 2e-5 -> 1e-5 s). The residual itself is an
    O((ω dt)²) fraction of the energy that went through the contacts (the initial kinetic
    energy and the work of gravity): (ω dt)² = 0.008 at dt = 2e-5 s, measured 0.15 %."""
    ((r1, e1), (r2, e2)), w_max, k0 = pile_residuals
    for term in ("dissipated_damping", "dissipated_friction", "dissipated_rolling",
                 "dissipated_twisting", "work_gravity"):
        assert e2[term] > 0.0, term
    assert r2 < (w_max * 2e-5) ** 2 * (k0 + e2["work_gravity"])
    assert 3.0 <= r1 / r2 <= 5.3, (r1, r2)
