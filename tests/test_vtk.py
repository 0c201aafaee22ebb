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
                                           "torque", "mass", "material", "dof", "stress"])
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
    # integers are written as Int64 (``io.vtk``), the bond table's ids are int32
    assert same(m.cells[0].data, np.column_stack([b.i, b.j]).astype(np.int64))
    cd = {k: v[0] for k, v in m.cell_data.items()}
    for name in ("fn", "ft", "moment", "dn", "dt", "theta", "kappa", "damage"):
        assert same(cd[name], getattr(b, name)), name
    for name in ("i", "j"):
        assert same(cd[name], getattr(b, name).astype(np.int64)), name
    for k, name in enumerate(("fn_c", "fc_c", "ft_c", "m_c")):  # the bond strengths
        assert same(cd[name], b.strength[:, k]), name
    assert (cd["fn_c"] == 0.5).all()  # TensionOnly(fn_c=0.5)
    assert same(cd["bond"], np.arange(len(b)))
    assert same(cd["intact"], b.intact.astype(np.uint8))
    assert same(cd["mode"], b.int[:, BL.I_MODE].astype(np.int64))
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
    # the normal force: sim.contacts()' pairs, in its order, by the engine's law with dt = 0
    # (these disks are at rest relative to the block only roughly: no dashpot check here)
    from bondem.measure.particles import interactions
    assert same(m.cell_data["fn"][0], interactions(block)["contact_fn"])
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
    assert m.field_data["empty"][0] == 0
    # meshio 5.3 reads no zero-cell file: an empty set is one placeholder cell, flagged
    for f, kind in zip(files[1:], ("bonds", "contacts"), strict=True):
        m = meshio.read(f)  # the test: meshio reads it back
        assert same(m.points[:, :2], sim.particles.x)
        assert m.field_data["empty"][0] == 1
        assert len(m.cells) == 1 and m.cells[0].type == "line"
        assert m.cells[0].data.tolist() == [[0, 0]]  # degenerate: ParaView draws nothing
        names = ["bond", "i", "j", "fn", "ft", "moment", "dn", "dt", "theta", "kappa", "damage",
                 "intact", "mode", "fn_c", "fc_c", "ft_c", "m_c", "break_time"] \
            if kind == "bonds" else [*sim.contacts(), "fn"]
        assert list(m.cell_data) == names and piece(f)[2] == names
        for name, (a,) in m.cell_data.items():
            assert a.shape[0] == 1 and (np.isnan(a) if a.dtype.kind == "f" else
                                        a == (-1 if a.dtype.kind == "i" else 0)).all(), name
    none = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6))  # no particles at all
    files = vtk.write_frame(none, tmp_path / "none", 0)
    assert [piece(f)[:2] for f in files] == [(1, 1)] * 3  # a placeholder point and cell
    for f in files:
        m = meshio.read(f)
        assert m.field_data["empty"][0] == 1 and m.points.tolist() == [[0.0, 0.0, 0.0]]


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


# ------------------------------------------------------------ issue 17 point 7 (and 4)
def love_weber_identity(sim, area):
    """(Σ_p σ_p π r_p², σ A): equal by construction of the per-particle split."""
    from bondem import measure
    from bondem.measure.particles import particle_stress

    sp = particle_stress(sim)
    return (sp * (np.pi * sim.particles.radius**2)[:, None, None]).sum(axis=0), \
        measure.stress(sim, area=area) * area


def test_particle_stresses_times_areas_sum_to_the_sample_stress(block, tmp_path):
    """Contacts, bonds (intact, loaded), wall contacts and a periodic cell's images."""
    sim = bonded_block()
    sim.add_wall(bondem.walls.Line(point=(0.0, -R + 2e-5), normal=(0.0, 1.0)))  # under row 0
    sim.compute_forces()
    cell = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6, friction=0.3))
    cell.add_particles(x=[[0.5 * R, 5 * R], [18.5 * R + 1e-6, 5 * R], [5 * R, 6.9 * R]],
                       radius=R, density=RHO, v=[[0.0, 0.01], [0.0, 0.0], [0.0, 0.0]])
    cell.set_cell([[20 * R, 0.0], [0.0, 20 * R]])
    cell.bond([[0, 2]], bondem.bonds.BondModel(bondem.bonds.LinearElastic(1e6, 4e5, 0.05),
                                               bondem.bonds.TensionOnly(fn_c=1e3)))
    cell.run(3)
    for s, what in ((block, "block"), (sim, "walls"), (cell, "periodic")):
        total, ref = love_weber_identity(s, 1e-4)
        assert np.abs(ref).max() > 0, what
        # the same terms summed in another order: round-off of a few ulps of the largest
        assert np.allclose(total, ref, rtol=0, atol=1e-12 * np.abs(ref).max()), what
    assert len(interactions_of(sim)["wall"]) >= 3 and len(cell.bonds) == 1
    assert len(cell.contacts()["i"]) == 1  # across the periodic side: (0, 1) through x = 0
    # the file holds the 3 x 3 tensor row by row, zz = 0
    m = meshio.read(vtk.write_frame(block, tmp_path, 0)[0])
    from bondem.measure.particles import particle_stress
    sp = particle_stress(block)
    st = m.point_data["stress"].reshape(-1, 3, 3)
    assert same(st[:, :2, :2].copy(), sp) and not st[:, 2].any() and not st[:, :, 2].any()


