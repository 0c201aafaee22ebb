"""A glued sample of spheres in uniaxial compression through its peak
(``examples/glued_compression3d.py``, issue 33: "a 3D glued sample can be built, loaded and
broken from Python with every criterion").

One packing of about 300 spheres (compacted once for the module) is bonded with the binder
law and compressed between two frictionless walls with the default criterion (paraboloid)
and with thresholds, elliptic, linear_sum and beam: bonds break, the stress rises and falls,
the modes are named, the energy books close, the elastic slope sits below the affine
(Voigt) estimate of the bond network, the first bond to break is the one the criterion
predicts from the elastic loads, and two threads give the bits of one.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "glued_compression3d.py"
SPHERES = 300
RATE = 1.0  # [1/s]: a wave crosses the 21 mm sample in ~8e-5 s, the peak takes ~5e-3 s
MODES = {"tension", "compression", "shear", "bending", "twist", "mixed"}


def _example():
    spec = importlib.util.spec_from_file_location("glued_compression3d", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


X = _example()


@pytest.fixture(scope="module")
def packing():
    return X.packing(SPHERES, seed=1, threads=1)


@pytest.fixture(scope="module")
def runs(packing):
    """``runs(name, threads)``: the example's run to 0.7 of the peak (cached), with the
    bonds' loads recorded at every row before the first break."""
    done = {}

    def get(name, threads=1):
        if (name, threads) not in done:
            snaps = []
            z = packing.x[:, 2]
            h0 = float((z + packing.radius).max() - (z - packing.radius).min())  # walls'

            def record(sim):
                if not np.any(~sim.bonds.intact):
                    b = sim.bonds
                    h = sim.walls[1].point[2] - sim.walls[0].point[2]
                    snaps.append((1.0 - h / h0, b.fn.copy(), b.ft.copy(), b.mb.copy(),
                                  b.mt.copy()))

            res = X.run(name, pk=packing, rate=RATE, threads=threads, callback=record)
            res["snapshots"], res["packing"] = snaps, packing
            done[name, threads] = res
        return done[name, threads]

    return get


def test_every_criterion_name_builds_a_bonded_sample(packing):
    """Every name of the command line gives its criterion and a bonded sample (the
    Beam's strengths per bond from its radii); an unknown name is refused."""
    kinds = set()
    for name in X.CRITERIA:
        sim = X.sample(packing, name, threads=1)
        assert len(sim.bonds) > 2 * sim.particles.n  # a coordination above 4
        kinds.add(type(X.criterion(name)).__name__)
    assert len(kinds) == 6
    with pytest.raises(Exception, match="expected one of"):
        X.criterion("mohr")


@pytest.mark.parametrize("name", ["paraboloid", "thresholds", "elliptic", "linear_sum",
                                  "beam"])
