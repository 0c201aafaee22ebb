"""VTK output for ParaView: one set of VTU files per frame (meshio, XML binary, zlib) and
``.pvd`` time series.

``write_frame(sim, folder, index)`` writes, each atomically (temporary file, fsync, rename),

* ``particles_{index:06d}.vtu``: one vertex cell per particle at its centre (z = 0); point
  data ``id``, ``radius`` [m], ``velocity`` [m/s] (3-vector, z = 0), ``omega`` [rad/s],
  ``theta`` [rad], ``force`` [N] (3-vector, z = 0), ``torque`` [N m], ``mass`` [kg],
  ``material`` (index into ``sim.materials``), ``dof`` (bits FIX_X=1 | FIX_Y=2 | FIX_ROT=4),
  ``stress`` [Pa] (9 components, the 3 x 3 tensor row by row, zz = 0: each disk's Love–Weber
  stress, the sum of (x_c - x_p) ⊗ f over its interactions divided by the disk's own volume
  π r² t, tension-positive; ``bondem.measure.particles``: Σ_p σ_p π r_p² = σ A of the whole
  sample) and, when ``write_frame`` is given a ``reference``, ``displacement`` [m] (3-vector,
  x - x_ref; in a periodic cell the minimum image of it: right while |u| < half the cell);
* ``bonds_{index:06d}.vtu``: the particle centres as points (point k = particle id k), one
  line cell per bond, intact or broken, between its particles; cell data ``bond`` (index
  into ``sim.bonds``), ``i``, ``j`` (particle ids), ``fn`` [N] (tension positive), ``ft``
  [N], ``moment`` [N m] (the conjugates of dn, dt, theta, as ``sim.bonds``), ``dn`` [m], ``dt`` [m],
  ``theta`` [rad] (eqs. 4-6), ``kappa`` (eq. 8, < 0 intact), ``damage`` η, ``intact``
  (UInt8: 1 intact, 0 broken; VTK has no boolean), the strengths ``fn_c``, ``fc_c``, ``ft_c``
  [N] and ``m_c`` [N m] (tensile, compressive (inf: none), shear, moment, as
  ``sim.bonds.strength``), ``break_time`` [s] (the last failure; NaN while intact) and
  ``mode``, the failure mode code:

  ====  ===========
  code  mode
  ====  ===========
  0     none (intact)
  1     tension
  2     compression
  3     shear
  4     moment
  5     mixed
  ====  ===========

  (``MODE_CODES`` below; the same as ``bondem.bonds.criteria.MODE_NAMES``);
* ``contacts_{index:06d}.vtu``: the same points, one line cell per touching non-bonded pair
  of ``sim.contacts()`` (the contact list of the last run or ``compute_forces``); cell data
  ``i``, ``j``, ``overlap`` [m] (normal overlap, > 0), ``ft`` [N] (tangential force),
  ``moment`` [N m] (rolling moment), ``dmax`` [m] (Luding's memory) and ``fn`` [N] (normal
  force, repulsive positive, re-evaluated as ``bondem.measure`` does);
* ``walls_{index:06d}.vtu`` (when the simulation has walls): one line cell per wall contact
  from the particle's centre to its contact point on the wall; cell data ``particle`` (id),
  ``wall`` (index into ``sim.walls``), ``overlap`` [m], ``fn`` [N] (repulsive positive),
  ``ft`` [N], ``moment`` [N m].
* ``bodies_{index:06d}.vtu`` (when the simulation has rigid bodies: ``walls.Box``,
  ``walls.Circle``): each body's outline as a closed loop of line cells; cell data ``wall``
  (index into ``sim.walls``), ``fx``, ``fy`` [N] (the force of the particles on it).

Every file has field data: ``TimeValue`` [s], ``step``, ``empty``, one ``unit:NAME [UNIT]``
per array (value: the unit as UTF-8 bytes; ``-``: none; ``UNITS`` below) and, in bonds files,
``mode CODE: NAME`` for each failure mode (value: CODE).

In a periodic cell (``sim.cell``) the particles are written wrapped into the cell, followed
by the images of those that cross its sides (point data ``image`` = 1, the real ones 0;
``id`` is the particle's), so that ParaView shows an unbroken sample; bond and contact lines
run from particle i to the nearest image of j (the points after the particles' are those
image ends); and ``cell_{index:06d}.vtu`` holds the cell's outline (four line cells).

Arrays are written with their own dtype (float64, int64), so they read back exactly. A frame
with no bond, contact or wall contact still has its file: meshio 5.3 reads no VTU file with
zero cells (nor with zero points), so such a file holds one placeholder cell, a degenerate
line from point 0 to itself (a vertex for particles; a point at the origin if there is no
point) with cell data NaN (floats), -1 (signed integers) or 0 (unsigned), and field data
``empty`` = 1; VTK (ParaView) draws nothing for it.

``PvdSeries(folder, name)`` keeps the time series: ``add(time, files)`` (re)writes
``{name}_particles.pvd``, ``{name}_bonds.pvd`` and ``{name}_contacts.pvd`` (one ``.pvd`` per
kind of file, the kind being the file name before ``_{index}.vtu``), each listing every frame
so far with its time. One file per kind is what ParaView opens most simply: each is a plain
unstructured-grid time series with its own arrays and representation (a single ``.pvd`` with
three parts would open as one multiblock dataset to split with Extract Block).

In ParaView: open ``{name}_particles.pvd``, representation *Point Gaussian*, *Scale By Array*
``radius`` with *Gaussian Radius* 1 and shader preset *Plain circle* (or a *Glyph* filter,
2D glyph *Circle*, scale array ``radius``, scale factor 2): disks at their true size. Open
``{name}_bonds.pvd`` and colour the lines by ``damage`` or ``mode``, *Threshold* on
``intact`` to see cracks; ``{name}_contacts.pvd`` coloured by ``overlap`` shows the force
chains.

The writer (``write_meshes``: frame names, atomic writes, field data, placeholder cells)
and ``PvdSeries`` serve the 3D frames of ``bondem.spheres.vtk`` too.
"""

