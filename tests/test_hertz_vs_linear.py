"""Hertz vs linear (issue 20, part 1): the linear contact matched to Hertz
(``contact.match_hertz``, ``bondem.scenarios.contact_match``) gives Hertz's force at the
matching overlap, is matched on the packing's contacts (periodic images included), and a
matched run bonds the Hertz run's packing with the k_n it reports; the study's campaign holds
its 16 runs on one packing."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

import bondem
from bondem import BondemInputError
from bondem.campaign import run, spec
from bondem.contact import Hertz, Linear
from bondem.generation import Packing
from bondem.io import checkpoint
from bondem.neighbors import pairs_within
from bondem.scenarios import contact_match, lab, preparation, runner, schema

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
HERTZ, LINEAR = SCENARIOS / "hertz_vs_linear_hertz.toml", SCENARIOS / "hertz_vs_linear_linear.toml"
CAMPAIGN = SCENARIOS.parent / "campaigns" / "hertz_vs_linear.toml"
# the pair's forces are the same products of the same floats, up to the order of the
# multiplications: a few ulps, far below 1e-12
ROUND_OFF = 1e-12


def events(out: Path, name: str) -> list[dict]:
    return [e for e in map(json.loads, (out / "run.log").read_text().splitlines())
            if e["event"] == name]


@pytest.mark.parametrize("young,poisson,r1,r2,gap", [
    (3e12, 0.25, 1e-3, 1e-3, -5e-6),
    (7e10, 0.33, 0.6e-3, 1.0e-3, -2e-7),
    (1e8, -0.5, 2e-3, 0.5e-3, -1e-5),
])
def test_the_matched_linear_contact_gives_the_hertz_force_at_the_matched_overlap(
        young, poisson, r1, r2, gap):
    """A pair overlapping by δ: k_n matched on it (the rule of ``contact_match.match``, on
    the overlap the engine sees) makes the linear force k_n δ equal Hertz's 4/3 E* sqrt(R*)
    δ^{3/2} computed by the engine, and k_t equals Hertz–Mindlin's 8 G* sqrt(R* δ)."""
    x = np.array([[0.0, 0.0], [r1 + r2 + gap, 0.0]])
    packing = Packing(x=x, radius=np.array([r1, r2]), box=(-r1, r1 + r2 + gap + r2, -r2, r2),
                      pressure=1.0, porosity=0.5, coordination=1.0, stages=0, steps=0)
    sc = schema.load(None, ["contact.match_hertz=true", f"contact.young={young}",
                            f"contact.poisson={poisson}"])
    m = contact_match.match(sc, packing)
    assert m.n_contacts == 1
    assert math.isclose(m.mean_r_eff, r1 * r2 / (r1 + r2), rel_tol=ROUND_OFF)
    assert math.isclose(m.mean_overlap, -gap, rel_tol=1e-9)  # |d| from the floats x

    def normal_force(model):
        sim = bondem.Simulation(contact=model)
        sim.add_particles(x=x, radius=[r1, r2], density=2500.0)
        sim.compute_forces()
        return -float(sim.particles.force[0, 0])  # the repulsion on the first disk [N]

    hertz = Hertz(young=young, poisson=poisson)
    linear = lab.contact_model(sc, packing)
    assert isinstance(linear, Linear) and linear.kn == m.kn
    f_h, f_l = normal_force(hertz), normal_force(linear)
    assert f_h > 0.0
    assert math.isclose(f_l, f_h, rel_tol=ROUND_OFF), (f_l, f_h)
    assert math.isclose(m.report()["force_at_mean_overlap_N"], f_h, rel_tol=ROUND_OFF)
    # the tangential stiffness: Hertz's table holds 8 G*, its k_t is 8 G* a
    a = math.sqrt(m.mean_r_eff * m.mean_overlap)
    from bondem.contact.pair import C_KT

    kt_hertz = hertz.table([bondem.Material()])[0, 0, C_KT] * a
    assert math.isclose(linear.kt, kt_hertz, rel_tol=ROUND_OFF)
    # k_t / k_n = 6 G*/E* = 3 (1 - ν)/(2 - ν) for equal grains
    assert math.isclose(linear.kt / linear.kn, 3 * (1 - poisson) / (2 - poisson),
                        rel_tol=ROUND_OFF)


