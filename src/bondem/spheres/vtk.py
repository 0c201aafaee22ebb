"""VTK output of 3D runs for ParaView: one set of VTU files per frame and ``.pvd`` time
series, on the machinery of the 2D ``bondem.io.vtk`` (meshio, XML binary, zlib; each file
written atomically: temporary file, fsync, rename; frame names ``KIND_NUMBER.vtu``; the
``.pvd`` bookkeeping of ``PvdSeries``; field data ``TimeValue`` [s], ``step``, ``empty`` and
``unit:NAME [UNIT]`` per array; a file with nothing to draw holds one placeholder cell and
``empty`` = 1, as in 2D).

``write_frame(sim, folder, index)`` writes

* ``particles_{index:06d}.vtu``: one vertex cell per sphere at its centre (point k =
  particle id k); point data ``id``, ``radius`` [m], ``velocity`` [m/s] (3), ``omega``
  [rad/s] (3, world frame), ``quaternion`` (4, (w, x, y, z), scalar first, as
  ``sim.particles.q``), ``axis`` (3, the body's x axis in the world frame, Q(q) e_x: a unit
  vector that turns with the sphere, for an *Arrow* glyph), ``force`` [N] (3) and ``torque``
  [N m] (3) (the net loads of the last step, ``sim.particles.force`` / ``torque``),
  ``mass`` [kg], ``material`` (index into ``sim.materials``), ``dof`` (bits FIX_X=1, FIX_Y=2,
  FIX_Z=4, FIX_RX=8, FIX_RY=16, FIX_RZ=32) and, with a ``reference`` (n, 3) [m] by id,
  ``displacement`` [m] (3, x - x_ref);
* ``contacts_{index:06d}.vtu``: the same points, one line cell per touching pair of
  ``sim.contacts()`` (i < j, the contact list of the last ``run`` or ``compute_forces``);
  cell data ``i``, ``j``, ``overlap`` [m], ``fn`` [N] (normal force, repulsive positive:
  the one the spheres felt at the last evaluation; after ``load_checkpoint``, before any,
  that of ``compute_forces`` on a copy of the state), ``ft`` [N] (the magnitude of the
  tangential force), ``ft_vector`` [N] (3, the tangential force on i), ``normal`` (3, unit,
  from i to j) and, with rolling or twisting resistance, ``moment_rolling`` [N m] (3, on i)
  and ``moment_twisting`` [N m] (on i, along ``normal``);
* ``bonds_{index:06d}.vtu`` (when the simulation has bonds): the same points, one line cell
  per bond (intact or broken, in bond order); cell data ``bond`` (its index), ``i``, ``j``,
  ``intact`` (1/0), ``mode`` (failure mode code, ``bondem.bonds.criteria.MODE_NAMES_3D``),
  the loads of the last evaluation (``sim.bonds``): ``fn`` [N] (tension-positive), ``ft``
  [N] (|T|), ``ft_vector`` [N] (3), ``mb`` [N m] (|M_b|), ``mb_vector`` [N m] (3), ``mt``
  [N m], and ``kappa``, ``damage`` [-];
* ``walls_{index:06d}.vtu`` (when the simulation has plane walls): each ``PlaneWall`` as a
  finite quad over the particles' extent (their centres projected on the plane, widened by
  the largest radius); cell data ``wall`` (index into ``sim.walls``), ``force`` [N] (3,
  the force of the particles on it) and ``velocity`` [m/s] (3, at ``sim.time``);
* ``bodies_{index:06d}.vtu`` (when it has driven bodies): each ``DrivenSphere`` as a
  tessellated sphere (``SPHERE_SEGMENTS`` quads; those at the poles are degenerate: VTK draws
  them as triangles), each ``DrivenBox`` as its six faces, quad cells; the same cell data.

Unlike 2D, the 3D ``walls`` file holds the walls' surfaces (2D's holds the wall contacts,
which 3D does not write yet). ``VTKSeries(folder)`` is the ``run`` callback that writes a
frame each call and keeps the ``.pvd`` series; ``PvdSeries`` is the 2D class itself.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path

import meshio
import numpy as np

from ..io.vtk import PvdSeries, write_meshes
from ..io.vtk import frame_mesh as _mesh
from ..validation import BondemInputError
from . import quaternion
from .bonds.layout import I_MODE
from .walls import DrivenBox, DrivenSphere, PlaneWall

UNITS3 = {  # the unit of each array [SI]; "-": none (field data ``unit:NAME [UNIT]``)
    "particles": {"radius": "m", "velocity": "m/s", "omega": "rad/s", "force": "N",
                  "torque": "N m", "mass": "kg", "displacement": "m"},
    "contacts": {"overlap": "m", "fn": "N", "ft": "N", "ft_vector": "N",
                 "moment_rolling": "N m", "moment_twisting": "N m"},
    "bonds": {"fn": "N", "ft": "N", "ft_vector": "N", "mb": "N m", "mb_vector": "N m",
              "mt": "N m"},
    "walls": {"force": "N", "velocity": "m/s"},
    "bodies": {"force": "N", "velocity": "m/s"},
}
SPHERE_SEGMENTS = (12, 24)  # a driven sphere's tessellation: (latitude, longitude) bands
BODY_AXIS = np.array([1.0, 0.0, 0.0])  # the body vector written as ``axis``


def _body_axis(q: np.ndarray) -> np.ndarray:
    return quaternion.rotate(q, BODY_AXIS) if len(q) else np.zeros((0, 3))


def particle_mesh(sim, reference: np.ndarray | None = None) -> meshio.Mesh:
    """The spheres as vertex cells with their point data (module docstring);
    ``reference`` (n, 3) [m]: the positions, by id, ``displacement`` is measured from."""
    p = sim.particles
    point_data = {"id": p.id, "radius": p.radius, "velocity": p.v, "omega": p.omega,
                  "quaternion": p.q, "axis": _body_axis(p.q), "force": p.force,
                  "torque": p.torque, "mass": p.mass, "material": p.material, "dof": p.dof}
    if reference is not None:
        ref = np.asarray(reference, float)
        if ref.shape != (p.n, 3):
            raise BondemInputError(f"reference: shape {ref.shape}; expected ({p.n}, 3), the "
                                   "positions by particle id")
        point_data["displacement"] = p.x - ref[p.id]
    cells = np.arange(p.n, dtype=np.int64).reshape(p.n, 1)
    return _mesh("particles", sim, p.x.reshape(-1, 3), "vertex", cells,
                 point_data=point_data, units=UNITS3)


def _normal_forces(sim, table: dict, probe: bool = True) -> np.ndarray:
    """The normal force [N] (repulsive positive) of each pair of ``table`` (= ``sim.contacts()``),
    as the spheres felt it at the last evaluation: f_n = -f·n of the pair's force f on i
    (f = f_t - f_n n); after a checkpoint is loaded and before any evaluation (``probe``),
    that of ``compute_forces`` on a copy. Uses the table's ``fn`` if ``contacts()`` has one."""
    if "fn" in table:
        return np.asarray(table["fn"], float)
    from .energy import _listed
    from .pair import H3_BOND, H3_N

    i, j, k, rows = _listed(sim)
    touch = rows[:, 0] > 0.0
    if len(k):
        touch &= sim._hist[k, H3_BOND] >= 0.0
    i, j, k = i[touch], j[touch], k[touch]
    fpair = sim._fpair  # the force on each listed pair's owner, of the last evaluation
    if probe and len(k) and (int(k.max()) >= fpair.shape[0] or not fpair[k].any()):
        # no evaluation since a checkpoint was loaded (its pair buffers are not saved): the
        # forces of the same state, probed on a copy (the user's simulation is untouched)
        twin = copy.deepcopy(sim)
        twin.compute_forces()
        return _normal_forces(twin, table, probe=False)
    fn = -np.einsum("kc,kc->k", fpair[k], sim._hist[k, H3_N:H3_N + 3])
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    fn = fn[np.lexsort((hi, lo))]  # the table's order (contact_table's sort)
    if len(fn) != len(table["i"]):
        raise RuntimeError("spheres.vtk: the normal forces do not match sim.contacts()")
    return fn


