"""3D samples: random placement without overlap, isotropic compaction to a target pressure
(or porosity) between six walls, its determinism (seed, threads, checkpoint and resume),
progress bar and checks, and the carving of cylinders and prisms."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bondem
from bondem import BondemInputError
from bondem import generation as generation_2d
from bondem.spheres import generation as G
from bondem.spheres import measure as M

R = 1e-3
BOX = (0.0, 9e-3, 0.0, 9e-3, 0.0, 9e-3)  # ~110 spheres of R in [0.8, 1.2] mm
PRESSURE = 1e4  # [Pa]: k_n = 1e4 N/m gives overlaps near 1 % of R
CONTACT = bondem.contact.Linear(kn=1e4, damping_ratio=0.3)


def _radii(seed=5):
    rng = np.random.default_rng(seed)
    return G.radii(110, "uniform", rng, rmin=0.8 * R, rmax=1.2 * R), rng


def _process(seed=5, **kw):
    r, rng = _radii(seed)
    return G.sphere_compaction(r, BOX, CONTACT, 2500.0, PRESSURE, rng, **kw)


def _same(a, b) -> bool:
    return (np.array_equal(a.x, b.x) and np.array_equal(a.radius, b.radius)
            and a.box == b.box and a.pressure == b.pressure and a.steps == b.steps)


@pytest.fixture(scope="module")
def compacted():
    """The reference compaction (one thread), run to the end: (process, packing)."""
    proc = _process(threads=1)
    proc.run_to_end()
    return proc, proc.packing()


def test_random_placement_has_no_overlap_and_stays_in_the_box():
    rng = np.random.default_rng(1)
    r = G.radii(300, "lognormal", rng, median=0.5 * R, sigma=0.2, rmin=0.3 * R, rmax=R)
    box = (0.0, 0.012, 0.0, 0.01, -0.005, 0.005)
    x = G.place_random(r, box, rng)
    lo, hi = np.array(box[0::2]), np.array(box[1::2])
    assert ((x - r[:, None] >= lo) & (x + r[:, None] <= hi)).all()
    d = np.linalg.norm(x[:, None] - x[None], axis=2) + np.eye(len(r)) * 1.0
    assert (d >= r[:, None] + r[None]).all()  # no two spheres overlap
    again = np.random.default_rng(1)
    G.radii(300, "lognormal", again, median=0.5 * R, sigma=0.2, rmin=0.3 * R, rmax=R)
    assert np.array_equal(G.place_random(r, box, again), x)  # same seed: bitwise the same
    assert G.radii is generation_2d.radii  # the size distributions are the 2D ones
    with pytest.raises(BondemInputError, match="no room"):
        G.place_random(np.full(400, R), (0, 0.01, 0, 0.01, 0, 0.01), rng)


def test_compaction_reaches_the_pressure_with_the_requested_radii(compacted):
    proc, pk = compacted
    assert abs(pk.pressure / PRESSURE - 1) < 0.02  # the servo's tolerance
    assert pk.info["unbalanced_force_ratio"] < 1e-2  # the servo's balance criterion
    r, _ = _radii()
    assert np.array_equal(pk.radius, r)  # rescaled to the requested radii exactly
    lo, hi = np.array(pk.box[0::2]), np.array(pk.box[1::2])
    assert ((pk.x > lo) & (pk.x < hi)).all()
    # frictionless polydisperse spheres between walls a few diameters apart: denser than
    # the random loose packing (0.45 solid), looser than the bulk's random close packing
    # (porosity 0.36) by the walls' layers
    assert 0.36 < pk.porosity < 0.5
    assert 0.0 < pk.info["max_overlap"] < 0.05
    # the Love–Weber pressure of the box equals the wall pressure up to the wall contacts'
    # half-overlap offset (δ/L < 1e-3 here) and the residual net forces (unbalanced ratio
    # < 1e-2 of the mean contact force, on ~110 spheres against ~80 wall contacts): 3 %
    b = proc.p["box"]
    s = M.stress(proc.sim, volume=(b[1] - b[0]) * (b[3] - b[2]) * (b[5] - b[4]))
    assert M.stress_invariants(s)["pressure"] == pytest.approx(proc.v["pw"], rel=0.03)
    c = M.coordination_number(proc.sim)
    assert c["mean"] == pk.coordination and c["mechanical"] > c["mean"]
    # the packing between its rescaled walls, at rest: the wall pressure the rescaling
    # gives a linear law, P s (f = k_n δ ∝ s, areas ∝ s²), up to the dashpots' share of
    # the compaction's last step (below its unbalanced force ratio, 1e-2)
    sample = bondem.spheres.Simulation(CONTACT)
    sample.add_particles(pk.x, pk.radius, density=2500.0)
    for w in proc.sim.walls:
        lo = np.array(pk.box[0::2])
        sample.add_wall(bondem.spheres.PlaneWall(lo + (w.point - lo) * np.array(
            [pk.box[1] - pk.box[0], pk.box[3] - pk.box[2], pk.box[5] - pk.box[4]])
            / np.array([b[1] - b[0], b[3] - b[2], b[5] - b[4]]), w.normal))
    sample.compute_forces()
    sides = np.diff(np.reshape(pk.box, (3, 2))).ravel()
    areas = np.repeat([sides[1] * sides[2], sides[0] * sides[2], sides[0] * sides[1]], 2)
    pw = np.mean([abs(w.force @ w.normal) for w in sample.walls] / areas)
    assert pw == pytest.approx(pk.info["pressure_after_rescaling"], rel=1e-2)
    assert pk.info["pressure_after_rescaling"] == pk.pressure * pk.info[
        "radius_scale_before_rescaling"]


def test_same_seed_any_threads_and_a_resumed_checkpoint_give_the_same_packing(
        compacted, tmp_path, capfd):
    _, ref = compacted
    r, rng = _radii()
    two = G.compact(r, BOX, CONTACT, 2500.0, PRESSURE, rng, threads=2, progress=True,
                    checkpoint=tmp_path / "c.npz", checkpoint_every=2000)
    assert _same(two, ref)  # the same seed, two threads: bitwise the same packing
    err = capfd.readouterr().err
    assert "compaction" in err and "/1e+04 Pa" in err  # the progress bar: stages, pressure
    assert (tmp_path / "c.npz").exists()
    # stopped after 60 stages and resumed from the checkpoint: bitwise the same packing
    proc = _process(threads=1)
    for _ in range(60):
        proc.advance()
    proc.save(tmp_path / "stop.npz")
    assert _same(G.resume(tmp_path / "stop.npz"), ref)
    other = _process(seed=6, threads=1)
    assert not np.array_equal(other.sim.particles.x[:5], proc.sim.particles.x[:5])


def test_compaction_to_a_porosity():
    # dense_box: the count for a 8 mm cube, radii from a list (the 2D distributions)
    pk = G.dense_box((8e-3, 8e-3, 8e-3), "list", np.random.default_rng(3), contact=CONTACT,
                     pressure=PRESSURE, porosity=0.5, values=[0.8 * R, 1.2 * R])
    assert set(np.unique(pk.radius)) == {0.8 * R, 1.2 * R}
    # the last growth is the factor ((1 - n_t)/(1 - n))^(1/3) that closes the gap (the
    # solid volume grows as scale³; the parts beyond the walls barely change it): reached
    # within the servo's 1e-4, not much below
    assert 0.495 < pk.porosity <= 0.5 + 1e-4
    with pytest.raises(BondemInputError, match="porosity"):
        _process(porosity=0.8)


def test_checks_refuse_what_is_not_a_sample():
    def packing(porosity=0.4, **info):
        return G.SpherePacking(x=np.zeros((1, 3)), radius=np.ones(1), box=BOX,
                               pressure=1.0, porosity=porosity, coordination=0.0, stages=1,
                               steps=1, info={"max_overlap": 0.01,
                                              "unbalanced_force_ratio": 1e-3} | info)

    G.check(packing())
    with pytest.raises(BondemInputError, match=r"porosity -0.100 is not in \(0, 1\)"):
        G.check(packing(porosity=-0.1))
    with pytest.raises(BondemInputError, match="largest overlap is 8.0%"):
        G.check(packing(max_overlap=0.08))
    with pytest.raises(BondemInputError, match="not in equilibrium"):
        G.check(packing(unbalanced_force_ratio=0.2))


def test_carving_cylinders_and_prisms(compacted):
    _, pk = compacted
    cyl = G.carve_cylinder(pk, diameter=7e-3, height=8e-3)
    c = np.array([(pk.box[0] + pk.box[1]) / 2, (pk.box[2] + pk.box[3]) / 2,
                  (pk.box[4] + pk.box[5]) / 2])
    rel = pk.x - c
    inside = (np.hypot(rel[:, 0], rel[:, 1]) + pk.radius <= 3.5e-3) & (
        np.abs(rel[:, 2]) + pk.radius <= 4e-3)
    assert cyl.n == inside.sum() > 0 and np.array_equal(cyl.x, pk.x[inside])
    assert cyl.info["shape"]["kind"] == "cylinder" and math.isnan(cyl.porosity)
    centres = G.carve_cylinder(pk, diameter=7e-3, height=8e-3, whole=False)
    assert centres.n >= cyl.n
    box = (1e-3, 8e-3, 1e-3, 8e-3, 2e-3, 7e-3)
    prism = G.carve_prism(pk, box)
    lo, hi = np.array(box[0::2]), np.array(box[1::2])
    assert ((prism.x - prism.radius[:, None] >= lo) & (prism.x + prism.radius[:, None] <= hi)
            ).all()
    assert prism.box == box and 0 < prism.n < pk.n