def interactions_of(sim):
    from bondem.measure.particles import interactions

    return interactions(sim)


def test_contact_and_wall_normal_forces_match_the_linear_law(tmp_path):
    """Disks at rest (no dashpot term): fn = kn × overlap for pairs and walls, rows in the
    order of ``sim.contacts()``; the wall file draws centre -> contact point on the wall."""
    kn = 1e6
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=kn, friction=0.3,
                                                          damping_ratio=0.2))
    sim.add_particles(x=[[0.0, R - 1e-5], [2 * R - 3e-5, R - 2e-5], [5 * R, R + 1e-4],
                         [5 * R, 3 * R + 1e-4 - 4e-5]], radius=R, density=RHO)
    w = sim.add_wall(bondem.walls.Line(point=(0.0, 0.0), normal=(0.0, 1.0)))
    sim.compute_forces()
    c = sim.contacts()
    files = vtk.write_frame(sim, tmp_path, 0)
    assert [f.name for f in files][3] == "walls_000000.vtu"
    m = meshio.read(files[2])
    assert same(m.cells[0].data, np.column_stack([c["i"], c["j"]]))
    # kn ov with ov ~ 1e-5 m: one rounding of the product and of ov itself
    assert np.allclose(m.cell_data["fn"][0], kn * c["overlap"], rtol=1e-12, atol=0)
    assert sorted(map(tuple, m.cells[0].data)) == [(0, 1), (2, 3)]
    mw = meshio.read(files[3])
    cd = {k: v[0] for k, v in mw.cell_data.items()}
    assert cd["particle"].tolist() == [0, 1] and cd["wall"].tolist() == [w, w]
    assert np.allclose(cd["overlap"], [1e-5, 2e-5], rtol=1e-9, atol=0)  # R - y, rounded
    assert np.allclose(cd["fn"], kn * cd["overlap"], rtol=1e-12, atol=0)
    ends = mw.points[mw.cells[0].data[:, 1], :2]
    starts = mw.points[mw.cells[0].data[:, 0], :2]
    assert same(starts, sim.particles.x[:2]) and (ends[:, 1] == 0.0).all()
    assert np.allclose(ends[:, 0], sim.particles.x[:2, 0], rtol=0, atol=1e-18)  # on the wall
    assert bytes(mw.field_data["unit:fn [N]"]).decode() == "N"


def test_displacement_of_a_rigid_translation_is_the_translation(tmp_path):
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6))
    sim.add_particles(x=[[0.0, 0.0], [2 * R, 0.0], [0.0, 3 * R]], radius=R, density=RHO)
    x0 = sim.particles.x.copy()
    shift = np.array([3.3e-4, -1.7e-4])
    sim.particles.x[:] = x0 + shift
    sim.compute_forces()
    m = meshio.read(vtk.write_frame(sim, tmp_path, 0, reference=x0)[0])
    u = m.point_data["displacement"]
    # (x0 + d) - x0 = d up to one rounding of x0 + d (ulp of 3 mm: 4e-19 m)
    assert np.allclose(u[:, :2], shift, rtol=0, atol=1e-18) and not u[:, 2].any()
    assert bytes(m.field_data["unit:displacement [m]"]).decode() == "m"
    with pytest.raises(bondem.BondemInputError, match="reference"):
        vtk.write_frame(sim, tmp_path, 1, reference=x0[:2])


