"""3D measures against closed forms: the volumes of spheres cut by a box or a cylinder (caps,
octants, the coaxial cylinder), the simple cubic porosity 1 - π/6, the Love–Weber stress of
a static cubic lattice squeezed by six walls (the wall loads exactly, with the half-overlap
offset of the wall contact points), its coordination numbers, the unbalanced-force ratio of
a loaded sphere, and the invariants of a stress tensor."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem import BondemInputError
from bondem.measure import inertial_number as inertial_number_2d
from bondem.spheres import PlaneWall, Simulation
from bondem.spheres import measure as M

R = 1e-3
KN = 1e4
V1 = 4.0 / 3.0 * math.pi  # volume of the unit sphere
ROUND_OFF = 1e-12  # the slice quadrature converges to round-off (measure_volume's doc)


def _columns(a: float, dist: float) -> float:
    """Volume of the unit sphere centred at distance ``dist`` from the axis of an infinite
    cylinder of radius ``a``: ∫ t dt ∫ dφ 2 sqrt(1 - ρ²) over the cylinder's cross-section
    in polar coordinates about its axis, ρ the column's distance to the sphere's centre."""
    from scipy import integrate

    def ring(t):
        c = (t * t + dist * dist - 1) / (2 * t * dist) if t > 0 else 2.0
        if c >= 1:
            return 0.0
        phi = math.acos(max(-1.0, c))
        return 2 * integrate.quad(
            lambda p: 2 * math.sqrt(max(0.0, 1 - (t * t + dist * dist - 2 * t * dist
                                                   * math.cos(p)))),
            0, phi, epsabs=1e-13, epsrel=1e-13, limit=200)[0]

    return integrate.quad(lambda t: t * ring(t), max(0.0, dist - 1), min(a, dist + 1),
                          epsabs=1e-13, epsrel=1e-13, limit=200)[0]


def test_volumes_of_cut_spheres_match_the_closed_forms():
    big = (-3, 3, -3, 3, -3, 3)
    assert M.sphere_volume_in_box([[0, 0, 0]], 1.0, big)[0] == V1  # inside: not sliced
    for h in (0.2, 1.0, 1.7):  # a cap of height h: π h² (3 - h)/3 for R = 1
        v = M.sphere_volume_in_box([[0, 0, 0]], 1.0, (-3, 3, -3, 3, -3, -1 + h))[0]
        assert v == pytest.approx(math.pi * h * h * (3 - h) / 3, rel=ROUND_OFF)
        v = M.sphere_volume_in_box([[0, 0, 0]], 1.0, (-1 + h, 3, -3, 3, -3, 3))[0]
        assert v == pytest.approx(V1 - math.pi * h * h * (3 - h) / 3, rel=ROUND_OFF)
    # a sphere centred on a corner, an edge, a face: 1/8, 1/4, 1/2 of it
    for box, part in (((0, 3, 0, 3, 0, 3), 8), ((0, 3, 0, 3, -3, 3), 4), ((0, 3, -3, 3, -3, 3), 2)):
        assert M.sphere_volume_in_box([[0, 0, 0]], 1.0, box)[0] == pytest.approx(
            V1 / part, rel=ROUND_OFF)
    # the 8 boxes around any point partition the sphere (each piece has a corner inside)
    for p in ([0.3, -0.45, 0.2], [0.9, 0.7, -0.1], [-0.05, 0.6, 0.65]):
        parts = [M.sphere_volume_in_box([[0, 0, 0]], 1.0, (*bx, *by, *bz))[0]
                 for bx in ((-3, p[0]), (p[0], 3)) for by in ((-3, p[1]), (p[1], 3))
                 for bz in ((-3, p[2]), (p[2], 3))]
        assert sum(parts) == pytest.approx(V1, rel=ROUND_OFF)
    # a coaxial cylinder of radius a < R: 4π/3 (R³ - (R² - a²)^(3/2)) (sphere less the
    # napkin ring); wide: the sphere, its cap by the top plane
    for a in (0.3, 0.8, 0.999):
        v = M.sphere_volume_in_cylinder([[0, 0, 0]], 1.0, a, -3, 3)[0]
        assert v == pytest.approx(V1 * (1 - (1 - a * a) ** 1.5), rel=ROUND_OFF)
    v = M.sphere_volume_in_cylinder([[0.5, 0.2, 0.0]], 1.0, 2.0, -3.0, 0.4)[0]
    assert v == pytest.approx(V1 - math.pi * 0.6**2 * (3 - 0.6) / 3, rel=ROUND_OFF)
    # off the axis, against the integral over vertical columns instead of horizontal
    # slices (scipy's adaptive quadrature, 1e-13 asked: 1e-10 allowed)
    for a, dist in ((3.0, 2.5), (1.5, 0.8), (0.7, 0.9)):
        v = M.sphere_volume_in_cylinder([[dist, 0, 0]], 1.0, a, -3, 3)[0]
        assert v == pytest.approx(_columns(a, dist), rel=1e-10)
    with pytest.raises(BondemInputError, match="box"):
        M.sphere_volume_in_box([[0, 0, 0]], 1.0, (0, 1, 0, 1, 1, 0))


def test_simple_cubic_porosity_is_one_minus_pi_over_six():
    n = 4
    g = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    box = (0.0, 2 * R * n) * 3
    box = (box[0], box[1], box[0], box[1], box[0], box[1])
    sim = Simulation(bondem.contact.Linear(kn=KN))
    sim.add_particles(g * 2 * R + R, R, density=2500.0)
    assert M.porosity(sim, box) == pytest.approx(1 - math.pi / 6, rel=ROUND_OFF)
    assert M.porosity(sim) == pytest.approx(1 - math.pi / 6, rel=ROUND_OFF)  # bounding box
    # shifted by half a cell, spheres are cut by every face: the pieces add up the same
    shifted = Simulation(bondem.contact.Linear(kn=KN))
    shifted.add_particles(g * 2 * R, R, density=2500.0)
    b = (R, R + 2 * R * (n - 1))
    assert M.porosity(shifted, (*b, *b, *b)) == pytest.approx(1 - math.pi / 6, rel=ROUND_OFF)
    one = Simulation(bondem.contact.Linear(kn=KN))
    one.add_particles([[0.1 * R, 0.0, 0.0]], R, density=2500.0)
    # a sphere inside a cylinder of radius 2R, height 4R: 1 - (4/3 R³)/(4 R² · 4R)
    assert M.cylinder_porosity(one, 2 * R, -2 * R, 2 * R) == pytest.approx(
        1 - (4 / 3) / 16, rel=ROUND_OFF)


def squeezed_lattice(n=3, overlaps=(1e-5, 2e-5, 3e-5)) -> tuple[Simulation, np.ndarray]:
    """An n³ cubic lattice whose neighbours along axis a overlap δ_a, between six walls that
    overlap the outer spheres by δ_a too: every sphere is in equilibrium (each axis carries
    k_n δ_a through its columns). Returns the simulation and the wall spacings L_a."""
    d = np.array(overlaps)
    g = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    sim = Simulation(bondem.contact.Linear(kn=KN, friction=0.3, damping_ratio=0.2))
    sim.add_particles(g * (2 * R - d), R, density=2500.0)
    lo, hi = -(R - d), (n - 1) * (2 * R - d) + (R - d)
    for a in range(3):
        e = np.eye(3)[a]
        sim.add_wall(PlaneWall(e * lo[a], e))
        sim.add_wall(PlaneWall(e * hi[a], -e))
    sim.compute_forces()
    return sim, hi - lo


def test_love_weber_stress_of_a_squeezed_lattice():
    n, d = 3, np.array([1e-5, 2e-5, 3e-5])
    sim, L = squeezed_lattice(n, d)
    for a in range(3):  # the engine's walls carry n² columns of k_n δ_a each
        assert sim.walls[2 * a].force[a] == pytest.approx(-n * n * KN * d[a], rel=1e-12)
    vol = float(np.prod(L))
    s = M.stress(sim, volume=vol)
    # wall pressure P_a = n² k_n δ_a / (L_b L_c); Love–Weber per column of axis a: (n - 1)
    # pairs of branch 2R - δ_a and two wall contacts of lever R - δ_a/2, i.e. the column's
    # load times n (2R - δ_a) = L_a + δ_a (the wall contact points lie δ_a/2 behind the
    # walls): σ_aa = -P_a (1 + δ_a/L_a) exactly; no shear (every force along an axis)
    pw = n * n * KN * d / (vol / L)
    expected = -pw * (1 + d / L)
    assert np.diag(s) == pytest.approx(expected, rel=1e-12)
    assert np.abs(s - np.diag(np.diag(s))).max() <= 1e-12 * pw.max()
    inv = M.stress_invariants(s)
    assert inv["pressure"] == pytest.approx(-expected.mean(), rel=1e-12)
    assert inv["principal"] == pytest.approx(np.sort(expected), rel=1e-12)
    dev = expected - expected.mean()
    assert inv["q"] == pytest.approx(math.sqrt(1.5 * np.sum(dev**2)), rel=1e-9)
    assert M.unbalanced_force_ratio(sim) < 1e-12  # static: forces balance to round-off
    # the bounding-box default volume: the lattice's outer surfaces, (L_a + 2 δ_a)
    assert M.stress(sim) == pytest.approx(s * vol / np.prod(L + 2 * d), rel=1e-12)


def test_coordination_of_the_cubic_lattice():
    n = 3
    sim, _ = squeezed_lattice(n)
    c = M.coordination_number(sim)
    # 3 n² (n - 1) contacts: mean 6 (n - 1)/n = 4; walls: 6 faces of n² spheres
    assert (c["contacts"], c["wall_contacts"], c["particles"]) == (54, 54, 27)
    assert c["mean"] == 4.0
    # rattlers (< 4 contacts): the 8 corners (3); the others: 12 edges (4), 6 faces (5),
    # the centre (6): (12·4 + 6·5 + 6)/19
    assert c["rattlers"] == 8 and c["mechanical"] == pytest.approx(84 / 19, rel=1e-15)
    # removed repeatedly, the corners take the edges, then the faces and the centre along
    it = M.coordination_number(sim, iterate=True)
    assert math.isnan(it["mechanical"]) and it["rattlers"] == 27
    assert M.coordination_number(sim, min_contacts=2)["mechanical"] == 4.0  # the 2D rule
    assert np.bincount(c["per_particle"]).tolist() == [0, 0, 0, 8, 12, 6, 1]


def test_unbalanced_force_ratio_of_a_loaded_sphere():
    delta, f_ext = 1e-5, 0.03  # the floor pushes k_n δ = 0.1 N, the load pulls 0.03 N
    sim = Simulation(bondem.contact.Linear(kn=KN))
    sim.add_particles([[0.0, 0.0, R - delta]], R, density=2500.0)
    sim.add_wall(PlaneWall((0, 0, 0), (0, 0, 1)))
    sim.particles.ext_force[0] = (0.0, 0.0, -f_ext)
    sim.compute_forces()
    # one free sphere, one contact: |k_n δ - F| / (k_n δ)
    assert M.unbalanced_force_ratio(sim) == pytest.approx(
        abs(KN * delta - f_ext) / (KN * delta), rel=1e-12)
    sim.fix([0])
    sim.compute_forces()
    assert math.isnan(M.unbalanced_force_ratio(sim))  # no free sphere
    sim.particles.x[0, 2] += 1e-6  # the state changed: the forces are not current
    with pytest.raises(BondemInputError, match="compute_forces"):
        M.stress(sim)


def test_inertial_number_is_the_shared_one():
    assert M.inertial_number is inertial_number_2d
    # I = |ε̇| d sqrt(ρ/P)
    assert M.inertial_number(-1e-2, 2e-3, 2500.0, 1e4) == pytest.approx(1e-2 * 2e-3 * 0.5)