def contact_mesh(sim) -> meshio.Mesh:
    """Every touching pair of ``sim.contacts()`` as a line cell between the two centres,
    with its cell data (module docstring)."""
    c = sim.contacts()
    data = {"i": c["i"], "j": c["j"], "overlap": c["overlap"], "fn": _normal_forces(sim, c),
            "ft": np.linalg.norm(c["ft"], axis=1).reshape(-1), "ft_vector": c["ft"],
            "normal": c["normal"]}
    for name in ("moment_rolling", "moment_twisting"):
        if name in c:
            data[name] = c[name]
    rows = np.empty(sim.particles.n, np.int64)
    rows[sim.particles.id] = np.arange(sim.particles.n)
    lines = np.column_stack([rows[c["i"]], rows[c["j"]]]).astype(np.int64).reshape(-1, 2)
    return _mesh("contacts", sim, sim.particles.x.reshape(-1, 3), "line", lines,
                 cell_data=data, units=UNITS3)


def bond_mesh(sim) -> meshio.Mesh:
    """Every bond of ``sim.bonds`` as a line cell between the two centres, with its cell
    data (module docstring)."""
    b = sim.bonds
    data = {"bond": np.arange(len(b)), "i": b.i.copy(), "j": b.j.copy(),
            "intact": b.intact.astype(np.int64), "mode": b.int[:, I_MODE].copy(),
            "fn": b.fn.copy(), "ft": np.linalg.norm(b.ft, axis=1), "ft_vector": b.ft.copy(),
            "mb": np.linalg.norm(b.mb, axis=1), "mb_vector": b.mb.copy(), "mt": b.mt.copy(),
            "kappa": b.kappa.copy(), "damage": b.damage.copy()}
    rows = np.empty(sim.particles.n, np.int64)
    rows[sim.particles.id] = np.arange(sim.particles.n)
    lines = np.column_stack([rows[b.i], rows[b.j]]).astype(np.int64).reshape(-1, 2)
    return _mesh("bonds", sim, sim.particles.x.reshape(-1, 3), "line", lines,
                 cell_data=data, units=UNITS3)


