"""3D checkpoints through the shared ``bondem.io.checkpoint``: the 3D entry in the
manifest, none in a 2D one (the 2D format unchanged), each facade refusing the other
dimension's file before decoding it, and the 3D hooks' own checks."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sphere_cases import cloud, state

import bondem
from bondem.io import checkpoint
from bondem.spheres import Simulation
from bondem.validation import BondemInputError


def _manifest(path) -> dict:
    with np.load(path) as z:
        return json.loads(z["manifest"].tobytes())


def _disks(tmp_path):
    sim = bondem.Simulation(bondem.contact.Linear(kn=1e4))
    sim.add_particles([[0.0, 0.0], [3.0, 0.0]], 1.0, density=1.0)
    path = tmp_path / "disks.npz"
    sim.save_checkpoint(path)
    return sim, path


def test_io_checkpoint_saves_and_loads_a_3d_simulation(tmp_path):
    sim = cloud(n=(2, 2, 2))
    path = checkpoint.save(tmp_path / "ck.npz", sim, extra={"k": np.arange(3)})
    doc = _manifest(path)
    assert doc["dimension"] == 3 and doc["simulation"]["class"] == "spheres.Simulation"
    back, extra = checkpoint.load(path)  # any registered simulation class
    assert isinstance(back, Simulation) and np.array_equal(extra["k"], np.arange(3))
    assert np.array_equal(state(back), state(sim))


def test_a_2d_manifest_has_no_dimension_entry(tmp_path):
    _, path = _disks(tmp_path)
    doc = _manifest(path)
    assert "dimension" not in doc and doc["simulation"]["class"] == "Simulation"
    assert list(doc)[:3] == ["format", "version", "bondem"]


def test_each_facade_refuses_the_other_dimension(tmp_path):
    _, disks = _disks(tmp_path)
    with pytest.raises(BondemInputError, match=r"a checkpoint of a bondem.Simulation, not "
                       r"of a bondem.spheres.Simulation: read it with "
                       r"bondem.Simulation.load_checkpoint"):
        Simulation.load_checkpoint(disks)
    spheres = tmp_path / "spheres.npz"
    cloud(n=(2, 2, 2)).save_checkpoint(spheres)
    with pytest.raises(BondemInputError, match=r"a checkpoint of a bondem.spheres.Simulation"
                       r", not of a bondem.Simulation"):
        bondem.Simulation.load_checkpoint(spheres)
    assert isinstance(bondem.Simulation.load_checkpoint(disks), bondem.Simulation)


def test_the_3d_hook_refuses_a_manifest_without_its_dimension(tmp_path):
    from bondem.spheres.checkpoint import loaded

    sim = cloud(n=(2, 2, 2))
    with pytest.raises(BondemInputError, match="no 'dimension': 3"):
        loaded(tmp_path / "x.npz", sim, {})
    del sim.__dict__["_energy"]
    with pytest.raises(BondemInputError, match=r"lacks the simulation state \['_energy'\]"):
        loaded(tmp_path / "x.npz", sim, {"dimension": 3})
