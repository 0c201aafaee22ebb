"""Sample generation: size distributions, random placement, compaction, carving, bonding."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem import BondemInputError, generation
from bondem.neighbors import brute_force_pairs


def test_size_distributions(rng):
    r = generation.radii(5000, "uniform", rng, rmin=1e-3, rmax=2e-3)
    assert r.min() >= 1e-3 and r.max() <= 2e-3
    # mean of U[a, b]: (a + b)/2; 5000 draws give a standard error of 0.29e-3/sqrt(5000)
    assert abs(r.mean() - 1.5e-3) < 5 * 0.29e-3 / math.sqrt(5000)
    r = generation.radii(5000, "lognormal", rng, median=1e-3, sigma=0.2, rmin=0.8e-3,
                         rmax=1.25e-3)
    assert r.min() >= 0.8e-3 and r.max() <= 1.25e-3
    # the truncation is symmetric in ln R about ln(median): the median is kept (±4 s.e.)
    assert abs(np.median(np.log(r)) - math.log(1e-3)) < 4 * 0.12 / math.sqrt(5000) * 1.25
    r = generation.radii(100, "list", rng, values=[1e-3, 2e-3])
    assert set(np.unique(r)) <= {1e-3, 2e-3}
    with pytest.raises(BondemInputError, match="distribution='gauss'"):
        generation.radii(10, "gauss", rng)
    with pytest.raises(BondemInputError, match="rmax"):
        generation.radii(10, "uniform", rng, rmin=2e-3, rmax=1e-3)


def test_random_placement_has_no_overlap_and_stays_in_the_box(rng):
    r = generation.radii(200, "uniform", rng, rmin=0.5e-3, rmax=1e-3)  # solid fraction 0.3
    box = (0.0, 0.04, 0.0, 0.03)
    x = generation.place_random(r, box, rng)
    assert (x[:, 0] - r >= box[0]).all() and (x[:, 0] + r <= box[1]).all()
    assert (x[:, 1] - r >= box[2]).all() and (x[:, 1] + r <= box[3]).all()
    assert len(brute_force_pairs(x, r, 0.0)) == 0  # no two disks overlap
    with pytest.raises(BondemInputError, match="no room"):
        generation.place_random(np.full(400, 1e-3), (0, 0.02, 0, 0.02), rng)


def test_compaction_reaches_the_pressure_with_the_requested_radii(rng):
    contact = bondem.contact.Linear(kn=1e7, damping_ratio=0.3)
    pk = generation.dense_rectangle(0.02, 0.02, "uniform", rng, contact=contact,
                                    density=2500.0, pressure=5e4, rmin=0.4e-3, rmax=0.6e-3)
    assert abs(pk.pressure / 5e4 - 1) < 0.02  # the servo's tolerance
    assert 0.4e-3 <= pk.radius.min() and pk.radius.max() <= 0.6e-3  # rescaled exactly
    # a dense frictionless polydisperse 2D packing: porosity ~0.15-0.2, coordination ~4
    assert 0.1 < pk.porosity < 0.22
    assert 3.5 < pk.coordination < 4.6
    w, h = pk.box[1] - pk.box[0], pk.box[3] - pk.box[2]
    assert (pk.x[:, 0] > pk.box[0]).all() and (pk.x[:, 0] < pk.box[1]).all()
    assert abs(w / 0.02 - 1) < 0.1 and abs(h / 0.02 - 1) < 0.1


def test_compaction_to_a_porosity(rng):
    contact = bondem.contact.Linear(kn=1e7, damping_ratio=0.3)
    pk = generation.dense_rectangle(0.015, 0.015, "uniform", rng, contact=contact,
                                    porosity=0.3, rmin=0.4e-3, rmax=0.6e-3)
    # growth stops within 1e-4 of the target; relaxation moves disks, not the solid area
    assert abs(pk.porosity - 0.3) < 2e-3
    with pytest.raises(BondemInputError, match="porosity=0.9"):
        generation.dense_rectangle(0.01, 0.01, "uniform", rng, porosity=0.9, rmin=4e-4,
                                   rmax=6e-4)


def test_carved_disk_lies_inside_its_circle_and_flats(rng):
    contact = bondem.contact.Linear(kn=1e7, damping_ratio=0.3)
    pk = generation.dense_rectangle(0.02, 0.02, "uniform", rng, contact=contact,
                                    pressure=5e4, rmin=0.4e-3, rmax=0.6e-3)
    disk = generation.carve_disk(pk, flat_angle=10.0)
    c = np.array([(pk.box[0] + pk.box[1]) / 2, (pk.box[2] + pk.box[3]) / 2])
    R = min(pk.box[1] - pk.box[0], pk.box[3] - pk.box[2]) / 2
    rel = disk.x - c
    assert (np.hypot(*rel.T) + disk.radius <= R * (1 + 1e-12)).all()
    assert (np.abs(rel[:, 1]) + disk.radius <= R * math.cos(math.radians(10)) + 1e-12).all()
    # the carved area holds most disks of the inscribed circle: π/4 of the square, less
    # the flats and the ragged rim
    assert 0.55 * pk.n < disk.n < math.pi / 4 * pk.n


def test_weibull_factors_have_mean_one_and_the_weibull_scatter(rng):
    m = 6.0
    w = generation.weibull_factors(40_000, m, rng)
    cv = math.sqrt(math.gamma(1 + 2 / m) / math.gamma(1 + 1 / m) ** 2 - 1)  # closed form
    assert abs(w.mean() - 1) < 5 * cv / math.sqrt(len(w))
    assert abs(w.std() / w.mean() - cv) < 0.02 * cv


def test_bonding_a_packing_gives_each_bond_its_own_strength(rng):
    x = np.array([[0.0, 0.0], [2e-3, 0.0], [4e-3, 0.0], [2e-3, 2e-3]])
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6))
    sim.add_particles(x=x, radius=1e-3, density=2500.0)
    model = bondem.bonds.BondModel(law=bondem.bonds.LinearElastic(kn=1e6, kt=4e5, kr=0.1),
                                   criterion=bondem.bonds.Paraboloid(1.0, 2.0, 1e-3))
    new = generation.bond_packing(sim, model, gap=1e-5, weibull_modulus=4.0, rng=rng)
    assert len(new) == 3  # the three touching pairs, not the diagonal ones
    s = sim.bonds.strength  # fn_c, fc_c, ft_c, m_c: one factor per bond
    f = s[:, 0] / 1.0
    assert np.allclose(s[:, 2], 2.0 * f) and np.allclose(s[:, 3], 1e-3 * f)
    assert len(np.unique(f)) == 3 and np.isinf(s[:, 1]).all()
    with pytest.raises(BondemInputError, match="rng"):
        generation.bond_packing(sim, model, gap=2.1e-3, weibull_modulus=4.0)
