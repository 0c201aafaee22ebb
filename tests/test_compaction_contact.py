"""The compaction's own contact law (issue 27, point 1): ``[sample.compaction_contact]``
makes the sample independent of the test's ``[contact]``, without it every packing and case
key is what it was, and a test law of another stiffness starts from a packing brought back
to the compaction's pressure under that law."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bondem import BondemInputError
from bondem.campaign import spec
from bondem.scenarios import lab, preparation, schema

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCENARIOS = EXAMPLES / "scenarios"

# packing and case keys of the shipped scenarios computed by the code before the table
# existed (commit 0469efa): the new key must leave every one of them as it was, or every
# cached packing, campaign case and README number would be recomputed
KEYS_BEFORE = {
    ("uniaxial.toml", ()): ("3cc5c887e3594bb2c54ae323f1845dbdf2813f78d157b3d56651896b5303113d",
                            "cf2279fa92b0316faeef711f675d2c92d1b39ab8ad449d0b9d777bd72e22733a"),
    ("uniaxial.toml", ("contact.law='hertz'", "contact.young=7e10", "contact.poisson=0.25")): (
        "9284aecb64c681583b73c8f705783b6262c10f1e9031a1ab0f6e273374424c7d",
        "96c62cd5dadbdc828ac5c1dfe3e778cdc2ae55c145a105acac7ea38f225502b6"),
    ("hertz_vs_linear_linear.toml", ()): (
        "02fa99278f68a2b2d33a25054381d435a6f520850f23ae7004693a35733585f6",
        "f0cb020ac83e60624d1e7ec7b3f11c249d3faa0b9b0b457a476993bc02a799cf"),
    ("periodic_biaxial.toml", ()): (
        "7571dbeb2b61d72b00c8fd9e25e43731b643aa5dc6ac091aaf3ce23b65914679",
        "90340893ce4376159975dfe5dbf8da879f5ea1c00e3912fef8d517b466b9955b"),
    ("uniaxial.toml", ("contact.rolling_stiffness=30.0",)): (
        "8e98f7f890896e9f966ca066a6478b571859e19218b5e11ecff22edd343775ee",
        "b7e5df27de1d98f895b618d21aaccace14fe5754efb5baa432847680e91cffe1"),
}


@pytest.mark.parametrize("name,sets", list(KEYS_BEFORE))
def test_without_the_table_every_packing_and_case_key_is_unchanged(name, sets):
    sc = schema.load(SCENARIOS / name, list(sets))
    assert (preparation.packing_key(sc), spec.scenario_key(sc.model_dump())) == \
        KEYS_BEFORE[(name, sets)]


def test_the_same_law_given_as_the_table_is_the_same_packing():
    base = schema.load(SCENARIOS / "uniaxial.toml")
    same = schema.load(SCENARIOS / "uniaxial.toml", [
        "sample.compaction_contact={law='linear', kn=1e8, damping_ratio=0.1}"])
    assert preparation.packing_key(same) == preparation.packing_key(base)
    assert not preparation.needs_reequilibration(same)


def test_a_contact_sweep_with_a_compaction_contact_shares_one_packing_per_seed():
    camp = spec.load(EXAMPLES / "campaigns" / "rolling_resistance.toml")
    rolling = {c.values["contact.rolling_stiffness"] for c in camp.cases}
    assert len(rolling) >= 3 and 0.0 in rolling and len({c.seed for c in camp.cases}) == 2
    keys: dict[int, set[str]] = {}
    for c in camp.cases:
        sc = schema.validate(c.scenario, "case")
        keys.setdefault(c.seed, set()).add(preparation.packing_key(sc))
        assert not preparation.needs_reequilibration(sc)  # the same k_n: bonded as compacted
    assert all(len(k) == 1 for k in keys.values()) and len(set.union(*keys.values())) == 2
    # without the table the rolling stiffness is part of the sample: 4 packings per seed
    plain = [schema.validate(c.scenario, "case").model_copy(deep=True) for c in camp.cases]
    for sc in plain:
        sc.sample.compaction_contact = None
    assert len({preparation.packing_key(sc) for sc in plain}) == 8


def test_bad_tables_are_refused_naming_the_key():
    with pytest.raises(BondemInputError, match="compaction_friction"):
        schema.load(SCENARIOS / "uniaxial.toml", ["sample.compaction_contact={friction=0.3}"])
    with pytest.raises(BondemInputError, match="match_hertz"):
        schema.load(SCENARIOS / "hertz_vs_linear_linear.toml",
                    ["sample.compaction_contact={law='linear'}"])
    with pytest.raises(BondemInputError, match="young and poisson"):
        schema.load(SCENARIOS / "uniaxial.toml", ["sample.compaction_contact={law='hertz'}"])


def _wall_pressure_under(packing, contact, sc) -> float:
    """The mean wall pressure [Pa] of ``packing`` as it is, under ``contact`` (no step)."""
    from bondem.generation import compaction

    proc = compaction.WallCompaction(packing.x, 1.0, packing.radius, packing.box, contact,
                                     sc.sample.density, sc.sample.compaction_pressure,
                                     thickness=sc.sample.thickness)
    proc.sim.compute_forces()
    return proc._wall_pressure()


def test_a_stiffer_test_law_starts_from_the_compaction_pressure():
    small = ["sample.width=0.012", "sample.height=0.024", "output.vtk_every=0",
             "sample.compaction_contact={law='linear', kn=1e8, damping_ratio=0.1}",
             "contact.kn=2e8"]
    sc = schema.load(SCENARIOS / "uniaxial.toml", small)
    assert preparation.needs_reequilibration(sc)
    prepared = preparation.prepare(sc, lab.compaction_model(sc))
    target = sc.sample.compaction_pressure
    test_law = lab.contact_model(sc)
    # linear springs: the same overlaps under twice the stiffness carry twice the forces
    # (grains and walls alike), so the packing as compacted, under the test's law, presses
    # its walls at 2 p (times 1 +- the compaction's 2 % tolerance)
    assert _wall_pressure_under(prepared.packing, test_law, sc) / target == \
        pytest.approx(2.0, rel=0.02 * 2 + 1e-9)
    sim, facts = lab.build(sc, prepared)
    re = facts["reequilibrated"]
    assert re is not None and facts["packing_key"] == prepared.key
    # brought back under the test's law to the compaction's target, within its tolerance
    # (WallCompaction's 2 %), the radii those asked for and the disks where build put them
    assert math.isclose(re["pressure_Pa"], target, rel_tol=0.02)
    assert np.allclose(np.sort(sim.particles.radius), np.sort(prepared.packing.radius))
    # a stiffer law overlaps less at the same pressure: the sample is a little looser
    assert re["porosity"] > re["porosity_before"]
    # the same law as the compaction's: bonded as compacted, nothing to do
    same = schema.load(SCENARIOS / "uniaxial.toml", small[:-1])
    assert lab.build(same, prepared)[1]["reequilibrated"] is None