from __future__ import annotations

import glob
import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

import meshio
import numpy as np

from ..bonds import layout as BL
from ..bonds.criteria import MODE_NAMES
from ..validation import BondemInputError
from .atomic import atomic_path, atomic_write, register
from .paths import inside

MODE_CODES = dict(enumerate(MODE_NAMES))  # failure mode code -> name, the ``mode`` cell data
KINDS = ("particles", "bonds", "contacts")  # every frame; "walls", "bodies", "cell" when
# present
UNITS = {  # the unit of each array [SI]; "-": none (field data ``unit:NAME [UNIT]``)
    "particles": {"radius": "m", "velocity": "m/s", "omega": "rad/s", "theta": "rad",
                  "force": "N", "torque": "N m", "mass": "kg", "stress": "Pa",
                  "displacement": "m"},
    "bonds": {"fn": "N", "ft": "N", "moment": "N m", "dn": "m", "dt": "m", "theta": "rad",
              "fn_c": "N", "fc_c": "N", "ft_c": "N", "m_c": "N m", "break_time": "s"},
    "contacts": {"overlap": "m", "ft": "N", "moment": "N m", "dmax": "m", "fn": "N"},
    "walls": {"overlap": "m", "fn": "N", "ft": "N", "moment": "N m"},
    "bodies": {"fx": "N", "fy": "N"},
    "cell": {},
}


def _xyz(a: np.ndarray) -> np.ndarray:
    """2D rows (n, 2) as 3D points (z = 0); 3D rows (n, 3) as they are."""
    if a.shape[1] == 3:
        return a
    out = np.zeros((a.shape[0], 3), dtype=a.dtype)
    out[:, :2] = a
    return out


_VTK_TYPES = {"f": "Float64", "i": "Int64", "u": "UInt8"}


def _field_xml(field_data: dict[str, np.ndarray]) -> bytes:
    """The ``<FieldData>`` element (ASCII arrays: float64 as repr, exact; int64; uint8)."""
    fd = ET.Element("FieldData")
    for name, a in field_data.items():
        a = np.asarray(a).ravel()
        da = ET.SubElement(fd, "DataArray", type=_VTK_TYPES[a.dtype.kind], Name=name,
                           NumberOfTuples=str(a.shape[0]), format="ascii")
        da.text = " ".join(repr(float(v)) if a.dtype.kind == "f" else str(int(v)) for v in a)
    return ET.tostring(fd)


def _write_vtu(path: Path, mesh: meshio.Mesh) -> Path:
    # meshio 5.3 reads FieldData but does not write it: it goes in before the Piece
    with atomic_path(path) as tmp:
        meshio.write(tmp, mesh, file_format="vtu", binary=True, compression="zlib")
        if mesh.field_data:
            data = Path(tmp).read_bytes()
            tag = b"<UnstructuredGrid>"
            if data.count(tag) != 1:
                raise RuntimeError(f"{path}: meshio wrote no single {tag.decode()}")
            Path(tmp).write_bytes(data.replace(tag, tag + _field_xml(mesh.field_data)))
    return path