def _plane_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (t1, t2) with (t1, t2, n) right-handed and orthonormal."""
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def plane_quad(wall: PlaneWall, x: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """The 4 corners [m] (4, 3) of the part of ``wall``'s plane under the spheres (centres
    ``x`` [m] (n, 3), ``radius`` [m]): the bounding rectangle of the centres projected on
    the plane, widened by the largest radius (a square of side 2 mm about ``wall.point``
    without spheres), counter-clockwise seen from the particles' side."""
    t1, t2 = _plane_basis(wall.normal)
    if len(x):
        rel = np.asarray(x, float) - wall.point
        u, v = rel @ t1, rel @ t2
        pad = float(np.max(radius))
        lo = np.array([u.min() - pad, v.min() - pad])
        hi = np.array([u.max() + pad, v.max() + pad])
    else:
        lo, hi = np.full(2, -1e-3), np.full(2, 1e-3)
    uv = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    return np.array([wall.point + a * t1 + b * t2 for a, b in uv])


def sphere_surface(center, radius: float, segments: tuple[int, int] = SPHERE_SEGMENTS
                   ) -> tuple[np.ndarray, np.ndarray]:
    """A latitude-longitude tessellation of a sphere: (points [m] (p, 3), quads (c, 4))."""
    nlat, nlon = segments
    th = np.linspace(0.0, np.pi, nlat + 1)[:, None]
    ph = np.linspace(0.0, 2 * np.pi, nlon, endpoint=False)[None, :]
    pts = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph),
                    np.cos(th) * np.ones_like(ph)], -1).reshape(-1, 3)
    a = np.arange(nlat)[:, None] * nlon
    b = np.arange(nlon)[None, :]
    quads = np.stack([a + b, a + nlon + b, a + nlon + (b + 1) % nlon, a + (b + 1) % nlon],
                     -1).reshape(-1, 4)
    return np.asarray(center, float) + radius * pts, quads.astype(np.int64)


def box_surface(center, half_size) -> tuple[np.ndarray, np.ndarray]:
    """An axis-aligned box's 8 corners [m] and its 6 faces (quads, outward by the
    right-hand rule)."""
    s = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                  [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
    faces = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6],
                      [1, 2, 6, 5], [0, 4, 7, 3]], np.int64)
    return np.asarray(center, float) + s * np.asarray(half_size, float), faces


def _surface_mesh(kind: str, sim, shapes: list[tuple[int, np.ndarray, np.ndarray]]
                  ) -> meshio.Mesh:
    pts, quads, wall = [], [], []
    for w, x, q in shapes:
        quads.append(q + sum(len(a) for a in pts))
        pts.append(x)
        wall += [w] * len(q)
    wall = np.array(wall, np.int64)
    walls = sim.walls
    force = np.array([walls[w].force for w in wall], float).reshape(-1, 3)
    vel = {w: walls[w].velocities(np.array([float(sim.time)]))[0] for w in set(wall.tolist())}
    velocity = np.array([vel[w] for w in wall], float).reshape(-1, 3)
    x = np.concatenate(pts) if pts else np.zeros((0, 3))
    cells = np.concatenate(quads) if quads else np.zeros((0, 4), np.int64)
    return _mesh(kind, sim, x, "quad", cells, units=UNITS3,
                 cell_data={"wall": wall, "force": force, "velocity": velocity})


