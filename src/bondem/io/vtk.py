"""VTK output for ParaView: one set of VTU files per frame (meshio, XML binary, zlib) and
``.pvd`` time series.

``write_frame(sim, folder, index)`` writes, each atomically (temporary file, fsync, rename),

* ``particles_{index:06d}.vtu``: one vertex cell per particle at its centre (z = 0); point
  data ``id``, ``radius`` [m], ``velocity`` [m/s] (3-vector, z = 0), ``omega`` [rad/s],
  ``theta`` [rad], ``force`` [N] (3-vector, z = 0), ``torque`` [N m], ``mass`` [kg],
  ``material`` (index into ``sim.materials``), ``dof`` (bits FIX_X=1 | FIX_Y=2 | FIX_ROT=4);
* ``bonds_{index:06d}.vtu``: the particle centres as points (point k = particle id k), one
  line cell per bond, intact or broken, between its particles; cell data ``bond`` (index
  into ``sim.bonds``), ``i``, ``j`` (particle ids), ``fn`` [N] (tension positive), ``ft``
  [N], ``moment`` [N m] (the conjugates of dn, dt, theta, as ``sim.bonds``), ``dn`` [m], ``dt`` [m],
  ``theta`` [rad] (eqs. 4-6), ``kappa`` (eq. 8, < 0 intact), ``damage`` η, ``intact``
  (UInt8: 1 intact, 0 broken; VTK has no boolean) and ``mode``, the failure mode code:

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
  of ``sim.contacts()`` (the contact list of the last run or ``compute_forces``; walls are
  not drawn); cell data ``i``, ``j``, ``overlap`` [m] (normal overlap, > 0), ``ft`` [N]
  (tangential force), ``moment`` [N m] (rolling moment), ``dmax`` [m] (Luding's memory).

In a periodic cell (``sim.cell``) the particles are written wrapped into the cell, followed
by the images of those that cross its sides (point data ``image`` = 1, the real ones 0;
``id`` is the particle's), so that ParaView shows an unbroken sample; bond and contact lines
run from particle i to the nearest image of j (the points after the particles' are those
image ends); and ``cell_{index:06d}.vtu`` holds the cell's outline (four line cells).

Arrays are written with their own dtype (float64, int64), so they read back exactly. A frame
with no bond or no contact still has its bonds / contacts file, with zero cells (VTK and
ParaView read it; meshio 5.3's reader fails on zero-cell files).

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
from .atomic import atomic_path, atomic_write

MODE_CODES = dict(enumerate(MODE_NAMES))  # failure mode code -> name, the ``mode`` cell data
KINDS = ("particles", "bonds", "contacts")


def _xyz(a: np.ndarray) -> np.ndarray:
    out = np.zeros((a.shape[0], 3), dtype=a.dtype)
    out[:, :2] = a
    return out


def _write_vtu(path: Path, mesh: meshio.Mesh) -> Path:
    with atomic_path(path) as tmp:
        meshio.write(tmp, mesh, file_format="vtu", binary=True, compression="zlib")
    return path


def particle_mesh(sim) -> meshio.Mesh:
    """The particles as vertex cells with their point data (see the module docstring)."""
    p = sim.particles
    point_data = {"id": p.id, "radius": p.radius, "velocity": _xyz(p.v), "omega": p.omega,
                  "theta": p.theta, "force": _xyz(p.force), "torque": p.torque, "mass": p.mass,
                  "material": p.material, "dof": p.dof}
    x = p.x
    if sim.cell is not None:
        x, rows, pos = sim.cell.images()
        point_data = {k: np.concatenate([v, v[rows]]) for k, v in point_data.items()}
        point_data["image"] = np.r_[np.zeros(p.n, np.uint8), np.ones(len(rows), np.uint8)]
        x = np.concatenate([x, pos])
    n = x.shape[0]
    cells = [("vertex", np.arange(n, dtype=np.int64).reshape(n, 1))]
    return meshio.Mesh(_xyz(x), cells, point_data={k: np.ascontiguousarray(v)
                                                   for k, v in point_data.items()})


def cell_mesh(sim) -> meshio.Mesh:
    """The periodic cell's outline: its four corners, four line cells."""
    corners = sim.cell.outline()
    lines = np.array([[0, 1], [1, 2], [2, 3], [3, 0]], np.int64)
    return meshio.Mesh(_xyz(corners), [("line", lines)])