def _filler(a: np.ndarray) -> np.ndarray:
    """One placeholder row like ``a``: NaN (floats), -1 (signed integers), 0 (unsigned)."""
    fill = np.nan if a.dtype.kind == "f" else (-1 if a.dtype.kind == "i" else 0)
    return np.full((1, *a.shape[1:]), fill, a.dtype)


def _field_data(kind: str, names: Iterable[str], sim, units: dict | None = None
                ) -> dict[str, np.ndarray]:
    """Field data of every file: ``TimeValue`` [s], ``step``, ``empty`` (0; 1: the
    placeholder cell of a file with nothing to draw), ``unit:NAME [UNIT]`` for each array
    (value: the unit's UTF-8 bytes; ``units``: the table of units by kind, default
    ``UNITS``) and, in bonds files, ``mode CODE: NAME`` (value: CODE)."""
    fd = {"TimeValue": np.array([float(sim.time)]), "step": np.array([int(sim.step)], np.int64),
          "empty": np.zeros(1, np.uint8)}
    for name in names:
        unit = (UNITS if units is None else units)[kind].get(name, "-")
        fd[f"unit:{name} [{unit}]"] = np.frombuffer(unit.encode(), np.uint8).copy()
    if kind == "bonds":
        for code, mode in MODE_CODES.items():
            fd[f"mode {code}: {mode}"] = np.array([code], np.int64)
    return fd


def _mesh(kind: str, sim, points: np.ndarray, cell_type: str, cells: np.ndarray,
          point_data: dict | None = None, cell_data: dict | None = None,
          units: dict | None = None) -> meshio.Mesh:
    """A mesh with its field data; with no cell, one placeholder cell (a degenerate line
    or a vertex on point 0, with a placeholder point if there is none) whose cell and point
    data are ``_filler`` values, and field data ``empty`` = 1: meshio 5.3 reads no VTU file
    with zero cells. ``points``: (n, 2) (2D: z = 0) or (n, 3); ``units``: the table of
    units by kind (default ``UNITS``; ``bondem.spheres.vtk`` passes its own)."""
    point_data = {k: np.ascontiguousarray(v) for k, v in (point_data or {}).items()}
    cell_data = {k: np.ascontiguousarray(v) for k, v in (cell_data or {}).items()}
    fd = _field_data(kind, [*point_data, *cell_data], sim, units)
    if cells.shape[0] == 0:
        fd["empty"][0] = 1
        if points.shape[0] == 0:
            points = np.zeros((1, points.shape[1] if points.ndim == 2 else 2))
            point_data = {k: _filler(v) for k, v in point_data.items()}
        cells = np.zeros((1, cells.shape[1]), np.int64)
        cell_data = {k: _filler(v) for k, v in cell_data.items()}
    return meshio.Mesh(_xyz(points), [(cell_type, cells)], point_data=point_data,
                       cell_data={k: [v] for k, v in cell_data.items()}, field_data=fd)


frame_mesh = _mesh  # the shared builder of a frame's mesh (also ``bondem.spheres.vtk``'s)


def _interactions(sim) -> dict | None:
    """``measure_particles.interactions`` (None without particles)."""
    from ..measure.particles import interactions

    return interactions(sim) if sim.particles.n else None


def _displacement(sim, reference: np.ndarray) -> np.ndarray:
    p = sim.particles
    ref = np.asarray(reference, float)
    if ref.shape != (p.n, 2):
        raise BondemInputError(f"reference: shape {ref.shape}; expected ({p.n}, 2), the "
                               "positions by particle id")
    u = p.x - ref[p.id]
    return u if sim.cell is None else sim.cell.minimum_image(u).reshape(-1, 2)