def test_the_sample_goes_through_its_peak(runs, name):
    """Bonds break with named modes, the stress rises and falls, the test is quasi-static
    and the energy books close."""
    res = runs(name)
    c = res["curve"]
    s, eps = c["axial_stress_Pa"], c["axial_strain"]
    peak, k = res["peak_stress_Pa"], int(np.argmax(c["axial_stress_Pa"]))
    sim = res["sim"]
    # bonds break, every break has a 3D mode name, the books agree with the log
    br = sim.breaks
    n_broken = int(np.sum(~sim.bonds.intact))
    assert n_broken > 0.05 * len(sim.bonds)
    assert set(br["mode"]) <= MODES and len(br["bond"]) == n_broken
    assert sum(sim.bonds.counts_by_mode().values()) == n_broken
    # the stress rises, linearly while the bonds are elastic (half the stress at half the
    # peak strain, up to the ramp, ~5 % of the peak strain, and the breaks before the peak,
    # which bend the curve down: 0.49-0.54 measured), then falls below 0.7 of the peak
    # within half the peak strain more (a brittle sample)
    assert 0 < k < len(s) - 1 and peak == s[k] > 0.0
    half = np.interp(0.5 * eps[k], eps, s) / peak
    assert 0.45 < half < 0.65
    assert s[-1] < 0.7 * peak and eps[-1] < 1.5 * eps[k]
    # quasi-static while the bonds are intact, after the ramp of the wall speed: the top
    # wall, the bottom wall and the Love–Weber stress of the sample (bonds included) agree
    # within the impedance stress ρ c v (what a sudden start of the wall would ring with;
    # the forces on the two walls differ by the rate of change of the momentum, nil at a
    # constant speed but for that ringing; the smooth ramp over 1e-3 s, ~6 periods 2H/c,
    # leaves 0.24 of it at the bottom wall, 0.13 in Love–Weber, measured; a ramp over
    # 4e-4 s left 1.1), with ρ the bulk density of the sample and c = sqrt(E/ρ) the bar
    # wave speed of its measured modulus E (~270 m/s); Love–Weber, a volume average, lies
    # between the two walls (its contact points half a wall overlap, ~1e-3 R, off them)
    w, bal = c["work_walls_J"], c["energy_balance_J"]
    elastic = c["broken_bonds"] == 0
    steady = elastic & (c["time_s"] > res["ramp_time"])
    assert steady.sum() > 10
    rho = X.DENSITY * np.sum(4.0 / 3.0 * math.pi * sim.particles.radius**3) / (
        X.cross_section(res["packing"]) * res["height0"])
    impedance = rho * math.sqrt(_slope(c, peak) / rho) * res["wall_speed"]
    assert 0.001 * peak < impedance < 0.05 * peak  # a quasi-static test: small
    for other in ("bottom_stress_Pa", "love_weber_stress_Pa"):
        assert np.max(np.abs(c[other][steady] - s[steady])) < impedance, other
    # the energy books (kinetic + elastic + dissipated - work of the walls) close: while
    # the bonds are intact the error of velocity Verlet is O((ω dt)²): at most 8e-8 of the
    # work measured (~4 times less at dt/2); the breaks add a first-order error (a break
    # and the hand-over to the contact act at the end of a step: 0.9e-3 to 1.9e-3
    # measured, halved at dt/2). A book left out would be far above both bounds: at the end
    # the breaks' release is 12-18 % of the walls' work and the bond dashpots 9-11 %
    assert np.max(np.abs(bal[elastic])) < 1e-6 * w[elastic][-1]
    assert np.max(np.abs(bal[~elastic] / w[~elastic])) < 1e-2
    e = res["energy"]
    assert e["released_bond_breaks"] > 0.03 * e["work_walls"]
    assert e["dissipated_bond_damping"] > 0.0


def _slope(c, peak):
    """The least-squares slope [Pa] of the curve ``c`` between 0.2 and 0.6 of the ``peak``
    [Pa] while no bond is broken."""
    s, eps = c["axial_stress_Pa"], c["axial_strain"]
    fit = (c["broken_bonds"] == 0) & (s > 0.2 * peak) & (s < 0.6 * peak)
    assert fit.sum() > 5
    return np.polyfit(eps[fit], s[fit], 1)[0]


