"""VTK output: the VTU files read back (meshio) equal the simulation's arrays exactly; the
.pvd series lists every frame with its time; empty bond and contact sets still give files."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

import bondem
from bondem.bonds import layout as BL
from bondem.bonds.criteria import MODE_NAMES
from bondem.io import vtk

R = 1e-3
RHO = 2500.0


def same(a, b) -> bool:
    """Equal dtype, shape and bytes (-0.0 is not 0.0)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def bonded_block():
    """A 4 x 3 square lattice of bonded disks, particle 3 pulled away (its bonds break in
    tension), then two free disks pressed on the top row (contacts, not bonds)."""
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6, friction=0.3,
                                                          damping_ratio=0.3))
    x = [[2 * R * i, 2 * R * j] for j in range(3) for i in range(4)]
    sim.add_particles(x=x, radius=R, density=RHO)
    model = bondem.bonds.BondModel(
        law=bondem.bonds.LinearElastic(kn=1e6, kt=5e5, kr=0.2, damping_ratio=0.1),
        criterion=bondem.bonds.TensionOnly(fn_c=0.5))
    sim.bond_touching(model)
    sim.fix([0, 4, 8])
    sim.prescribe([3], velocity=(0.2, 0.0), omega=5.0)
    sim.run(300)
    sim.add_particles(x=[[0.0, 6 * R - 1e-6], [4 * R + 1e-4, 6 * R - 2e-6]], radius=R,
                      density=RHO, v=[[0.0, -0.01], [0.02, 0.0]])
    sim.compute_forces()  # the contact list sees the new disks
    return sim


@pytest.fixture(scope="module")
def block():
    return bonded_block()


def test_particles_file_equals_the_state(block, tmp_path):
    files = vtk.write_frame(block, tmp_path, 7)
    assert [f.name for f in files] == ["particles_000007.vtu", "bonds_000007.vtu",
                                       "contacts_000007.vtu"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f.name for f in files)
    p = block.particles
    m = meshio.read(files[0])
    assert same(m.points[:, :2], p.x) and not m.points[:, 2].any()
    assert len(m.cells) == 1 and m.cells[0].type == "vertex"
    assert same(m.cells[0].data, np.arange(p.n).reshape(-1, 1))
    assert sorted(m.point_data) == sorted(["id", "radius", "velocity", "omega", "theta", "force",
                                           "torque", "mass", "material", "dof"])
    for name in ("id", "radius", "omega", "theta", "torque", "mass", "material", "dof"):
        assert same(m.point_data[name], getattr(p, name)), name
    for name, arr in (("velocity", p.v), ("force", p.force)):
        assert m.point_data[name].shape == (p.n, 3)
        assert same(m.point_data[name][:, :2], arr) and not m.point_data[name][:, 2].any()
    assert p.omega[3] != 0 and p.force.any() and p.theta.any()  # a frame with content


def test_bonds_file_equals_the_bond_table(block, tmp_path):
    b = block.bonds
    assert 0 < np.sum(~b.intact) < len(b)  # intact and broken bonds
    m = meshio.read(vtk.write_frame(block, tmp_path, 0)[1])
    assert same(m.points[:, :2], block.particles.x)
    assert len(m.cells) == 1 and m.cells[0].type == "line"
    assert same(m.cells[0].data, np.column_stack([b.i, b.j]))
    cd = {k: v[0] for k, v in m.cell_data.items()}
    for name in ("fn", "ft", "moment", "dn", "dt", "theta", "kappa", "damage", "i", "j"):
        assert same(cd[name], getattr(b, name)), name
    assert same(cd["bond"], np.arange(len(b)))
    assert same(cd["intact"], b.intact.astype(np.uint8))
    assert same(cd["mode"], b.int[:, BL.I_MODE])
    assert [vtk.MODE_CODES[int(c)] for c in cd["mode"]] == list(b.mode)
    assert "tension" in set(b.mode[~b.intact])


def test_contacts_file_equals_sim_contacts(block, tmp_path):
    c = block.contacts()
    assert len(c["i"]) >= 2 and (c["overlap"] > 0).all()
    m = meshio.read(vtk.write_frame(block, tmp_path, 0)[2])
    assert m.cells[0].type == "line"
    assert same(m.cells[0].data, np.column_stack([c["i"], c["j"]]))
    for name, arr in c.items():
        assert same(m.cell_data[name][0], arr), name
    assert {12, 13} <= set(c["i"]) | set(c["j"])  # the free disks touch the block
    intact = {frozenset((i, j)) for i, j, ok in zip(block.bonds.i, block.bonds.j,
                                                    block.bonds.intact, strict=True) if ok}
    assert not intact & {frozenset(p) for p in zip(c["i"], c["j"], strict=True)}