def test_break_time_and_field_data_of_the_bonds(block, tmp_path):
    b, br = block.bonds, block.breaks
    m = meshio.read(vtk.write_frame(block, tmp_path, 0)[1])
    t = m.cell_data["break_time"][0]
    assert np.isnan(t[b.intact]).all() and not np.isnan(t[~b.intact]).any()
    assert len(br["bond"]) == np.sum(~b.intact)  # no re-bonding here: one break per bond
    assert same(t[br["bond"]], br["time"]) and (br["time"] > 0).all()
    fd = m.field_data
    assert {k: int(v[0]) for k, v in fd.items() if k.startswith("mode ")} == {
        f"mode {c}: {n}": c for c, n in enumerate(MODE_NAMES)}
    units = {k[5:].split(" [")[0]: bytes(v).decode() for k, v in fd.items()
             if k.startswith("unit:")}
    assert units == {n: vtk.UNITS["bonds"].get(n, "-") for n in m.cell_data}
    assert units["fn"] == "N" and units["moment"] == "N m" and units["break_time"] == "s"
    assert fd["TimeValue"][0] == block.time and fd["step"][0] == block.step


def test_a_scenario_run_has_20_to_42_frames_from_t0_whatever_its_length(tmp_path):
    """output.vtk_every = "auto" (the default): a frame at t = 0, then a fine period
    thinned (frames on odd multiples deleted, period doubled) past 40 frames, and the end."""
    from pathlib import Path

    from bondem.scenarios import runner, schema

    scenarios = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
    counts = {}
    for strain in (0.0003, 0.0015):  # ~500 and ~2500 steps of 60 disks
        sc = schema.load(scenarios / "uniaxial.toml", [
            "sample.width=0.01", "sample.height=0.02", f"loading.max_strain={strain}",
            'output.vtk_every="auto"', "output.checkpoint_every=0", "output.plots=false",
            "threads=1"])
        out = tmp_path / str(strain)
        summary = runner.run(sc, out, progress=False)
        sets = ET.parse(out / "vtk" / "sample_particles.pvd").getroot().findall(
            "Collection/DataSet")
        times = [float(d.get("timestep")) for d in sets]
        counts[strain] = len(sets), summary["steps"]
        assert 20 <= len(sets) <= 42, (strain, len(sets))
        assert times[0] == 0.0 and times == sorted(set(times))
        assert times[-1] == summary["time_s"]  # the last step's frame
        listed = {Path(d.get("file")).name for d in sets}
        on_disk = {p.name for p in (out / "vtk").glob("particles_*.vtu")}
        assert listed == on_disk  # the thinned frames' files are gone
        first = meshio.read(out / "vtk" / sets[0].get("file"))
        last = meshio.read(out / "vtk" / sets[-1].get("file"))
        assert not first.point_data["displacement"].any()
        ids0, ids1 = first.point_data["id"], last.point_data["id"]
        u = np.empty((len(ids1), 2))
        u[ids1] = last.points[:, :2]
        u[ids0] -= first.points[:, :2]
        # x - x0, the same subtraction as the writer's
        assert same(last.point_data["displacement"][:, :2], u[ids1])
        assert np.abs(u[:, 1]).max() > 0  # the platens moved the sample
    assert counts[0.0015][1] > 3 * counts[0.0003][1], counts  # quite different lengths


def test_rigid_bodies_are_written_as_their_outlines(tmp_path):
    # a Circle and a Box: closed loops of line cells on their outlines, with the force the
    # particles exert on each (the Circle presses the disk: a force along the line of centres)
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6))
    sim.add_particles(x=[[0.0, 0.0], [0.01, 0.0]], radius=[1e-3, 1e-3], density=2500.0)
    circle = bondem.walls.Circle(point=(0.0, 2.9e-3), radius=2e-3)
    box = bondem.walls.Box(point=(0.01, 3e-3), size=(4e-3, 2e-3), rounding=0.5e-3)
    sim.add_wall(circle)
    sim.add_wall(box)
    sim.compute_forces()
    files = vtk.write_frame(sim, tmp_path, 0)
    mesh = meshio.read(next(f for f in files if f.name.startswith("bodies_")))
    lines = np.concatenate([c.data for c in mesh.cells])
    wall = np.concatenate(mesh.cell_data["wall"])
    assert sorted(np.unique(wall).tolist()) == [0, 1]
    for w, body in enumerate((circle, box)):
        ring = lines[wall == w]
        assert len(ring) == len(body.outline())
        assert (np.sort(ring[:, 0]) == np.sort(ring[:, 1])).all()  # each point opens and closes
        pts = mesh.points[ring[:, 0], :2]
        gap = body.distance(pts, np.zeros(len(pts)))
        assert np.abs(gap).max() < 1e-12  # on the surface
    fy = np.concatenate(mesh.cell_data["fy"])
    # 0.1 mm of overlap with the circle at k_n = 1e6: 100 N on it, pushing it up
    assert fy[wall == 0] == pytest.approx(np.full((wall == 0).sum(), 100.0), rel=1e-9)
    assert (fy[wall == 1] == 0.0).all()