def _affine_young(sim, volume):
    """The Voigt (affine) Young's modulus [Pa] of the bond network along z: every bond
    stretched by d n·εn and sheared by d (1 - nnᵀ)εn with the particles unrotated, so
    σ = C:ε with C_ijkl = 1/V Σ d² [(k_n - k_t) n_i n_j n_k n_l + k_t n_i n_k δ_jl]
    (symmetrised), E_z = 1/S_zzzz, S = C⁻¹; k_n = E π r_b²/L, k_t = G k_n/E of the binder
    bridge (r_b = λ min(r1, r2), L = r1 + r2, G = E/(2(1+ν))), V [m³] between the walls."""
    p, b = sim.particles, sim.bonds
    r1, r2 = p.radius[b.i], p.radius[b.j]
    dx = p.x[b.j] - p.x[b.i]
    d = np.linalg.norm(dx, axis=1)
    n = dx / d[:, None]
    kn = X.YOUNG * math.pi * (X.WIDTH_RATIO * np.minimum(r1, r2)) ** 2 / (r1 + r2)
    kt = kn / (2.0 * (1.0 + X.POISSON))
    C = (np.einsum("b,bi,bj,bk,bl->ijkl", d**2 * (kn - kt), n, n, n, n)
         + np.einsum("b,bi,bk,jl->ijkl", d**2 * kt, n, n, np.eye(3))) / volume
    C = 0.25 * (C + C.transpose(1, 0, 2, 3) + C.transpose(0, 1, 3, 2)
                + C.transpose(1, 0, 3, 2))
    pairs = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]
    w = [1.0, 1.0, 1.0, math.sqrt(2.0), math.sqrt(2.0), math.sqrt(2.0)]  # Mandel notation
    mandel = np.array([[C[a][bb] * w[i] * w[j] for j, bb in enumerate(pairs)]
                       for i, a in enumerate(pairs)])
    return 1.0 / np.linalg.inv(mandel)[2, 2]


def test_the_elastic_slope_is_below_the_affine_estimate_of_the_bonds(runs, packing):
    """The slope of the stress-strain curve before any break against the affine (Voigt)
    estimate of the bonds: an upper bound (the affine displacement field, particles
    unrotated, is admissible with free sides and frictionless walls: the energy of the
    equilibrium field is lower, so is the modulus; up to the wall contacts' layer, r/H ~
    5 %: 1.05). The non-affine relaxation of a bonded packing at a coordination of ~5 with
    k_t/k_n = 0.4 lowers it by some tens of percent (0.76 measured): half is the generous
    lower limit. A wrong bridge (its diameter for its radius: 4 k_n) would fail either."""
    res = runs(X.DEFAULT_CRITERION)
    c = res["curve"]
    sim0 = X.sample(packing, X.DEFAULT_CRITERION, threads=1)  # the bonds at bonding
    e_affine = _affine_young(sim0, X.cross_section(packing) * res["height0"])
    slope = _slope(c, res["peak_stress_Pa"])
    assert 0.5 * e_affine < slope < 1.05 * e_affine, (slope, e_affine)


def _kappa(name, crit, N, T, Mb, Mt, rmin):
    """κ of the issue's formulas (N tension-positive [N]; T = |T|, Mb = |M_b| [N], [N m];
    Mt the signed twist [N m]); ``rmin`` the smaller radius of each bond (Beam) [m]."""
    if name == "paraboloid":
        return ((T / crit.ft_c) ** 2 + (Mb / crit.m_c) ** 2 + (Mt / crit.mt_c) ** 2
                + N / crit.fn_c - 1.0)
    if name == "linear_sum":  # the classic LAMMPS form: the radial force clamped at 0
        return (np.maximum(N, 0.0) / crit.fn_c + T / crit.ft_c + Mb / crit.m_c
                + np.abs(Mt) / crit.mt_c - 1.0)
    if name == "thresholds":
        tn = np.where(N >= 0.0, N / crit.fn_c, -N / crit.fc_c)
        return np.maximum.reduce([tn, T / crit.ft_c, Mb / crit.m_c,
                                  np.abs(Mt) / crit.mt_c]) - 1.0
    if name == "elliptic":
        tn = np.where(N >= 0.0, N / crit.fn_c, N / crit.fc_c)
        return tn**2 + (T / crit.ft_c) ** 2 + (Mb / crit.m_c) ** 2 + (Mt / crit.mt_c) ** 2 - 1
    # beam (PFC's parallel bond): σ = N/A + β̄|M_b| r_b/I against σ_c, τ = |T|/A +
    # β̄|M_t| r_b/J against c - (N/A) tanφ (N tension-positive: compression strengthens)
    rb = crit.radius_ratio * rmin
    area, inertia = math.pi * rb**2, math.pi * rb**4 / 4.0
    sigma = N / area + crit.moment_factor * Mb * rb / inertia
    tau = T / area + crit.moment_factor * np.abs(Mt) * rb / (2.0 * inertia)
    tau_c = crit.cohesion - N / area * math.tan(math.radians(crit.friction_angle))
    return np.maximum(sigma / crit.tensile_strength - 1.0,
                      np.where(tau_c > 0.0, tau / np.where(tau_c > 0.0, tau_c, 1.0) - 1.0,
                               1.0))