def test_the_overlaps_of_a_periodic_packing_count_the_contacts_across_the_cell():
    """A triangular lattice of equal disks at spacing 2R − δ filling a periodic cell: every
    disk touches six, across the cell's sides too (3 N contacts, each overlapping by δ)."""
    r, d = 1e-3, 2e-6
    a = 2.0 * r - d
    nx, ny = 6, 6  # an even number of rows: the lattice closes across the cell
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    x = np.column_stack([((i + 0.5 * (j % 2)) * a).ravel(),
                         (j * a * math.sqrt(3.0) / 2.0).ravel()])
    box = (0.0, nx * a, 0.0, ny * a * math.sqrt(3.0) / 2.0)
    packing = Packing(x=x, radius=np.full(len(x), r), box=box, pressure=1.0,
                      porosity=0.1, coordination=6.0, stages=0, steps=0,
                      info={"periodic": True})
    overlap, r_eff = contact_match.packing_contacts(packing)
    assert overlap.size == 3 * len(x)
    # |x_i - x_j| carries the rounding of coordinates ~1e-3 m (1e-19 m) on δ = 2e-6 m
    assert np.allclose(overlap, d, rtol=1e-9, atol=0.0)
    assert np.allclose(r_eff, 0.5 * r, rtol=ROUND_OFF, atol=0.0)
    # the same lattice without its cell: only the inner contacts
    packing.info = {}
    assert contact_match.packing_contacts(packing)[0].size < 3 * len(x)


# a few hundred disks between walls, a short strain: a few seconds each
TINY = ["test='uniaxial'", "sample.width=0.02", "sample.height=0.03", "output.plots=false",
        "loading.max_strain=0.0005", "output.every=250"]


def test_a_matched_linear_run_bonds_the_hertz_packing_with_the_reported_stiffness(tmp_path):
    hertz = schema.load(HERTZ, TINY)
    linear = schema.load(LINEAR, TINY)
    assert preparation.packing_key(linear) == preparation.packing_key(hertz)
    cache = tmp_path / "packings"
    s_h = runner.run(hertz, tmp_path / "hertz", progress=False, packings=cache)
    s_l = runner.run(linear, tmp_path / "linear", progress=False, packings=cache)
    assert s_h["status"] == s_l["status"] == "finished"
    # the same packing: one compaction (Hertz's), bitwise the same disks before loading
    (p_h,), (p_l,) = events(tmp_path / "hertz", "prepared"), events(tmp_path / "linear",
                                                                    "prepared")
    assert (p_h["source"], p_l["source"]) == ("compacted", "cache")
    assert p_h["packing_key"] == p_l["packing_key"]
    csv_h = (tmp_path / "hertz" / "packing.csv").read_bytes()
    assert csv_h == (tmp_path / "linear" / "packing.csv").read_bytes()
    assert s_h["n_bonds"] == s_l["n_bonds"] > 0
    # the reported k_n is the rule's on that packing: its disk-disk overlaps found here by
    # another neighbour search; the same floats summed in another order (1e-12)
    a = np.loadtxt(tmp_path / "linear" / "packing.csv", delimiter=",", skiprows=1)
    x, r = a[:, :2], a[:, 2]
    ij = pairs_within(x, r, 0.0)
    ov = r[ij[:, 0]] + r[ij[:, 1]] - np.hypot(*(x[ij[:, 0]] - x[ij[:, 1]]).T)
    touching = ov > 0.0
    rs = r[ij[:, 0]] * r[ij[:, 1]] / (r[ij[:, 0]] + r[ij[:, 1]])
    kn, kt = contact_match.matched_stiffness(3e12, 0.25, float(ov[touching].mean()),
                                             float(rs[touching].mean()))
    rep = s_l["contact_match"]
    assert rep["n_contacts"] == int(touching.sum())
    assert math.isclose(rep["kn_N_per_m"], kn, rel_tol=ROUND_OFF)
    assert math.isclose(rep["kt_N_per_m"], kt, rel_tol=ROUND_OFF)
    assert 0.0 < rep["mean_overlap_ratio"] < preparation.MAX_OVERLAP
    assert "contact_match" not in s_h
    (logged,) = events(tmp_path / "linear", "contact_match")
    assert logged["kn_N_per_m"] == rep["kn_N_per_m"]
    # and the run used it: the checkpoint's contact law
    sim, _ = checkpoint.load(tmp_path / "linear" / runner.CHECKPOINT)
    assert isinstance(sim.contact, Linear) and sim.contact.kn == rep["kn_N_per_m"]
    assert sim.contact.restitution is None and sim.contact.damping_ratio is None
    sim_h, _ = checkpoint.load(tmp_path / "hertz" / runner.CHECKPOINT)
    assert isinstance(sim_h.contact, Hertz)
    # interrupted and resumed, the matched run is bitwise the uninterrupted one
    with pytest.raises(runner.RunInterruptedError):
        runner.run(linear, tmp_path / "resumed", progress=False, packings=cache,
                   stop_after=1000)
    assert runner.resume(tmp_path / "resumed", progress=False)["contact_match"] == rep
    for name in ("history.csv", "breaks.csv"):
        assert (tmp_path / "resumed" / name).read_bytes() == \
            (tmp_path / "linear" / name).read_bytes(), name


