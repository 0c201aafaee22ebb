"""Rigid bodies driven kinematically (``walls.Circle``, ``walls.Box``): a circle is a disk of
infinite mass (the disk–disk law with its radius), a flat face or a sharp corner a wall of
infinite radius, a rounded corner a circle; indentation conserves energy."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem.walls import Box, Circle, Line

R = 1e-3  # the particle's radius [m]
RHO = 2500.0
LAWS = {"linear": lambda: bondem.contact.Linear(kn=1e6, friction=0.5, damping_ratio=0.0),
        "hertz": lambda: bondem.contact.Hertz(young=1e9, poisson=0.3, friction=0.5,
                                              restitution=1.0)}


def one_disk(law: str, wall=None, more=None):
    sim = bondem.Simulation(contact=LAWS[law]())
    x = [[0.0, 0.0]] + ([] if more is None else [more[0]])
    r = [R] + ([] if more is None else [more[1]])
    sim.add_particles(x=x, radius=r, density=RHO)
    if wall is not None:
        sim.add_wall(wall)
    sim.compute_forces()
    return sim


@pytest.mark.parametrize("law", ["linear", "hertz"])
@pytest.mark.parametrize("ov", [1e-7, 1e-6, 2e-5])
def test_circle_indenter_is_the_disk_disk_law(law, ov):
    # a Circle of radius Ri at distance R + Ri - ov, obliquely: the force on the disk, its
    # direction and the stored energy equal those of a disk of radius Ri at the same place
    # (R* = R Ri / (R + Ri)). Both evaluate the same expressions; the overlap is formed as
    # (R + Ri) - d or R - (d - Ri), which differ by rounding: 1e-16 × Ri / ov <= 5e-12.
    ri = 5e-3
    d = R + ri - ov
    c = d * np.array([math.cos(0.4), math.sin(0.4)])
    ind = one_disk(law, wall=Circle(point=c, radius=ri))
    pair = one_disk(law, more=(c, ri))
    f_ind, f_pair = ind.particles.force[0], pair.particles.force[0]
    assert np.linalg.norm(f_ind - f_pair) <= 1e-9 * np.linalg.norm(f_pair)
    assert ind.walls[0].force == pytest.approx(-f_pair, rel=1e-9)
    # the force pushes the disk away from the indenter's centre
    cross = f_ind[0] * c[1] - f_ind[1] * c[0]
    assert cross == pytest.approx(0.0, abs=1e-12 * np.linalg.norm(f_ind) * d)
    assert f_ind @ c < 0.0
    assert ind.energy()["elastic"] == pytest.approx(pair.energy()["elastic"], rel=1e-9)
    if law == "linear":  # the closed form f = k_n ov (eq. 3)
        assert np.linalg.norm(f_ind) == pytest.approx(1e6 * ov, rel=1e-9)
    else:  # eq. 2, E* = E / (2 (1 - ν²)) for one material, R* = R Ri / (R + Ri)
        e_star = 1e9 / (2 * (1 - 0.3**2))
        f = 4 / 3 * e_star * math.sqrt(R * ri / (R + ri)) * ov**1.5
        assert np.linalg.norm(f_ind) == pytest.approx(f, rel=1e-9)


@pytest.mark.parametrize("law", ["linear", "hertz"])
def test_box_face_corner_and_rounded_corner(law):
    ov = 1e-5
    # a face: the punch's bottom face at y = R - ov above the disk acts as a Line there
    box = Box(point=(0.3e-3, R - ov + 2e-3), size=(6e-3, 4e-3))
    line = Line(point=(0.0, R - ov), normal=(0.0, -1.0))
    f_box = one_disk(law, wall=box).particles.force[0]
    f_line = one_disk(law, wall=line).particles.force[0]
    assert f_box == pytest.approx(f_line, rel=1e-12, abs=1e-12 * abs(f_line[1]))
    # a sharp corner on the diagonal: the force along the diagonal, with the particle's own
    # R* (a wall's), the same magnitude as the line's at the same overlap
    u = np.array([1.0, 1.0]) / math.sqrt(2.0)
    corner = (R - ov) * u
    box = Box(point=corner + (2e-3, 3e-3), size=(4e-3, 6e-3))
    f = one_disk(law, wall=box).particles.force[0]
    assert np.linalg.norm(f) == pytest.approx(np.linalg.norm(f_line), rel=1e-9)
    assert f / np.linalg.norm(f) == pytest.approx(-u, rel=1e-9)
    # a rounded corner of radius ρ: a Circle of radius ρ at the corner's centre
    rho = 0.5e-3
    centre = (R + rho - ov) * u
    box = Box(point=centre + (2e-3, 3e-3), size=(4e-3, 6e-3), rounding=rho)
    f_round = one_disk(law, wall=box).particles.force[0]
    f_circle = one_disk(law, wall=Circle(point=centre, radius=rho)).particles.force[0]
    assert f_round == pytest.approx(f_circle, rel=1e-9)


def test_a_centre_inside_a_body_is_refused():
    sim = bondem.Simulation(contact=LAWS["linear"]())
    sim.add_particles(x=[[0.0, 0.0]], radius=[R], density=RHO)
    sim.add_wall(Box(point=(0.0, 0.5e-3), size=(4e-3, 2e-3)))
    with pytest.raises(bondem.BondemInputError, match=r"behind wall 0 \(Box"):
        sim.run(1)
    with pytest.raises(bondem.BondemInputError, match=r"Circle.radius=-1.0: must be"):
        Circle(radius=-1.0)
    with pytest.raises(bondem.BondemInputError, match=r"Box.size"):
        Box(size=(1.0, 0.0))


def lattice(ncol: int, nrow: int, d: float):
    """A triangular lattice of touching disks of diameter d, rows along x (row j offset by
    d/2 when odd), the bottom row tangent to y = 0."""
    h = d * math.sqrt(3.0) / 2.0
    x = np.array([[(i + 0.5 * (j % 2)) * d, 0.5 * d + j * h]
                  for j in range(nrow) for i in range(ncol)])
    return x


def bonded_lattice(contact, ncol, nrow, kn, kt, strength=math.inf, local_damping=0.0,
                   safety=0.2):
    d = 2 * R
    x = lattice(ncol, nrow, d)
    sim = bondem.Simulation(contact=contact, local_damping=local_damping, safety=safety)
    sim.add_particles(x=x, radius=np.full(len(x), R), density=RHO)
    law = bondem.bonds.LinearElastic(kn=kn, kt=kt, kr=0.0)
    crit = bondem.bonds.Thresholds(fn_c=strength, ft_c=strength)
    sim.bond_touching(bondem.bonds.BondModel(law=law, criterion=crit), gap=1e-9 * d)
    return sim, x


def test_flat_punch_oedometric_stiffness_of_a_bonded_lattice():
    # A triangular lattice (bond length d, rows along x) with normal and shear bond springs
    # k_n, k_t is, in the affine (Cauchy–Born) limit, isotropic with (2D, per unit thickness)
    #   C_22 = λ + 2μ = (2 / (√3 d²)) d² Σ_bonds (k_n n_y⁴ + k_t n_x² n_y²)
    #        = 3√3/4 k_n + √3/4 k_t                          [N/m; divide by t for Pa]
    # (sum over the bonds at 0°, 60°, 120°: Σ n_y⁴ = 9/8, Σ n_x² n_y² = 3/8; e.g. Ostoja-
    # Starzewski, Appl. Mech. Rev. 55 (2002) 35, eq. for the triangular spring network).
    # Uniaxial strain: the edge disk of each row is held in x (a frictionless wall through
    # the centres, a mirror plane), the bottom row rests on a frictionless base, a flat punch
    # wider than the lattice pushes the top row. The affine field is then the exact static
    # solution of the interior; the strain is read between inner rows, the stress over the
    # (ncol - 1/2) d the bonds across a row span. Left: geometric nonlinearity, O(ε) = 1e-4,
    # and the residual motion of the quasi-static load: measured 2.2e-4, 1e-3 allowed (the
    # issue's tolerance is 2 %).
    ncol, nrow, kn, kt = 12, 10, 1e6, 4e5
    d = 2 * R
    contact = bondem.contact.Linear(kn=50 * kn, friction=0.0, damping_ratio=0.0)
    sim, x = bonded_lattice(contact, ncol, nrow, kn, kt, local_damping=0.7)
    sim.prescribe([j * ncol for j in range(nrow)] + [j * ncol + ncol - 1 for j in range(nrow)],
                  velocity=(0.0, None))
    top = float(x[:, 1].max()) + R
    width = (ncol + 1) * d
    sim.add_wall(Line(point=(0.0, 0.0), normal=(0.0, 1.0)))
    punch = Box(point=(0.5 * (ncol - 0.5) * d, top + 0.5 * d), size=(width, d))
    sim.add_wall(punch)
    height = float(x[:, 1].max() - x[:, 1].min())
    strain = 1e-4
    steps = 4000
    dt = sim.dt
    punch.set_velocity((0.0, -strain * height / (steps * dt)))
    sim.run(steps)
    punch.set_velocity((0.0, 0.0))
    sim.run(8000)  # relax: the lattice's slowest mode is a few hundred steps
    y = sim.particles.x[:, 1].reshape(nrow, ncol).mean(axis=1)
    y0 = x[:, 1].reshape(nrow, ncol).mean(axis=1)
    lo, hi = 2, nrow - 3
    eps = 1.0 - (y[hi] - y[lo]) / (y0[hi] - y0[lo])
    stress = punch.force[1] / ((ncol - 0.5) * d)  # per unit thickness [N/m]
    c22 = 3 * math.sqrt(3) / 4 * kn + math.sqrt(3) / 4 * kt
    assert eps == pytest.approx(strain, rel=0.3)  # the load reached the interior
    assert stress / eps == pytest.approx(c22, rel=1e-3)
    assert sim.energy()["kinetic"] < 1e-6 * sim.energy()["elastic"]  # at rest


@pytest.mark.parametrize("bonds", ["unbreakable", "brittle", "damage"])
def test_indentation_energy_balance(bonds):
    # A Circle pushed 1.5 radii into a bonded lattice on a base, then withdrawn: the work of
    # the indenter and the base = kinetic + stored + dissipated (Coulomb slip, local damping,
    # damage, breakage). Slip and the walls' work are booked with the trapezoid of the
    # step's forces, as velocity Verlet books the kinetic energy: without breaks the books
    # close to O(dt²) (measured 6e-7 of the work; 1e-5 allowed). A brittle break drops the
    # failure force within one step, whose work the books miss (tests/bonds/test_known_bugs):
    # at most f_c × one step's relative motion, taken as the indenter's v dt (measured 0.5 of
    # that bound). The contact dashpot, still booked with the end-of-step force (first order
    # in dt), is off.
    strength = math.inf if bonds == "unbreakable" else 2.0
    contact = bondem.contact.Linear(kn=2e6, friction=0.4, damping_ratio=0.0)
    d = 2 * R
    x = lattice(16, 8, d)
    sim = bondem.Simulation(contact=contact, local_damping=0.2)
    sim.add_particles(x=x, radius=np.full(len(x), R), density=RHO)
    law = bondem.bonds.LinearElastic(kn=1e6, kt=4e5, kr=0.0)
    crit = bondem.bonds.Thresholds(fn_c=strength, ft_c=strength)
    damage = bondem.bonds.Damage(softening_ratio=3.0) if bonds == "damage" else None
    sim.bond_touching(bondem.bonds.BondModel(law=law, criterion=crit, damage=damage),
                      gap=1e-9 * d)
    sim.add_wall(Line(point=(0.0, 0.0), normal=(0.0, 1.0)))
    ind = Circle(point=(8 * d, float(x[:, 1].max()) + 4 * R), radius=3 * R)
    sim.add_wall(ind)
    steps = 6000
    step = 1.5 * R / steps  # the indenter's motion per step [m]
    ind.set_velocity((0.0, -step / sim.dt))
    sim.run(steps)
    work = sim.energy()["work"]
    ind.set_velocity((0.0, step / sim.dt))
    sim.run(steps)
    e = sim.energy()
    broken = int((~sim.bonds.intact).sum())
    assert work > 0.0 and e["dissipated_friction"] > 1e-3 * work  # slip is exercised
    if bonds == "unbreakable":
        assert broken == 0
        assert abs(e["balance"]) <= 1e-5 * work
    else:
        assert broken > 20  # a crushed zone under the indenter
        assert abs(e["balance"]) <= broken * strength * step
    if bonds == "damage":
        assert e["dissipated_bond_damage"] > 0.01 * work