def piece(path):
    """(NumberOfPoints, NumberOfCells, cell data names) of a VTU file, from its XML."""
    root = ET.parse(path).getroot()
    assert root.get("type") == "UnstructuredGrid"
    p = root.find("UnstructuredGrid/Piece")
    names = [d.get("Name") for d in p.findall("CellData/DataArray")]
    return int(p.get("NumberOfPoints")), int(p.get("NumberOfCells")), names


def test_empty_bond_and_contact_sets(tmp_path):
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6))
    sim.add_particles(x=[[0.0, 0.0], [5 * R, 0.0], [0.0, 5 * R]], radius=R, density=RHO)
    sim.run(3)
    files = vtk.write_frame(sim, tmp_path / "out", 0)
    assert all(f.exists() for f in files)
    m = meshio.read(files[0])
    assert same(m.points[:, :2], sim.particles.x)
    # meshio 5.3 cannot read zero-cell files back; VTK's reader (ParaView) can: check the XML
    n, cells, names = piece(files[1])
    assert (n, cells) == (3, 0)
    assert names == ["bond", "i", "j", "fn", "ft", "moment", "dn", "dt", "theta", "kappa",
                     "damage", "intact", "mode"]
    n, cells, names = piece(files[2])
    assert (n, cells) == (3, 0) and names == list(sim.contacts())
    none = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6))  # no particles at all
    files = vtk.write_frame(none, tmp_path / "none", 0)
    assert [piece(f)[:2] for f in files] == [(0, 0)] * 3


def test_pvd_series_lists_every_frame_with_its_time(tmp_path):
    sim = bonded_block()
    series = vtk.PvdSeries(tmp_path, "glued")
    times, written = [], []

    def frame(s):
        k = len(times)
        files = vtk.write_frame(s, tmp_path / "frames", k)
        times.append(s.time)
        written.append(files)
        pvds = series.add(s.time, files)
        assert [p.name for p in pvds] == ["glued_particles.pvd", "glued_bonds.pvd",
                                          "glued_contacts.pvd"]

    sim.run(90, callback=frame, every=30)
    assert len(times) == 3 and len(set(times)) == 3
    for kind_index, kind in enumerate(vtk.KINDS):
        root = ET.parse(tmp_path / f"glued_{kind}.pvd").getroot()
        assert root.tag == "VTKFile" and root.get("type") == "Collection"
        sets = root.findall("Collection/DataSet")
        assert [float(d.get("timestep")) for d in sets] == times  # exact: repr of the float
        assert [d.get("file") for d in sets] == [f"frames/{fs[kind_index].name}"
                                                 for fs in written]
        for d in sets:
            assert (tmp_path / d.get("file")).exists()
            assert d.get("part") == "0"
    # a restart: read the series back up to the checkpoint time, re-add a frame (replaced)
    again = vtk.PvdSeries.read(tmp_path, "glued", until=times[1])
    assert {k: len(v) for k, v in again.entries.items()} == dict.fromkeys(vtk.KINDS, 2)
    again.add(times[1], written[1], write=False)
    assert len(ET.parse(tmp_path / "glued_bonds.pvd").getroot().findall("*/DataSet")) == 3
    assert [p.name for p in again.write()] == [f"glued_{k}.pvd" for k in sorted(vtk.KINDS)]
    sets = ET.parse(tmp_path / "glued_bonds.pvd").getroot().findall("Collection/DataSet")
    assert [float(d.get("timestep")) for d in sets] == times[:2]
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "frames", "glued_bonds.pvd", "glued_contacts.pvd", "glued_particles.pvd"]


def test_a_failed_write_keeps_the_previous_frame(block, tmp_path, monkeypatch):
    files = vtk.write_frame(block, tmp_path, 1)
    before = [f.read_bytes() for f in files]

    def broken(path, mesh, **kw):
        with open(path, "wb") as f:
            f.write(b"<?xml half")
        raise OSError("disk full")

    monkeypatch.setattr(meshio, "write", broken)
    with pytest.raises(OSError, match="disk full"):
        vtk.write_frame(block, tmp_path, 1)
    monkeypatch.undo()
    assert [f.read_bytes() for f in files] == before
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f.name for f in files)


def test_bad_arguments(block, tmp_path):
    with pytest.raises(bondem.BondemInputError, match="index"):
        vtk.write_frame(block, tmp_path, -1)
    with pytest.raises(bondem.BondemInputError, match="time"):
        vtk.PvdSeries(tmp_path, "s").add(float("nan"), [tmp_path / "particles_000000.vtu"])
    with pytest.raises(bondem.BondemInputError, match="name"):
        vtk.PvdSeries(tmp_path, "a/b")


def test_mode_code_table_is_documented():
    rows = re.findall(r"^\s+(\d)\s+(\w+)", vtk.__doc__.split("code  mode")[1], re.M)
    assert [(int(c), n) for c, n in rows[: len(MODE_NAMES)]] == list(enumerate(MODE_NAMES))
    assert vtk.MODE_CODES == dict(enumerate(MODE_NAMES))
