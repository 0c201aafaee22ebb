"""VTK output of 3D runs (``bondem.spheres.vtk``, issue 32 point 3): meshio reads every
file back; the point arrays are the state (radius, quaternion, forces: float64 written as
is, so equal bitwise), the body axis is Q(q) e_x for known rotations, the contact lines
join the touching spheres with the closed-form normal force of a linear spring, walls and
bodies are drawn where they are, the series' ``.pvd`` lists every frame, a failed write
leaves nothing behind, and ``examples/pile3d.py`` writes its picture and series."""

from __future__ import annotations

import importlib.util
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest

import bondem
from bondem.spheres import DrivenBox, DrivenSphere, PlaneWall, Simulation, vtk

R = 1e-3
KN = 1e4
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _model():
    return bondem.contact.Linear(kn=KN, friction=0.5, damping_ratio=0.2,
                                 rolling_stiffness=1e-5, rolling_friction=0.1,
                                 twisting_stiffness=1e-5, twisting_friction=0.1)


def _row(ov: float = 1e-4, q=None, **kw) -> Simulation:
    """Three spheres of radius R along x, each pair overlapping by ``ov`` [m], no gravity."""
    sim = Simulation(_model())
    x = np.array([[0.0, 0.0, 0.0], [2 * R - ov, 0.0, 0.0], [4 * R - 2 * ov, 0.0, 0.0]])
    sim.add_particles(x, R, density=2500.0, q=q, **kw)
    return sim


def _cells(mesh: meshio.Mesh, kind: str) -> np.ndarray:
    (block,) = mesh.cells
    assert block.type == kind
    return block.data


def test_particle_arrays_are_the_state_and_the_axis_turns_with_q(tmp_path):
    s = math.sqrt(0.5)
    # 90 degrees about z: e_x -> e_y; 120 degrees about (1, 1, 1)/sqrt 3, q = (1, 1, 1, 1)/2,
    # permutes the axes cyclically: e_x -> e_y as well; 180 degrees about y: e_x -> -e_x
    q = np.array([[s, 0.0, 0.0, s], [0.5, 0.5, 0.5, 0.5], [0.0, 0.0, 1.0, 0.0]])
    axis = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    v = np.arange(9.0).reshape(3, 3) * 1e-3
    v[:, 0] = 0.0  # v_n = 0: no dashpot force
    sim = _row(q=q, v=v, omega=np.arange(9.0).reshape(3, 3))
    sim.compute_forces()
    files = vtk.write_frame(sim, tmp_path, 7)
    assert [f.name for f in files] == ["particles_000007.vtu", "contacts_000007.vtu"]
    m = meshio.read(files[0])
    p = sim.particles
    assert np.array_equal(m.points, p.x)
    assert np.array_equal(_cells(m, "vertex").ravel(), np.arange(3))
    d = m.point_data
    assert d["radius"].shape == (3,) and np.array_equal(d["radius"], p.radius)
    for name, a in (("quaternion", p.q), ("velocity", p.v), ("omega", p.omega),
                    ("force", p.force), ("torque", p.torque), ("mass", p.mass)):
        assert d[name].shape == a.shape and np.array_equal(d[name], a), name
    assert np.array_equal(d["id"], [0, 1, 2])
    # a unit quaternion's rotation is exact to a few ulps (products of s and 1/2)
    np.testing.assert_allclose(d["axis"], axis, atol=4e-16)
    # the end spheres feel their one spring, k_n δ along -n and +n (the middle one: none)
    np.testing.assert_allclose(d["force"][:, 0], [-KN * 1e-4, 0.0, KN * 1e-4], rtol=1e-9,
                               atol=1e-12)
    assert m.field_data["TimeValue"][0] == sim.time and m.field_data["empty"][0] == 0
    assert bytes(m.field_data["unit:force [N]"]).decode() == "N"