def test_the_hertz_packing_key_ignores_the_linear_only_keys():
    sc = schema.load(HERTZ)
    for same in ("contact.kn=2e8", "contact.kt=1e7"):
        assert preparation.packing_key(schema.load(HERTZ, [same])) == \
            preparation.packing_key(sc), same
    for change in ("contact.young=1e12", "contact.restitution=0.5"):
        assert preparation.packing_key(schema.load(HERTZ, [change])) != \
            preparation.packing_key(sc), change
        assert preparation.packing_key(schema.load(LINEAR, [change])) == \
            preparation.packing_key(schema.load(HERTZ, [change])), change
    assert isinstance(lab.compaction_model(schema.load(LINEAR)), Hertz)
    # Hertz's own dashpot (ζ on the tangent stiffness): the law takes it, the packing too
    damped = schema.load(HERTZ, ["contact.damping_ratio=0.3"])
    assert lab.contact_model(damped).damping_ratio == 0.3
    assert preparation.packing_key(damped) != preparation.packing_key(sc)


@pytest.mark.parametrize("over,message", [
    (["contact.law='hertz'", "contact.match_hertz=true", "contact.young=1e9",
      "contact.poisson=0.3"], r"match_hertz=true with law='hertz'.*only with law='linear'"),
    (["contact.match_hertz=true", "contact.young=1e9"],
     r"match_hertz=true needs young and poisson.*poisson=None"),
    (["contact.match_hertz=true", "contact.young=1e9", "contact.poisson=0.3",
      "contact.damping_ratio=0.1"], r"match_hertz=true with damping_ratio=0\.1.*restitution"),
])
def test_a_bad_match_is_refused_by_name(over, message):
    with pytest.raises(BondemInputError, match=message):
        schema.load(None, over)


def test_the_matched_law_needs_the_packing():
    sc = schema.load(LINEAR)
    with pytest.raises(BondemInputError, match=r"contact\.match_hertz=true.*packing"):
        lab.contact_model(sc)


def test_the_campaign_is_the_16_runs_of_the_study_on_one_packing(tmp_path):
    """examples/campaigns/hertz_vs_linear.toml (what examples/hertz_vs_linear.py sweeps):
    Hertz and matched linear x bonded and unbonded x 4 confining stresses, each case the
    scenario ``bondem run`` gets from the study's two files, and one packing key for all:
    the sweep submits one packing task. Nothing runs."""
    unbonded = ["bond.criterion='thresholds'", "bond.fn_c=1e-6", "bond.fc_c=1e-6",
                "bond.ft_c=1e-6", "bond.m_c=1e-9", "bond.weibull_modulus=0.0"]
    camp = spec.load(CAMPAIGN)
    assert len(camp.cases) == 16 and camp.duplicates == 0
    assert all(c.error is None for c in camp.cases)
    seen = set()
    for c in camp.cases:
        law, p = c.value("contact.law"), c.value("loading.confining_stress")
        bonded = c.value("bond.criterion") != "thresholds"
        seen.add((law, bonded, p))
        over = [f"loading.confining_stress={p}", "output.plots=false"]
        expected = schema.load(HERTZ if law == "hertz" else LINEAR,
                               over + ([] if bonded else unbonded))
        assert c.scenario == expected.model_dump(), (law, bonded, p)
    assert seen == set(itertools.product(("hertz", "linear"), (True, False),
                                         (5e4, 1e5, 2e5, 4e5)))
    keys = {preparation.packing_key(schema.validate(c.scenario, "case")) for c in camp.cases}
    assert len(keys) == 1
    need = run._packings(camp.cases, tmp_path)  # case -> the packing it waits for
    assert len(need) == 16 and set(need.values()) == keys
