"""The periodic cell of a ``Simulation``: ``set_cell`` and the ``cell`` view (geometry,
velocity gradient, strain, Love–Weber stress). The formulation and the kernels' helpers are
in ``bondem.periodic_cell.cell``; the search in ``bondem.periodic_cell.neighbors``.

``Simulation`` inherits ``PeriodicMixin`` (as ``RunContext``): the cell's state is the one
array ``sim._cellv`` (empty without a cell), saved by checkpoints with the rest.
"""

from __future__ import annotations

import numpy as np

from ..validation import BondemInputError, finite_array
from . import cell as C
from .control import CellControl, inertial_number


def _matrix(name: str, value) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise BondemInputError(f"{name}={value!r:.80}: expected a 2x2 matrix of numbers"
                               ) from None
    if a.shape != (2, 2):
        raise BondemInputError(f"{name}: expected a 2x2 matrix, got shape {a.shape}")
    finite_array(name, a, (2,), 2)
    return a


class PeriodicCell:
    """The simulation's periodic cell (``sim.cell``), a view: the state lives in the
    simulation. Tensors are 2x2 arrays, row-major, tension-positive stresses [Pa]."""

    def __init__(self, sim):
        self._sim = sim

    @property
    def _v(self) -> np.ndarray:
        return self._sim._cellv

    @property
    def h(self) -> np.ndarray:
        """Cell matrix [m]: its columns are the cell vectors a1, a2 (after Lees–Edwards
        remaps, an equivalent basis of the same lattice)."""
        return C.matrix(self._v, C.CV_H)

    @property
    def area(self) -> float:
        """Cell area |det h| [m²]."""
        return abs(float(np.linalg.det(self.h)))

    @property
    def velocity_gradient(self) -> np.ndarray:
        """L [1/s]: dx/dt = L x of the affine field, dh/dt = L h. Simple shear at rate γ̇
        is [[0, γ̇], [0, 0]] (x velocity growing with y)."""
        return C.matrix(self._v, C.CV_L)

    @velocity_gradient.setter
    def velocity_gradient(self, value) -> None:
        self._v[C.CV_L:C.CV_L + 4] = _matrix("velocity_gradient", value).ravel()

    @property
    def deformation_gradient(self) -> np.ndarray:
        """F [-] since ``set_cell``: h = F h0 up to remaps (integrated with the cell)."""
        return C.matrix(self._v, C.CV_F)

    def strain(self, kind: str = "small") -> np.ndarray:
        """Strain since ``set_cell``, tension-positive: ``"small"``, sym(F) - I; or
        ``"log"``, the Hencky strain ½ ln(F Fᵀ) (exact for large stretches)."""
        f = self.deformation_gradient
        if kind == "small":
            return 0.5 * (f + f.T) - np.eye(2)
        if kind == "log":
            w, q = np.linalg.eigh(f @ f.T)
            return (q * (0.5 * np.log(w))) @ q.T
        raise BondemInputError(f"kind={kind!r}: expected 'small' or 'log'")

    @property
    def remaps(self) -> int:
        """Lees–Edwards remaps of the cell basis so far."""
        return int(self._v[C.CV_NREMAP])

    def stress(self) -> dict[str, np.ndarray]:
        """Love–Weber stress of the cell [Pa], tension-positive, σ = W/(A t):

        ``contacts`` and ``bonds``: W = Σ f_i ⊗ (x_j + h s - x_i) over the pairs, at the
        last force evaluation (a run's last step, or ``compute_forces``; not symmetrised:
        its antisymmetric part is the sum of the couples, nil at equilibrium);
        ``kinetic``: -Σ m v ⊗ v of the fluctuating velocities (reported apart, now);
        ``static`` = contacts + bonds, ``total`` = static + kinetic."""
        sim = self._sim
        vol = self.area * sim.thickness
        wc = C.matrix(self._v, C.CV_VIRC)
        wb = C.matrix(self._v, C.CV_VIRB)
        p = sim.particles
        wk = -np.einsum("i,ia,ib->ab", p.mass, p.v, p.v)
        out = {"contacts": wc / vol, "bonds": wb / vol, "kinetic": wk / vol}
        out["static"] = out["contacts"] + out["bonds"]
        out["total"] = out["static"] + out["kinetic"]
        return out

    def control(self, xx=None, yy=None, xy=None, every: int = 20, **others) -> None:
        """Control each component of the cell: a rate [1/s] (or ``bondem.StrainRate``) of
        L_xx, L_yy or the shear rate L_xy, or a ``bondem.Stress`` target [Pa] of σ_xx,
        σ_yy, σ_xy (tension-positive) reached by a servo every ``every`` steps; an omitted
        component is held at rate 0 (``bondem.periodic_cell.control``). Each control instant costs
        a pass over the contacts and a return to Python: ``every`` = 10-20 keeps a stress
        within 1 % through the events of a 400-disk sample; larger samples fluctuate less."""
        ctl = CellControl(every, xx=xx, yy=yy, xy=xy, **others)
        ctl.apply_rates(self._v)
        self._sim._cell_control = ctl

    @property
    def controller(self) -> CellControl | None:
        """The controller set by ``control`` (None: L as set by hand)."""
        return self._sim._cell_control

    def inertial_number(self) -> float:
        """Inertial number of the current strain rates (``cell_control.inertial_number``)."""
        return inertial_number(self._sim)

    def deform(self, f) -> None:
        """Apply the homogeneous deformation ``f`` (2x2, det > 0) at once to the cell and
        the particles' positions: h <- f h, x <- f x, F <- f F (rotations and velocities
        are left as they are)."""
        f = _matrix("f", f)
        if not np.linalg.det(f) > 0.0:
            raise BondemInputError(f"f={f.tolist()}: det must be > 0")
        v = self._v
        v[C.CV_H:C.CV_H + 4] = (f @ self.h).ravel()
        v[C.CV_F:C.CV_F + 4] = (f @ self.deformation_gradient).ravel()
        p = self._sim.particles
        p.x = p.x @ f.T
        self._sim._list_valid = False
        self._sim._check_cell_width()

    def images(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(centres wrapped into the cell [m], rows, positions [m] of the images of the disks
        that cross a side of the cell): what a picture of the cell needs to show an unbroken
        sample (a disk overlapping the cell shifted by h s, s in {-1, 0, 1}² less (0, 0))."""
        p = self._sim.particles
        x = self.wrap(p.x)
        h = self.h
        hinv = np.linalg.inv(h)
        u = x @ hinv.T
        margin = p.radius[:, None] * np.linalg.norm(hinv, axis=1)[None, :]
        rows, pos = [np.zeros(0, np.int64)], [np.zeros((0, 2))]
        for sx in (-1, 0, 1):
            for sy in (-1, 0, 1):
                if sx or sy:
                    us = u + (sx, sy)
                    hit = np.all((us + margin > 0.0) & (us - margin < 1.0), axis=1)
                    rows.append(np.flatnonzero(hit))
                    pos.append(x[hit] + h @ np.array([sx, sy], float))
        return x, np.concatenate(rows), np.concatenate(pos)

    def outline(self) -> np.ndarray:
        """The cell's corners (4, 2) [m], counter-clockwise from the origin."""
        h = self.h
        return np.array([[0.0, 0.0], h[:, 0], h[:, 0] + h[:, 1], h[:, 1]])

    def wrap(self, x) -> np.ndarray:
        """Positions (k, 2) [m] brought into the cell (a copy)."""
        return C.wrap(self._v, x)

    def minimum_image(self, d) -> np.ndarray:
        """Nearest images d - h s of short vectors d (k, 2) [m]."""
        return C.minimum_image(self._v, np.atleast_2d(np.asarray(d, float)))


class PeriodicMixin:
    """Mixin of ``Simulation``: the periodic cell (module docstring)."""

    def set_cell(self, h, velocity_gradient=None) -> PeriodicCell:
        """Make the domain the periodic cell spanned by the columns of ``h`` [m] (2x2,
        det > 0, corner at the origin) instead of walls, deforming with
        ``velocity_gradient`` L [1/s] (default 0). Velocities are then fluctuations about
        the affine field L x (SLLOD, see ``bondem.periodic_cell.cell``). The cell must stay at least
        3 x (2 r_max + skin) wide across each pair of sides. Particles are wrapped into it
        at the next run. Not combined with walls, gravity, external loads or prescribed
        DOFs. Returns ``sim.cell``."""
        if self._cellv.shape[0]:
            raise BondemInputError("set_cell: the simulation already has a periodic cell "
                                   "(change sim.cell.velocity_gradient instead)")
        h = _matrix("h", h)
        det = float(np.linalg.det(h))
        if not det > 0.0:
            raise BondemInputError(f"h={h.tolist()}: det h = {det!r}: the cell vectors must "
                                   "span a right-handed parallelogram (det > 0)")
        cv = C.new_state(h)
        if velocity_gradient is not None:
            cv[C.CV_L:C.CV_L + 4] = _matrix("velocity_gradient", velocity_gradient).ravel()
        self._check_no_walls()
        self._cellv = cv
        self._list_valid = False
        if self.particles.n:
            self._check_cell_width()
        return self.cell

    @property
    def cell(self) -> PeriodicCell | None:
        """The periodic cell (``set_cell``), or None for a walled domain."""
        return PeriodicCell(self) if self._cellv.shape[0] else None

    def _check_no_walls(self) -> None:
        if self.walls:
            raise BondemInputError("set_cell: the simulation has walls; a periodic cell "
                                   "replaces them (walls inside the cell are not supported)")
        if np.any(self.gravity != 0.0):
            raise BondemInputError(f"gravity={self.gravity.tolist()}: a periodic cell has "
                                   "no floor; gravity must be (0, 0)")

    def _check_cell_width(self) -> None:
        reach = 2.0 * float(self.particles.radius.max()) + self.skin
        w1, w2 = C.widths(C.matrix(self._cellv, C.CV_H))
        if min(w1, w2) < 3.0 * reach:
            raise BondemInputError(
                f"periodic cell: widths {w1:.6g} x {w2:.6g} m; the cell must be at least "
                f"3 x (2 r_max + skin) = {3.0 * reach:.6g} m wide across each pair of sides")

    def _validate_periodic(self) -> None:
        """Refuse what the periodic kernels do not handle (free particles only)."""
        self._check_no_walls()
        p = self.particles
        if p.n:
            self._check_cell_width()
        for name, bad in (("dof", p.dof != 0), ("ext_force", np.any(p.ext_force != 0, axis=1)),
                          ("ext_torque", p.ext_torque != 0)):
            if np.any(bad):
                k = int(np.argmax(bad))
                raise BondemInputError(
                    f"particles.{name}[{k}]: prescribed DOFs and external loads are not "
                    "supported in a periodic cell (load the cell through "
                    "sim.cell.velocity_gradient)")

    def _cell_images(self) -> np.ndarray:
        """h s of the nine image codes (an empty table without a cell)."""
        img = np.zeros((9 if self._cellv.shape[0] else 0, 2))
        if img.shape[0]:
            C.cell_images(self._cellv, img)
        return img

    def _image_offsets(self, ids: np.ndarray) -> np.ndarray:
        """h s [m] of the minimum image of the second particle of each pair ``ids`` (k, 2)
        (zeros without a cell)."""
        x = self.particles.x
        if not self._cellv.shape[0]:
            return np.zeros((ids.shape[0], 2))
        d = x[ids[:, 0]] - x[ids[:, 1]]
        return d - C.minimum_image(self._cellv, d)

    def _periodic_pairs(self, gap: float) -> np.ndarray:
        """Pairs (k, 2) of ids whose nearest images are closer than r_i + r_j + gap."""
        from .neighbors import periodic_pairs_within

        p = self.particles
        xw = C.wrap(self._cellv, p.x)
        pairs, _ = periodic_pairs_within(xw, p.radius, gap, self._cellv)
        return pairs

    def _steps_before_control(self, k: int) -> int:
        """``k`` cut at the controller's next instant (runs stop there for it)."""
        ctl = self._cell_control
        return k if ctl is None else min(k, ctl.steps_to_next(self.step))

    def _control_cell(self) -> None:
        ctl = self._cell_control
        if ctl is not None and self.step % ctl.every == 0:
            ctl.update(self)

    def _prepare_cell_step(self, dt: float | None = None) -> None:
        """The cell's per-chunk factors for a run at ``dt`` (None: a force probe)."""
        if self._cellv.shape[0]:
            if dt is None:
                C.set_affine(self._cellv)
            else:
                C.set_step(self._cellv, dt)