def test_contact_lines_join_the_touching_pairs_with_their_forces(tmp_path):
    sim = _row(v=[[0.0, 0.02, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -0.01]],
               omega=[[0.0, 0.0, 5.0], [3.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    sim.compute_forces()
    m = meshio.read(vtk.write_frame(sim, tmp_path, 0)[1])
    assert np.array_equal(_cells(m, "line"), [[0, 1], [1, 2]])  # point k = sphere id k
    c = {k: v[0] for k, v in m.cell_data.items()}
    assert np.array_equal(c["i"], [0, 1]) and np.array_equal(c["j"], [1, 2])
    # at rest along n (v_n = 0: no dashpot force) the normal force is the spring's, k_n δ
    np.testing.assert_allclose(c["fn"], KN * 1e-4, rtol=1e-9)
    np.testing.assert_allclose(c["normal"], [[1, 0, 0], [1, 0, 0]], atol=1e-15)
    # sheared and rolled for a few steps: the written forces are those the spheres feel
    sim.run(3)
    c = {k: v[0] for k, v in meshio.read(vtk.write_frame(sim, tmp_path, 1)[1]).cell_data.items()}
    table = sim.contacts()
    assert np.array_equal(c["ft_vector"], table["ft"]) and c["ft_vector"].shape == (2, 3)
    assert np.all(np.linalg.norm(table["ft"], axis=1) > 0)  # the springs did load
    np.testing.assert_array_equal(c["ft"], np.linalg.norm(table["ft"], axis=1))
    assert c["moment_rolling"].shape == (2, 3) and c["moment_twisting"].shape == (2,)
    # sphere 0 touches sphere 1 only: its force is f_t - f_n n of that contact
    f0 = c["ft_vector"][0] - c["fn"][0] * c["normal"][0]
    np.testing.assert_allclose(sim.particles.force[0], f0, rtol=1e-12, atol=1e-15)
    assert c["fn"][0] > 0.5 * KN * 1e-4  # still pressed (δ changed little in 3 steps)


def test_a_loaded_checkpoint_writes_the_forces_of_its_state(tmp_path):
    # a checkpoint keeps no pair force buffers: the frame probes a copy of the state
    sim = _row()
    sim.compute_forces()
    sim.save_checkpoint(tmp_path / "row.npz")
    again = Simulation.load_checkpoint(tmp_path / "row.npz")
    c = meshio.read(vtk.write_frame(again, tmp_path, 0)[1]).cell_data
    np.testing.assert_allclose(c["fn"][0], KN * 1e-4, rtol=1e-9)  # at rest: k_n δ
    assert again.step == 0 and np.array_equal(again.particles.x, sim.particles.x)


def test_a_frame_without_contacts_holds_a_placeholder(tmp_path):
    sim = Simulation(_model())
    sim.add_particles([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]], R, density=2500.0)
    sim.compute_forces()
    m = meshio.read(tmp_path / vtk.write_frame(sim, tmp_path, 0)[1].name)
    assert m.field_data["empty"][0] == 1 and np.isnan(m.cell_data["fn"][0]).all()


def test_walls_are_quads_under_the_spheres_and_bodies_their_surfaces(tmp_path):
    sim = _row()
    sim.add_wall(PlaneWall((0.0, 0.0, -0.9 * R), (0.0, 0.0, 1.0)))  # δ = R/10
    sim.add_wall(PlaneWall((-R, 0.0, 0.0), (1.0, 1.0, 0.0)))  # oblique
    sim.add_wall(DrivenSphere((0.0, 0.0, 3 * R), 0.5 * R, velocity=(0.0, 0.0, -0.1)))
    sim.add_wall(DrivenBox((2 * R, 0.0, -3 * R), (R, 2 * R, 0.5 * R)))
    sim.compute_forces()
    files = vtk.write_frame(sim, tmp_path, 0)
    assert [f.name for f in files][2:] == ["walls_000000.vtu", "bodies_000000.vtu"]
    walls, bodies = meshio.read(files[2]), meshio.read(files[3])
    quads = _cells(walls, "quad")
    assert quads.shape == (2, 4)
    assert np.array_equal(walls.cell_data["wall"][0], [0, 1])
    np.testing.assert_array_equal(walls.cell_data["force"][0][0], sim.walls[0].force)
    assert walls.cell_data["force"][0][0][2] < 0  # the spheres press the floor down
    x = sim.particles.x
    for k, w in enumerate(sim.walls[:2]):
        corners = walls.points[quads[k]]
        np.testing.assert_allclose((corners - w.point) @ w.normal, 0.0, atol=1e-18)  # in it
        # the quad covers every centre's foot on the plane, widened by the radius
        t1 = corners[1] - corners[0]
        t2 = corners[3] - corners[0]
        u = (x - corners[0]) @ t1 / (t1 @ t1)
        v = (x - corners[0]) @ t2 / (t2 @ t2)
        assert (u > 0).all() and (u < 1).all() and (v > 0).all() and (v < 1).all()
        np.testing.assert_allclose(np.cross(t1, t2) / np.linalg.norm(np.cross(t1, t2)),
                                   w.normal, atol=1e-12)  # counter-clockwise from the front
    cells = _cells(bodies, "quad")
    wall = bodies.cell_data["wall"][0]
    sphere_pts = bodies.points[np.unique(cells[wall == 2])]
    np.testing.assert_allclose(np.linalg.norm(sphere_pts - sim.walls[2].point, axis=1),
                               0.5 * R, rtol=1e-12)
    assert (wall == 2).sum() == np.prod(vtk.SPHERE_SEGMENTS)
    np.testing.assert_array_equal(bodies.cell_data["velocity"][0][wall == 2],
                                  np.tile([0.0, 0.0, -0.1], ((wall == 2).sum(), 1)))
    box = bodies.points[np.unique(cells[wall == 3])]
    assert len(box) == 8 and (wall == 3).sum() == 6
    np.testing.assert_allclose(np.abs(box - sim.walls[3].point), np.tile([R, 2 * R, 0.5 * R],
                                                                          (8, 1)), rtol=1e-12)


def test_the_series_callback_lists_every_frame_and_failed_writes_leave_nothing(
        tmp_path, monkeypatch):
    sim = _row(v=[[0.0, 0.0, 0.01], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    series = vtk.VTKSeries(tmp_path / "vtk", "run", reference=sim.particles.x)
    series(sim)
    sim.run(30, callback=series, every=10)
    assert len(series.frames) == 4
    root = ET.parse(series.pvd("particles")).getroot()
    entries = [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]
    assert [f for _, f in entries] == [f"particles_{k:06d}.vtu" for k in range(4)]
    np.testing.assert_allclose([t for t, _ in entries], np.arange(4) * 10 * sim.dt,
                               rtol=1e-12)
    last = meshio.read(tmp_path / "vtk" / entries[-1][1])
    np.testing.assert_array_equal(last.point_data["displacement"],
                                  sim.particles.x - series.reference)
    assert series.pvd("contacts").exists()
    # a write that fails half-way (the disk full, say) leaves the frame on disk as it was,
    # and no temporary file: the shared writer renames a complete, fsynced file only
    target = series.frames[-1][0]
    before = target.read_bytes()
    listing = sorted(p.name for p in target.parent.iterdir())

    def broken(path, *args, **kwargs):
        Path(path).write_bytes(b"<VTKFile partial")
        raise OSError("No space left on device")

    monkeypatch.setattr(meshio, "write", broken)
    sim.run(5)
    with pytest.raises(OSError, match="No space"):
        vtk.write_frame(sim, target.parent, 3)
    assert target.read_bytes() == before
    assert sorted(p.name for p in target.parent.iterdir()) == listing


def _example():
    spec = importlib.util.spec_from_file_location("pile3d", EXAMPLES / "pile3d.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_pile3d_example_writes_its_picture_and_a_readable_series(tmp_path):
    s = _example().main(tmp_path, n=(3, 3, 2), steps=600, every=300)
    assert s["picture"].stat().st_size > 20_000  # a real picture, not an empty file
    assert s["frames"] == 3 and s["n_particles"] == 18
    pvd = ET.parse(s["pvd"]).getroot()
    files = [d.get("file") for d in pvd.iter("DataSet")]
    m = meshio.read(tmp_path / "vtk" / files[-1])
    shapes = {k: v.shape for k, v in m.point_data.items()}
    for name, shape in (("radius", (18,)), ("velocity", (18, 3)), ("omega", (18, 3)),
                        ("quaternion", (18, 4)), ("axis", (18, 3)), ("force", (18, 3))):
        assert shapes[name] == shape, name
    np.testing.assert_allclose(np.linalg.norm(m.point_data["axis"], axis=1), 1.0, rtol=1e-12)
    walls = meshio.read(tmp_path / "vtk" / files[-1].replace("particles", "walls"))
    assert _cells(walls, "quad").shape == (5, 4)