@pytest.mark.parametrize("name", ["paraboloid", "linear_sum", "beam"])
def test_the_first_break_is_where_the_elastic_loads_meet_the_criterion(runs, name):
    """Before the first break the sample is linear elastic and quasi-static: each bond's
    loads (N, T, M_b, M_t) grow linearly with the strain (the dashpots add a constant
    offset at a constant rate, ~1e-3 of the loads; the geometric nonlinearity is O(ε),
    0.3 %). Extrapolated linearly from two rows before any break (at half the strain of
    the last intact row, and that row: the early rows still carry the ringing of the
    start, a few % of their loads), the issue's formula of the criterion on these loads
    gives the strain of the first break and its bond: within 1 % of the strain at which the
    run broke it (the wall moves at a constant speed after its ramp: ε = ε̇ (t - t_r/2);
    0.1 % measured), the same bond. A criterion coded with another formula, or loads
    reported in another convention, break another bond or at another strain."""
    res = runs(name)
    sim, snaps = res["sim"], res["snapshots"]
    (ea, *la), (eb, *lb) = snaps[len(snaps) // 2], snaps[-1]
    assert eb > 1.5 * ea
    crit = X.criterion(name)
    rmin = np.minimum(sim.particles.radius[sim.bonds.i], sim.particles.radius[sim.bonds.j])
    grid = np.linspace(eb, 2.0 * res["strain_at_peak"], 4001)
    first = np.full(len(rmin), np.inf)
    for e in grid[::-1]:  # the smallest grid strain where each bond's κ >= 0
        f = (e - ea) / (eb - ea)
        N, T, Mb, Mt = (a + f * (b - a) for a, b in zip(la, lb, strict=True))
        k = _kappa(name, crit, N, np.linalg.norm(T, axis=1), np.linalg.norm(Mb, axis=1),
                   Mt, rmin)
        first[k >= 0.0] = e
    br = sim.breaks
    strain_first = RATE * (float(br["time"][0]) - 0.5 * res["ramp_time"])
    assert abs(first.min() / strain_first - 1.0) < 0.01, (first.min(), strain_first)
    # the bond that broke first is the one predicted (the next candidates are 3-12 % later)
    assert first[int(br["bond"][0])] == first.min()


def test_one_and_two_threads_give_the_same_bits(runs):
    """The run through the peak (breaks, hand-overs, rebuilds) with two threads: the curve,
    the break log and the final state are bitwise those of one thread."""
    one, two = runs(X.DEFAULT_CRITERION, 1), runs(X.DEFAULT_CRITERION, 2)
    for col in X.COLUMNS:
        assert np.array_equal(one["curve"][col], two["curve"][col]), col
    b1, b2 = one["sim"].breaks, two["sim"].breaks
    for key in ("step", "bond", "fn", "ft", "mb", "mt"):
        assert np.array_equal(b1[key], b2[key]), key
    assert np.array_equal(one["sim"].particles.x, two["sim"].particles.x)
    assert one["energy"] == two["energy"]


def test_the_curve_is_written_atomically(runs, tmp_path):
    """The CSV holds every column and row of the curve, and no temporary file is left."""
    res = runs(X.DEFAULT_CRITERION)
    path = X.write_csv(tmp_path / "curve.csv", res["curve"])
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert path.read_text().splitlines()[0] == ",".join(X.COLUMNS)
    assert data.shape == (len(res["curve"]["step"]), len(X.COLUMNS))
    np.testing.assert_allclose(data[:, 3], res["curve"]["axial_stress_Pa"], rtol=1e-9)
    assert [f.name for f in tmp_path.iterdir()] == ["curve.csv"]