def wall_mesh(sim) -> meshio.Mesh:
    """The plane walls as quads over the particles' extent (``plane_quad``), cell data
    ``wall``, ``force`` [N], ``velocity`` [m/s]."""
    p = sim.particles
    return _surface_mesh("walls", sim, [
        (w, plane_quad(wall, p.x, p.radius), np.array([[0, 1, 2, 3]], np.int64))
        for w, wall in enumerate(sim.walls) if isinstance(wall, PlaneWall)])


def body_mesh(sim) -> meshio.Mesh:
    """The driven spheres and boxes as quad surfaces, cell data ``wall``, ``force`` [N],
    ``velocity`` [m/s]."""
    shapes = []
    for w, wall in enumerate(sim.walls):
        if isinstance(wall, DrivenSphere):
            shapes.append((w, *sphere_surface(wall.point, wall.radius)))
        elif isinstance(wall, DrivenBox):
            shapes.append((w, *box_surface(wall.point, wall.half_size)))
    return _surface_mesh("bodies", sim, shapes)


def write_frame(sim, folder: str | os.PathLike, index: int,
                reference: np.ndarray | None = None) -> list[Path]:
    """Write ``particles_{index:06d}.vtu`` and ``contacts_…`` (and ``bonds_…`` with bonds,
    ``walls_…`` with plane walls, ``bodies_…`` with driven bodies) of the 3D simulation
    ``sim`` into ``folder`` (created if needed), each atomically; returns their paths.
    ``reference`` (n, 3) [m]: the positions by particle id that ``displacement`` is measured
    from (none: no such field).
    The forces are those of the last evaluation (``sim.run``, ``sim.compute_forces``)."""
    meshes = {"particles": particle_mesh(sim, reference), "contacts": contact_mesh(sim)}
    if len(sim.bonds):
        meshes["bonds"] = bond_mesh(sim)
    if any(isinstance(w, PlaneWall) for w in sim.walls):
        meshes["walls"] = wall_mesh(sim)
    if any(isinstance(w, DrivenSphere | DrivenBox) for w in sim.walls):
        meshes["bodies"] = body_mesh(sim)
    return write_meshes(folder, index, meshes)


class VTKSeries:
    """A ``run`` callback writing a VTK time series of a 3D simulation into ``folder``:
    each call writes frame ``index`` = the number of frames so far (``write_frame``) and
    (re)writes ``{name}_particles.pvd``, ``{name}_contacts.pvd`` (and ``_walls``,
    ``_bodies``), which ParaView opens as time series. ``sim.run(steps, VTKSeries(out),
    every=k)`` writes a frame every k steps and after the last; call it once before for the
    initial state.

    Parameters
    ----------
    folder : str or os.PathLike
        The folder of the frames and ``.pvd`` files (created if needed).
    name : str, optional
        The ``.pvd`` files' prefix (a file name, no folder); default ``"frames"``.
    reference : numpy.ndarray, optional
        Positions [m] (n, 3) by particle id: write ``displacement`` from them.
    """

    def __init__(self, folder: str | os.PathLike, name: str = "frames",
                 reference: np.ndarray | None = None):
        self.series = PvdSeries(folder, name)
        self.folder = self.series.folder
        self.reference = None if reference is None else np.array(reference, float)
        self.frames: list[list[Path]] = []

    def __call__(self, sim) -> list[Path]:
        """Write the frame of ``sim``'s current state and update the series; returns the
        frame's files."""
        files = write_frame(sim, self.folder, len(self.frames), self.reference)
        self.series.add(sim.time, files)
        self.frames.append(files)
        return files

    def pvd(self, kind: str = "particles") -> Path:
        """The ``.pvd`` file of one kind of frame file (``particles``, ``contacts``,
        ``bonds``, ``walls``, ``bodies``)."""
        return self.series.path(kind)


__all__ = ["BODY_AXIS", "SPHERE_SEGMENTS", "UNITS3", "PvdSeries", "VTKSeries", "body_mesh",
           "bond_mesh",
           "box_surface", "contact_mesh", "particle_mesh", "plane_quad", "sphere_surface",
           "wall_mesh", "write_frame"]