def _rows_of(sim) -> np.ndarray:
    """Point row of each particle id (the arrays are in id order between runs)."""
    p = sim.particles
    rows = np.empty(p.n, np.int64)
    rows[p.id] = np.arange(p.n)
    return rows


def _line_mesh(sim, i: np.ndarray, j: np.ndarray, cell_data: dict) -> meshio.Mesh:
    rows = _rows_of(sim)
    x = sim.particles.x
    lines = np.column_stack([rows[i], rows[j]]).astype(np.int64).reshape(-1, 2)
    if sim.cell is not None:  # to the nearest image of j, an extra point per line
        x = sim.cell.wrap(x)
        ends = x[rows[i]] - sim.cell.minimum_image(x[rows[i]] - x[rows[j]]).reshape(-1, 2)
        lines[:, 1] = x.shape[0] + np.arange(lines.shape[0])
        x = np.concatenate([x, ends])
    return meshio.Mesh(_xyz(x), [("line", lines)],
                       cell_data={k: [np.ascontiguousarray(v)] for k, v in cell_data.items()})


def bond_mesh(sim) -> meshio.Mesh:
    """Every bond as a line cell between its particles' centres, with its cell data."""
    b = sim.bonds
    data = {"bond": np.arange(len(b), dtype=np.int64), "i": b.i, "j": b.j, "fn": b.fn,
            "ft": b.ft, "moment": b.moment, "dn": b.dn, "dt": b.dt, "theta": b.theta,
            "kappa": b.kappa, "damage": b.damage, "intact": b.intact.astype(np.uint8),
            "mode": b.int[:, BL.I_MODE]}
    return _line_mesh(sim, b.i, b.j, data)


def contact_mesh(sim) -> meshio.Mesh:
    """Every touching non-bonded pair of ``sim.contacts()`` as a line cell."""
    c = sim.contacts()
    return _line_mesh(sim, c["i"], c["j"], c)


def write_frame(sim, folder: str | os.PathLike, index: int) -> list[Path]:
    """Write ``particles_{index:06d}.vtu``, ``bonds_…`` and ``contacts_…`` into ``folder``
    (created if needed), each atomically; returns their paths."""
    if isinstance(index, bool) or not isinstance(index, int | np.integer) or index < 0:
        raise BondemInputError(f"index={index!r}: must be an integer >= 0")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    meshes = {"particles": particle_mesh(sim), "bonds": bond_mesh(sim),
              "contacts": contact_mesh(sim)}
    if sim.cell is not None:
        meshes["cell"] = cell_mesh(sim)
    return [_write_vtu(folder / f"{kind}_{int(index):06d}.vtu", mesh)
            for kind, mesh in meshes.items()]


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
        at times <= ``until`` (the time of the checkpoint a run resumes from)."""
        series = cls(folder, name)
        for p in sorted(series.folder.glob(f"{glob.escape(name)}_*.pvd")):
            kind = p.name[len(name) + 1: -len(".pvd")]
            try:
                root = ET.parse(p).getroot()
                entries = [(float(d.get("timestep")), d.get("file"))
                           for d in root.iter("DataSet")]
            except (ET.ParseError, TypeError, ValueError) as e:
                raise BondemInputError(f"{p}: not a readable .pvd file ({e})") from None
            series.entries[kind] = [e for e in entries if until is None or e[0] <= until]
        return series


__all__ = ["KINDS", "MODE_CODES", "PvdSeries", "bond_mesh", "cell_mesh", "contact_mesh",
           "particle_mesh", "write_frame"]