def particle_mesh(sim, reference: np.ndarray | None = None,
                  it: dict | None = None) -> meshio.Mesh:
    """The particles as vertex cells with their point data (see the module docstring);
    ``reference`` (n, 2) [m]: the positions, by id, ``displacement`` is measured from;
    ``it``: ``measure_particles.interactions(sim)`` if already computed."""
    p = sim.particles
    it = _interactions(sim) if it is None else it
    stress = np.zeros((p.n, 3, 3))
    if it is not None:
        stress[:, :2, :2] = it["stress"]
    point_data = {"id": p.id, "radius": p.radius, "velocity": _xyz(p.v), "omega": p.omega,
                  "theta": p.theta, "force": _xyz(p.force), "torque": p.torque, "mass": p.mass,
                  "material": p.material, "dof": p.dof, "stress": stress.reshape(p.n, 9)}
    if reference is not None:
        point_data["displacement"] = _xyz(_displacement(sim, reference))
    x = p.x
    if sim.cell is not None:
        x, rows, pos = sim.cell.images()
        point_data = {k: np.concatenate([v, v[rows]]) for k, v in point_data.items()}
        point_data["image"] = np.r_[np.zeros(p.n, np.uint8), np.ones(len(rows), np.uint8)]
        x = np.concatenate([x, pos])
    n = x.shape[0]
    return _mesh("particles", sim, x, "vertex", np.arange(n, dtype=np.int64).reshape(n, 1),
                 point_data=point_data)


def cell_mesh(sim) -> meshio.Mesh:
    """The periodic cell's outline: its four corners, four line cells."""
    corners = sim.cell.outline()
    lines = np.array([[0, 1], [1, 2], [2, 3], [3, 0]], np.int64)
    return _mesh("cell", sim, corners, "line", lines)


def body_mesh(sim) -> meshio.Mesh:
    """The rigid bodies (``walls.Box``, ``walls.Circle``) as their outlines (closed line
    loops), cell data ``wall`` (index into ``sim.walls``) and the force on it (fx, fy)."""
    pts, lines, data = [], [], {"wall": [], "fx": [], "fy": []}
    for w, wall in enumerate(sim.walls):
        if not hasattr(wall, "outline"):
            continue
        ring = wall.outline()
        k0 = sum(len(q) for q in pts)
        idx = k0 + np.arange(len(ring))
        lines.append(np.column_stack([idx, np.roll(idx, -1)]))
        pts.append(ring)
        for key, v in (("wall", w), ("fx", wall.force[0]), ("fy", wall.force[1])):
            data[key] += [v] * len(ring)
    x = np.concatenate(pts) if pts else np.zeros((0, 2))
    cells = np.concatenate(lines).astype(np.int64) if lines else np.zeros((0, 2), np.int64)
    return _mesh("bodies", sim, x, "line", cells,
                 cell_data={"wall": np.array(data["wall"], np.int64),
                            "fx": np.array(data["fx"], float),
                            "fy": np.array(data["fy"], float)})


def _rows_of(sim) -> np.ndarray:
    """Point row of each particle id (the arrays are in id order between runs)."""
    p = sim.particles
    rows = np.empty(p.n, np.int64)
    rows[p.id] = np.arange(p.n)
    return rows


def _line_mesh(kind: str, sim, i: np.ndarray, j: np.ndarray, cell_data: dict) -> meshio.Mesh:
    rows = _rows_of(sim)
    x = sim.particles.x
    lines = np.column_stack([rows[i], rows[j]]).astype(np.int64).reshape(-1, 2)
    if sim.cell is not None:  # to the nearest image of j, an extra point per line
        x = sim.cell.wrap(x)
        ends = x[rows[i]] - sim.cell.minimum_image(x[rows[i]] - x[rows[j]]).reshape(-1, 2)
        lines[:, 1] = x.shape[0] + np.arange(lines.shape[0])
        x = np.concatenate([x, ends])
    return _mesh(kind, sim, x, "line", lines, cell_data=cell_data)


def _break_times(sim) -> np.ndarray:
    """Time [s] of each bond's (last) failure; NaN for the intact ones."""
    b = sim.bonds
    t = np.full(len(b), np.nan)
    br = sim.breaks
    if len(br["bond"]):
        last = len(br["bond"]) - 1 - np.unique(br["bond"][::-1], return_index=True)[1]
        t[br["bond"][last]] = br["time"][last]
    t[b.intact] = np.nan  # re-formed bonds
    return t


def bond_mesh(sim) -> meshio.Mesh:
    """Every bond as a line cell between its particles' centres, with its cell data."""
    b = sim.bonds
    s = b.strength
    i, j = b.i.astype(np.int64), b.j.astype(np.int64)  # (the table is int32; files Int64)
    data = {"bond": np.arange(len(b), dtype=np.int64), "i": i, "j": j, "fn": b.fn,
            "ft": b.ft, "moment": b.moment, "dn": b.dn, "dt": b.dt, "theta": b.theta,
            "kappa": b.kappa, "damage": b.damage, "intact": b.intact.astype(np.uint8),
            "mode": b.int[:, BL.I_MODE].astype(np.int64), "fn_c": s[:, 0], "fc_c": s[:, 1],
            "ft_c": s[:, 2], "m_c": s[:, 3], "break_time": _break_times(sim)}
    return _line_mesh("bonds", sim, i, j, data)


