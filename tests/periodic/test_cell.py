"""The periodic cell (issue 16 a): pairs and bonds across the boundary, the search, the SLLOD
formulation (momentum), the affine elasticity of a bonded lattice, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem import bonds
from bondem.contact import Linear
from bondem.periodic_cell.cell import expm2
from bondem.state import digest
from bondem.validation import BondemInputError

R = 1e-3  # disk radius [m]
KN, KT, KR = 1e6, 4e5, 0.05  # bond stiffnesses [N/m], [N/m], [N m/rad]
SIDE = 20 * R  # cell side [m] (at least 3 x (2R + skin) = 6.75 R)
EPS_POS = np.finfo(float).eps * SIDE  # the rounding of one coordinate near the far side


def _sim(x, v=None, theta=None, kn_contact=2e6):
    sim = bondem.Simulation(Linear(kn=kn_contact, kt=0.8e6, friction=0.5), threads=1)
    sim.add_particles(np.asarray(x, float), R, density=2500.0, v=v, theta=theta)
    sim.set_cell([[SIDE, 0.0], [0.0, SIDE]])
    return sim


CRITERIA = {
    "tension": lambda s: bonds.TensionOnly(fn_c=s * 1.2),
    "thresholds": lambda s: bonds.Thresholds(fn_c=s * 1.2, ft_c=s, m_c=s * R),
    "elliptic": lambda s: bonds.Elliptic(fn_c=s * 2.0, ft_c=s * 2.0, m_c=s * R * 2.0),
    "paraboloid": lambda s: bonds.Paraboloid(fn_c=s * 3.0, ft_c=s * 2.0, m_c=s * R * 2.0),
}


def _pair(at, criterion):
    """A bonded pair: particle 0 at ``at``, particle 1 at 2R along 30°, wrapped."""
    e = np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    x = np.array([at, np.asarray(at) + 2 * R * e]) % SIDE
    sim = _sim(x)
    sim.bond([[0, 1]], bonds.BondModel(bonds.LinearElastic(KN, KT, KR), criterion))
    return sim, e


def _load(sim, e, scale):
    """Stretch, shear and bend the pair by ``scale`` (the same for any position)."""
    t = np.array([-e[1], e[0]])
    sim.particles.x[1] = (sim.particles.x[1] + scale * (1e-6 * e + 0.7e-6 * t))
    sim.particles.theta[:] = scale * np.array([3e-4, -1e-4])


@pytest.mark.parametrize("name", sorted(CRITERIA))
def test_a_pair_across_the_corner_acts_as_the_same_pair_inside(name):
    """Particle 1 of the straddling pair is wrapped to the other corner of the cell: its
    forces must be those of the pair placed in the middle, to a few roundings of a
    coordinate near the far side times the stiffness, below the strength, at the break
    (same mode) and after it (the contact that takes over, pushed into overlap)."""
    strength = KN * 1e-6  # [N] of the order of the loads at scale 1
    sims = [_pair(at, CRITERIA[name](strength)) for at in
            ((SIDE - 0.4 * R, SIDE - 0.3 * R), (0.5 * SIDE, 0.5 * SIDE))]
    tol_f = 64 * EPS_POS * max(KN, 2e6)  # 64 roundings x the stiffest spring [N]
    for scale, failure in ((0.5, False), (5.0, True)):
        for sim, e in sims:
            _load(sim, e, scale)
            sim.compute_forces(failure=failure)
        (a, _), (b, _) = sims
        pa, pb = a.particles, b.particles
        # a real load; once broken, the stretched pair is apart: no force at all
        assert np.abs(pa.force).max() > 1e3 * tol_f if not failure else (
            np.abs(pa.force).max() == 0.0)
        np.testing.assert_allclose(pa.force, pb.force, rtol=0, atol=tol_f)
        np.testing.assert_allclose(pa.torque, pb.torque, rtol=0, atol=tol_f * 2 * R)
        assert a.bonds.intact.tolist() == b.bonds.intact.tolist() == [not failure]
    assert a.breaks["mode"].tolist() == b.breaks["mode"].tolist()
    for sim, e in sims:  # broken: push the disks into overlap, the contact law acts
        sim.particles.x[1] -= 1e-5 * e
        sim.compute_forces()
    (a, _), (b, _) = sims
    assert np.abs(a.particles.force).max() > 1e3 * tol_f
    np.testing.assert_allclose(a.particles.force, b.particles.force, rtol=0, atol=tol_f)
    np.testing.assert_allclose(a.particles.torque, b.particles.torque, rtol=0,
                               atol=tol_f * 2 * R)


def test_a_moving_pair_across_the_boundary_follows_the_same_path_as_inside():
    """Dynamics with a dashpot and a sheared cell: the straddling pair's relative motion
    is the interior pair's, to 1e-9 of its amplitude over 2000 steps (the roundings of the
    positions differ; the motion is a smooth oscillation that does not amplify them)."""
    model = bonds.BondModel(bonds.LinearElastic(KN, KT, KR, damping_ratio=0.05), None)
    out = []
    e = np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    for at in ((SIDE - 0.4 * R, SIDE - 0.3 * R), (0.5 * SIDE, 0.5 * SIDE)):
        sim = _sim(np.array([at, np.asarray(at) + 2 * R * e]) % SIDE,
                   v=[[0.0, 0.0], [0.02, -0.01]])
        sim.bond([[0, 1]], model)
        sim.cell.velocity_gradient = [[0.0, 3.0], [0.0, 0.0]]
        sim.run(2000)
        d = sim.cell.minimum_image(sim.particles.x[1] - sim.particles.x[0])[0]
        out.append((d, sim.particles.v[1] - sim.particles.v[0], sim.particles.omega.copy()))
    (d1, v1, w1), (d2, v2, w2) = out
    assert np.abs(d1 - d2).max() <= 1e-9 * 2 * R
    assert np.abs(v1 - v2).max() <= 1e-9 * 0.02
    assert np.abs(w1 - w2).max() <= 1e-9 * 0.02 / R


def _gas(n_side=12, shear=5.0, seed=3):
    """A dense frictional gas, n_side² disks on a jittered grid in a square cell."""
    rng = np.random.default_rng(seed)
    side = n_side * 2.4 * R
    g = (np.arange(n_side) + 0.5) * side / n_side
    x = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2) + rng.normal(0, 0.05 * R, (n_side**2, 2))
    sim = bondem.Simulation(Linear(kn=2e5, kt=1e5, friction=0.4), threads=1)
    sim.add_particles(x, R * rng.uniform(0.8, 1.0, len(x)), density=2500.0,
                      v=rng.normal(0, 0.1, (len(x), 2)), omega=rng.normal(0, 50, len(x)))
    sim.set_cell([[side, 0.0], [0.0, side]], velocity_gradient=[[0.0, shear], [0.0, 0.0]])
    return sim


def test_fluctuating_momentum_decays_as_exp_minus_lt():
    """SLLOD: dP/dt = -L P with the forces summing to zero; the half kicks apply the exact
    flow exp(-L dt/2), so P(t) = exp(-L t) P(0) to round-off (a sum of n momenta: 1e-12 of
    Σ|m v|), here for a compressed and sheared cell (L not normal)."""
    sim = _gas(shear=0.0)
    lg = np.array([[-2.0, 40.0], [3.0, -1.0]])
    sim.cell.velocity_gradient = lg
    p = sim.particles
    p0 = (p.mass[:, None] * p.v).sum(0)
    scale = float(np.sum(p.mass * np.hypot(*p.v.T)))
    sim.run(3000)
    predicted = expm2(-lg * sim.time) @ p0
    assert np.abs(predicted - p0).max() > 1e-3 * scale  # the decay is visible
    assert np.abs((p.mass[:, None] * p.v).sum(0) - predicted).max() <= 1e-12 * scale


def _brute_pairs(x, r, h, gap):
    """All pairs (i < j) closer than r_i + r_j + gap through any of the 9 images."""
    out = set()
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            for sx in (-1, 0, 1):
                for sy in (-1, 0, 1):
                    d = x[i] - x[j] - h @ np.array([sx, sy])
                    if np.hypot(*d) < r[i] + r[j] + gap:
                        out.add((i, j))
    return out


@pytest.mark.parametrize("tilt", [0.0, 0.37, 0.62])
def test_the_periodic_list_holds_every_pair_once(tilt):
    """The list of a sheared cell (a tilt beyond 1/2 is remapped at the rebuild) holds
    exactly the pairs within reach through some image, each once."""
    sim = _gas(n_side=9, shear=0.0)
    sim.cell.deform([[1.0, tilt], [0.0, 1.0]])
    sim.compute_forces()
    listed = [tuple(p) for p in sim.listed_pairs()]
    assert len(listed) == len(set(listed))
    h = sim.cell.h
    assert abs(h[0, 1]) <= 0.5 * h[0, 0] + 1e-12
    assert sim.cell.remaps == (1 if tilt > 0.5 else 0)
    p = sim.particles
    assert set(listed) == _brute_pairs(sim.cell.wrap(p.x), p.radius, h, sim.skin)


def _lattice(n=8, m=8, kr=KR):
    """A bonded triangular lattice of touching disks (spacing d = 2R) filling the cell."""
    d = 2 * R
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    x = np.column_stack([((i + 0.5 * (j % 2)) * d + 0.25 * d).ravel(),
                         (j * d * math.sqrt(3) / 2 + 0.25 * d).ravel()])
    sim = bondem.Simulation(Linear(kn=KN, kt=KT, friction=0.3), threads=1)
    sim.add_particles(x, R, density=2500.0)
    sim.set_cell([[n * d, 0.0], [0.0, m * d * math.sqrt(3) / 2]])
    nb = len(sim.bond_touching(bonds.BondModel(bonds.LinearElastic(KN, KT, kr), None)))
    assert nb == 3 * sim.particles.n  # six neighbours each, across the boundary too
    return sim


def _lattice_stress(eps):
    """Affine lattice sum (Kruyt & Rothenburg's micromechanics, the triangular lattice):
    a bond along e (d = 2R, particles not turning) carries N = kn d e·ε·e along e and
    T = kt d e⊥·ε·e along e⊥, so σ = 1/(A_p t) Σ_{e at 0°, 60°, 120°} d (N e + T e⊥) ⊗ e,
    A_p = √3/2 d² per particle, t = 1 m; i.e. 2D bulk modulus K = √3/2 kn and shear
    modulus G = √3/4 (kn + kt) (checked in the test)."""
    d = 2 * R
    s = np.zeros((2, 2))
    for a in (0.0, math.pi / 3, 2 * math.pi / 3):
        e = np.array([math.cos(a), math.sin(a)])
        ep = np.array([-e[1], e[0]])
        s += d * np.outer(KN * d * (e @ eps @ e) * e + KT * d * (ep @ eps @ e) * ep, e)
    return s / (math.sqrt(3) / 2 * d * d)


@pytest.mark.parametrize("case", ["isotropic", "pure_shear", "simple_shear"])
def test_affine_lattice_stress_is_the_lattice_elasticity(case):
    """At a strain of 1e-6 the cell's static stress is the lattice sum to 1e-5 relative
    (finite-strain terms are O(1e-6)); in simple shear the particles turn with the spin
    -γ/2, and the symmetric part is compared with that of sym(ε)."""
    g = 1e-6
    grad = {"isotropic": [[g, 0.0], [0.0, g]], "pure_shear": [[g, 0.0], [0.0, -g]],
            "simple_shear": [[0.0, g], [0.0, 0.0]]}[case]
    grad = np.array(grad)
    sim = _lattice()
    sim.compute_forces()
    assert np.abs(sim.cell.stress()["static"]).max() < 1e-6 * KN  # the reference is free
    sim.cell.deform(np.eye(2) + grad)
    if case == "simple_shear":
        sim.particles.theta[:] -= 0.5 * g
    sim.compute_forces()
    s = sim.cell.stress()
    eps = 0.5 * (grad + grad.T)
    want = _lattice_stress(eps)
    got = 0.5 * (s["static"] + s["static"].T)
    assert np.abs(got - want).max() <= 1e-5 * np.abs(want).max()
    k2d, g2d = math.sqrt(3) / 2 * KN, math.sqrt(3) / 4 * (KN + KT)
    if case == "isotropic":
        assert want[0, 0] == pytest.approx(2 * k2d * g, rel=1e-12)
    else:
        assert np.abs(want - 2 * g2d * eps).max() <= 1e-12 * np.abs(want).max()
    assert np.abs(s["bonds"] - s["static"]).max() == 0.0  # no contact touches


def test_the_energy_of_a_sheared_lattice_balances_the_boundary_work():
    """An undamped bonded lattice sheared and compressed by the cell: kinetic + bond
    energy = the cell's work (no dissipation), to 1e-4 of that work (the trapezoid of
    the affine work and Verlet's kicks are second order; dt is 0.1 of the critical step)."""
    sim = _lattice()
    sim.dt = 0.1 * sim.critical_dt()
    sim.cell.velocity_gradient = [[-0.5, 4.0], [0.0, 0.2]]
    sim.particles.v[:] = np.random.default_rng(1).normal(0, 1e-3, (sim.particles.n, 2))
    sim.compute_forces()
    e0 = sim.energy()
    sim.run(4000)
    e = sim.energy()
    work = e["work_cell"]
    assert work > 100 * e0["kinetic"]  # the cell did the loading
    assert abs(e["balance"] - e0["balance"]) <= 1e-4 * work
    assert e["dissipated"] == 0.0


def _run_digest(threads=1, split=False, path=None, shear=5.0):
    sim = _gas(shear=shear)
    sim.threads = threads
    if split:
        sim.run(700)
        if path is not None:
            sim.save_checkpoint(path)
            sim = bondem.Simulation.load_checkpoint(path)
        sim.run(1300)
    else:
        sim.run(2000)
    p = sim.particles
    assert sim.n_rebuilds > 5
    return digest([p.x, p.v, p.theta, p.omega, sim._cellv,
                   np.array(list(sim.energy().values()))])


def test_a_sheared_cell_resumes_bitwise_and_ignores_the_thread_count(tmp_path):
    ref = _run_digest()
    assert _run_digest(split=True) == ref
    assert _run_digest(split=True, path=tmp_path / "cell.npz") == ref
    assert _run_digest(threads=2) == ref
    # a cell at rest skips the affine terms: in the first half of a call as in the fused
    # ones, so a split run is still bitwise one run
    assert _run_digest(split=True, shear=0.0) == _run_digest(shear=0.0)


def test_periodic_cell_input_is_checked():
    sim = _gas()
    with pytest.raises(BondemInputError, match="already has a periodic cell"):
        sim.set_cell(np.eye(2))
    s2 = bondem.Simulation(Linear(kn=1e5))
    s2.add_particles([[0.0, 0.0]], R, density=1.0)
    with pytest.raises(BondemInputError, match="det h"):
        s2.set_cell([[0.0, 1.0], [1.0, 0.0]])
    with pytest.raises(BondemInputError, match="3 x"):
        s2.set_cell([[4 * R, 0.0], [0.0, 1.0]])
    s3 = bondem.Simulation(Linear(kn=1e5), gravity=(0.0, -9.81))
    with pytest.raises(BondemInputError, match="gravity"):
        s3.set_cell(np.eye(2))
    sim.fix([0])
    with pytest.raises(BondemInputError, match="prescribed DOFs"):
        sim.run(1)


def test_a_bond_across_the_boundary_re_forms_as_inside():
    """A ``rebond`` pair broken in tension and pushed back into contact re-forms at once,
    across the corner as in the middle, with the same forces after."""
    model = bonds.BondModel(bonds.LinearElastic(KN, KT, KR), bonds.TensionOnly(1.0),
                            rebond=True)
    e = np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    sims = []
    for at in ((SIDE - 0.4 * R, SIDE - 0.3 * R), (0.5 * SIDE, 0.5 * SIDE)):
        sim = _sim(np.array([at, np.asarray(at) + 2 * R * e]) % SIDE)
        sim.bond([[0, 1]], model)
        sim.particles.x[1] += 5e-6 * e  # 5 N > 1 N: breaks
        sim.compute_forces(failure=True)
        assert not sim.bonds.intact[0]
        sim.particles.x[1] -= 6e-6 * e  # overlapping again: re-bonds, unstressed
        sim.compute_forces(failure=True)
        assert sim.bonds.intact[0]
        sim.particles.x[1] += 0.5e-6 * e  # a small pull on the new reference
        sim.compute_forces()
        sims.append(sim)
    a, b = (s.particles for s in sims)
    tol_f = 64 * EPS_POS * max(KN, 2e6)
    assert np.abs(a.force).max() > 1e3 * tol_f
    np.testing.assert_allclose(a.force, b.force, rtol=0, atol=tol_f)
    np.testing.assert_allclose(a.torque, b.torque, rtol=0, atol=tol_f * 2 * R)