def contact_mesh(sim, it: dict | None = None) -> meshio.Mesh:
    """Every touching non-bonded pair of ``sim.contacts()`` as a line cell, with its normal
    force ``fn`` (``it``: ``measure_particles.interactions(sim)`` if already computed)."""
    c = sim.contacts()
    it = _interactions(sim) if it is None else it
    c["fn"] = it["contact_fn"] if it is not None else np.zeros(0)
    return _line_mesh("contacts", sim, c["i"], c["j"], c)


def wall_mesh(sim, it: dict | None = None) -> meshio.Mesh:
    """Every wall contact as a line cell from the particle's centre (points 0..m-1) to its
    contact point on the wall (points m..2m-1), with its cell data."""
    it = _interactions(sim) if it is None else it
    if it is None:
        it = {k: np.zeros(0, np.int64 if k in ("wall_particle", "wall") else float)
              for k in ("wall_particle", "wall", "wall_overlap", "wall_fn", "wall_ft",
                        "wall_moment")} | {"wall_point": np.zeros((0, 2))}
    ids = it["wall_particle"]
    m = ids.shape[0]
    x = np.concatenate([sim.particles.x[_rows_of(sim)[ids]], it["wall_point"]])
    lines = np.column_stack([np.arange(m), m + np.arange(m)]).astype(np.int64)
    data = {"particle": ids, "wall": it["wall"], "overlap": it["wall_overlap"],
            "fn": it["wall_fn"], "ft": it["wall_ft"], "moment": it["wall_moment"]}
    return _mesh("walls", sim, x, "line", lines, cell_data=data)


def write_frame(sim, folder: str | os.PathLike, index: int,
                reference: np.ndarray | None = None) -> list[Path]:
    """Write ``particles_{index:06d}.vtu``, ``bonds_…``, ``contacts_…`` (and ``walls_…``
    when the simulation has walls, ``cell_…`` in a periodic cell) into ``folder`` (created
    if needed), each atomically; returns their paths. ``reference`` (n, 2) [m]: the
    positions by particle id that ``displacement`` is measured from (none: no such field).
    The forces are those of the last evaluation (``sim.run``, ``sim.compute_forces``)."""
    _check_index(index)
    it = _interactions(sim)
    meshes = {"particles": particle_mesh(sim, reference, it), "bonds": bond_mesh(sim),
              "contacts": contact_mesh(sim, it)}
    if sim.walls:
        meshes["walls"] = wall_mesh(sim, it)
    if any(hasattr(w, "outline") for w in sim.walls):
        meshes["bodies"] = body_mesh(sim)
    if sim.cell is not None:
        meshes["cell"] = cell_mesh(sim)
    return write_meshes(folder, index, meshes)


def _check_index(index) -> None:
    if isinstance(index, bool) or not isinstance(index, int | np.integer) or index < 0:
        raise BondemInputError(f"index={index!r}: must be an integer >= 0")


def write_meshes(folder: str | os.PathLike, index: int,
                 meshes: dict[str, meshio.Mesh]) -> list[Path]:
    """Write one frame's meshes, ``{kind: mesh}``, as ``{kind}_{index:06d}.vtu`` in
    ``folder`` (created if needed), each atomically (temporary file, fsync, rename), listed
    first in the manifest of a recorded run folder; returns their paths. A kind is a plain
    name of letters (the frame names ``bondem.scenarios.out_folder`` accepts). Shared by
    ``write_frame`` and the 3D ``bondem.spheres.vtk.write_frame``."""
    _check_index(index)
    for kind in meshes:
        if not (isinstance(kind, str) and kind.isascii() and kind.isalpha()):
            raise BondemInputError(f"kind={kind!r}: a frame kind is a plain name of letters")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / f"{kind}_{int(index):06d}.vtu" for kind in meshes]
    register(*paths)  # a recorded run folder's manifest: one rewrite for the frame
    return [_write_vtu(path, mesh) for path, mesh in zip(paths, meshes.values(), strict=True)]


_FRAME = re.compile(r"^(?P<kind>.+)_(?P<index>\d+)\.vtu$")


def _kind(path: Path) -> str:
    m = _FRAME.match(path.name)
    return m["kind"] if m else path.stem


class PvdSeries:
    """A ParaView time series in ``folder``: ``add(time, files)`` records a frame and
    (re)writes, atomically, ``{name}_{kind}.pvd`` for each kind of file (``particles``,
    ``bonds``, ``contacts``: the name before ``_{index}.vtu``), listing every frame so far.
    Adding a file already listed replaces its entry (a frame written again after a restart).
    ``PvdSeries.read(folder, name, until)`` picks up the files an earlier run wrote."""

    def __init__(self, folder: str | os.PathLike, name: str = "frames"):
        if not isinstance(name, str) or not name or "/" in name or "\\" in name:
            raise BondemInputError(f"name={name!r}: expected a file name without folders")
        self.folder = Path(folder)
        self.name = name
        self.entries: dict[str, list[tuple[float, str]]] = {}

    def path(self, kind: str) -> Path:
        """The ``.pvd`` file of one kind of frame file."""
        return self.folder / f"{self.name}_{kind}.pvd"

    def add(self, time: float, files: Iterable[str | os.PathLike], write: bool = True
            ) -> list[Path]:
        """Record the frame ``files`` at ``time`` [s] and rewrite the ``.pvd`` files of their
        kinds (returned); ``write=False`` only records (then call ``write()`` once: cheaper
        when re-adding many frames)."""
        t = float(time)
        if not math.isfinite(t):
            raise BondemInputError(f"time={time!r}: must be finite")
        files = [Path(f) for f in files]
        if not files:
            raise BondemInputError("files: no file given")
        kinds = []
        for f in files:
            kind = _kind(f)
            rel = Path(os.path.relpath(os.path.abspath(f),
                                       os.path.abspath(self.folder))).as_posix()
            entries = self.entries.setdefault(kind, [])
            entries[:] = [e for e in entries if e[1] != rel]
            entries.append((t, rel))
            if kind not in kinds:
                kinds.append(kind)
        return [self._write(kind) for kind in kinds] if write else []

    def write(self) -> list[Path]:
        """(Re)write the ``.pvd`` file of every kind recorded; returns them."""
        return [self._write(kind) for kind in self.entries]

    def _write(self, kind: str) -> Path:
        # meshio has no .pvd writer: the few lines of this XML collection are written here
        root = ET.Element("VTKFile", type="Collection", version="0.1",
                          byte_order="LittleEndian")
        coll = ET.SubElement(root, "Collection")
        for t, rel in self.entries[kind]:
            ET.SubElement(coll, "DataSet", timestep=repr(t), group="", part="0", file=rel)
        ET.indent(root)
        data = ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"
        self.folder.mkdir(parents=True, exist_ok=True)
        atomic_write(self.path(kind), data)
        return self.path(kind)

    @classmethod
    def read(cls, folder: str | os.PathLike, name: str = "frames",
             until: float | None = None) -> PvdSeries:
        """The series already on disk (``{name}_*.pvd`` in ``folder``), keeping the frames
        at times <= ``until`` (the time of the checkpoint a run resumes from). Every
        ``file=`` entry must name a file inside ``folder`` (relative, no ``..``, not through
        a link out of it: ``bondem.io.paths``), else ``BondemInputError``: what a series
        lists is rewritten into its ``.pvd`` files, never a path to write or delete."""
        series = cls(folder, name)
        for p in sorted(series.folder.glob(f"{glob.escape(name)}_*.pvd")):
            kind = p.name[len(name) + 1: -len(".pvd")]
            try:
                root = ET.parse(p).getroot()
                entries = [(float(d.get("timestep")), d.get("file"))
                           for d in root.iter("DataSet")]
            except (ET.ParseError, TypeError, ValueError) as e:
                raise BondemInputError(f"{p}: not a readable .pvd file ({e})") from None
            for k, (_, rel) in enumerate(entries):
                what = f"{p}: DataSet {k} file"
                if not isinstance(rel, str) or Path(rel).is_absolute() or ".." in Path(
                        rel).parts:
                    raise BondemInputError(f"{what}={rel!r}: expected a name relative to "
                                           f"{series.folder}, without '..'")
                inside(series.folder, rel, what)
            series.entries[kind] = [e for e in entries if until is None or e[0] <= until]
        return series


__all__ = ["KINDS", "MODE_CODES", "UNITS", "PvdSeries", "body_mesh", "bond_mesh", "cell_mesh",
           "contact_mesh", "frame_mesh", "particle_mesh", "wall_mesh", "write_frame",
           "write_meshes"]
