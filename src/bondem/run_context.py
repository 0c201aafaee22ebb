"""The run context of a ``Simulation``: what a run needs besides the physical state.

It owns the Verlet list and its contact history (``_start``, ``_partner``, ``_hist`` and
their rebuild buffers, the wall history), the internal particle order and its inverse
(``_internal_pid``, ``_pos_of_id``), the fingerprint that tells whether the state changed
since the last run, the kept copies of the arrays a run never writes, the critical-step
cache, the scratch buffers, the thread count, the mixed contact coefficients and the bond
break log buffer; and the steps of a run: enter (validate, reorder, rebuild and probe),
advance in compiled chunks, leave (back to id order).

``Simulation`` inherits it (``RunContext`` is a mixin): the attributes live in the
simulation's ``__dict__``, so a checkpoint, which saves that dict, has one flat, documented
layout (``bondem.io.checkpoint``) and this split changed no file format. The user's API is
in ``simulation.py``; validation of the state before a run in ``state_checks.py``.

Constants
---------
MAX_CHUNK : int
    Steps per compiled call when no callback is due [-] (20 000: bounds the per-step wall
    velocity tables).
PAIRS_PER_PARTICLE : float
    Initial capacity of the Verlet list per particle [-] (4); the list grows on overflow.
RUN_CONSTANT : tuple of str
    The particle arrays a run reads but never writes (a rebuild only reorders them).
DERIVED : tuple of str
    Caches of the run entry, not saved by checkpoints.
SCRATCH : tuple of str
    Buffers remade at each run entry, not saved by checkpoints.
PARALLEL_MIN_PARTICLES : int
    Below this many particles [-] (2000) a run uses one thread unless ``threads`` is given:
    a parallel region costs more than it saves there. Trajectories do not depend on the
    thread count.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import engine, parallel
from .bonds import events as bond_events
from .bonds import layout as BL
from .bonds import table as bond_table
from .neighbors import cell_capacity, suggested_capacity
from .shapes import NGEO
from .state import digest
from .validation import BondemInputError

MAX_CHUNK = 20_000  # steps per compiled call when no callback is due (bounds wall tables)
PAIRS_PER_PARTICLE = 4.0  # initial list capacity; the list grows on overflow
# particle arrays a run reads but never writes (the rebuilds only reorder them)
RUN_CONSTANT = ("ext_force", "radius", "mass", "inertia", "ext_torque", "material", "dof", "id")
DERIVED = ("_kept_ids", "_kept_internal", "_critical_dt_key",
           "_critical_dt_value")  # caches of the run entry, not saved (see _reset_derived)
# remade at each run entry, not saved
SCRATCH = ("_scratch_arrays", "_bij", "_bslot", "_boff", "_bacc", "_bev", "_bperm", "_img")
# below this many particles a run uses one thread unless ``threads`` is given: a parallel
# region costs more than it saves there, and much more on a loaded machine (a thread waits
# for a core); trajectories do not depend on the thread count
PARALLEL_MIN_PARTICLES = 2000


class RunContext:
    """Mixin of ``Simulation``: the run's bookkeeping (see the module's docstring).

    It has no public method: ``Simulation.run``, ``compute_forces``, ``bond`` and the
    outputs call its private steps (enter, advance, leave). Its attributes live in the
    simulation's ``__dict__`` (the layout checkpoints save), less the names of ``SCRATCH``
    and ``DERIVED``, remade by the next run.
    """

    # on: the bond pass visits the bonds in the particles' cell order (``bonds.table``);
    # off: in index order. The same bits either way. Off: measured 2x slower on (the
    # bonded lattice of ``benchmarks/scaling.py --bonded --locality``, 10^5 disks, 1
    # thread, bonds made in cell order or shuffled; a busy 2-core machine): out of index
    # order the particles are near in memory but the bonds' own rows (record, state, bij)
    # are read out of order, which costs more (issue 28 point 2)
    _BOND_LOCALITY = False

    def _flush_breaks(self) -> None:
        n = int(self._blog_info[0])
        if n:
            self._break_rows.append(self._blog[:n].copy())
            self._blog_info[0] = 0

    def _coefficients(self) -> np.ndarray:
        key = (id(self.contact), len(self.materials))
        if key != self._coef_key:
            self._coef = np.ascontiguousarray(self.contact.table(self.materials))
            self._coef_key = key
        return self._coef

    # ------------------------------------------------------------------ neighbour state
    def _init_neighbours(self, n: int, cap: int) -> None:
        nh = self._nhist
        self._start = np.zeros(n + 1, np.int64)
        self._partner = np.zeros(cap, np.int64)
        self._pshift = np.zeros(cap, np.int8)  # image codes of the pairs (periodic cell)
        self._hist = np.zeros((cap, nh))
        self._pos_of_id = np.full(n, -1, np.int64)
        self._cell_start = np.zeros(cell_capacity(n), np.int64)
        self._strips = np.zeros(64, np.int64)
        self._info = np.zeros(engine.NINFO, np.int64)
        self._xbuild = np.zeros((n, 2))
        self._wall_hist = np.zeros((n, len(self.walls), nh))
        self._internal_pid = np.arange(n)
        self._list_valid = False

    def _grow(self, needed: int) -> None:
        cap = max(suggested_capacity(self.particles.n, needed), self._partner.shape[0])
        for name in ("_partner", "_pshift"):
            old = getattr(self, name)
            a = np.zeros(cap, old.dtype)
            a[: old.shape[0]] = old
            setattr(self, name, a)
        a = np.zeros((cap, self._nhist))
        a[: self._hist.shape[0]] = self._hist
        self._hist = a

    def _match_history_columns(self) -> None:
        """A contact model needing more history columns (rolling resistance, Luding's δmax)
        than the list has was set: add them, zero (no moment, no plastic memory yet)."""
        need = self.contact.nhist
        if self._nhist >= need:
            return
        for name in ("_hist", "_wall_hist"):
            a = getattr(self, name)
            b = np.zeros((*a.shape[:-1], need))
            b[..., : a.shape[-1]] = a
            setattr(self, name, b)
        self._nhist = need
        self._hist_flip = np.array(self.contact.hist_flip)

    def _resize_particle_side(self) -> None:
        """Particles or walls were added: extend the per-particle neighbour arrays."""
        self._match_history_columns()
        n, nw = self.particles.n, len(self.walls)
        if self._pos_of_id.shape[0] != n or self._wall_hist.shape[1] != nw:
            n_old = self._pos_of_id.shape[0]
            pos = np.full(n, -1, np.int64)
            pos[:n_old] = self._pos_of_id
            self._pos_of_id = pos
            start = np.zeros(max(n + 1, self._start.shape[0]), np.int64)
            start[: self._start.shape[0]] = self._start
            self._start = start  # rows beyond the old n are never read (pos_of_id = -1)
            self._cell_start = np.zeros(cell_capacity(n), np.int64)
            xb = np.zeros((n, 2))
            xb[:n_old] = self._xbuild[:n_old]
            self._xbuild = xb
            wh = np.zeros((n, nw, self._nhist))
            ow = self._wall_hist
            wh[: ow.shape[0], : ow.shape[1]] = ow
            self._wall_hist = wh
            self._list_valid = False
            if self._partner.shape[0] < PAIRS_PER_PARTICLE * n:
                self._grow(int(PAIRS_PER_PARTICLE * n))

    # ------------------------------------------------------------------ order changes
    def _particle_arrays(self):
        p = self.particles
        return p.arrays() | {"xbuild": self._xbuild, "wall_hist": self._wall_hist}

    def _fingerprint_now(self) -> int:
        walls = [a for w in self.walls for a in (w.point, w.geometry())]
        return digest([*self._particle_arrays().values(), *walls, self.gravity])

    def _permute_all(self, order: np.ndarray, names=None) -> None:
        p = self.particles
        for name, a in self._particle_arrays().items():
            if names is not None and name not in names:
                continue
            b = np.take(a, order, axis=0)  # (fancy indexing is several times slower in 2-D)
            if name == "xbuild":
                self._xbuild = b
            elif name == "wall_hist":
                self._wall_hist = b
            else:
                setattr(p, name, b)

    def _unchanged(self) -> tuple[bool, int]:
        """(nothing changed since the last run left, the state's fingerprint now), after
        sizing the neighbour arrays to particles or walls added since."""
        self._resize_particle_side()
        fp = self._fingerprint_now()
        return self._list_valid and fp == self._fingerprint, fp

    def _to_internal(self, validated: bool = False, unchanged=None) -> bool:
        """Enter the run: validate (unless just done, or nothing changed since the last run
        left), then reorder arrays into the list's internal order. ``unchanged``: the result
        of ``_unchanged`` if just computed."""
        clean, _ = unchanged or self._unchanged()
        if not validated:
            self._validate_state(particles=not clean)
        if clean:
            # the arrays a run never writes are taken in their internal order as the last run
            # left them (they are unchanged: same object, same fingerprint), not reordered
            p = self.particles
            kept = {name: a for name, a in self._kept_internal.items()
                    if getattr(p, name) is self._kept_ids.get(name)}
            self._kept_ids = {name: getattr(p, name) for name in RUN_CONSTANT}
            self._permute_all(self._internal_pid,
                              [name for name in self._particle_arrays() if name not in kept])
            for name, a in kept.items():
                setattr(p, name, a)
        else:  # the rebuild sorts the arrays in place: none is kept in id order
            self._kept_ids = {}
        self._kept_internal = {}
        return clean

    def _to_ids(self) -> None:
        """Leave the run: arrays back to id order; remember the internal order. The arrays a
        run never writes get back the id-order arrays they were taken from, and their
        internal order is kept for the next run."""
        p = self.particles
        self._internal_pid = p.id.copy()
        self._kept_internal = {name: getattr(p, name) for name in self._kept_ids}
        for name, a in self._kept_ids.items():
            setattr(p, name, a)
        inv = np.empty_like(self._internal_pid)
        inv[self._internal_pid] = np.arange(p.n)
        self._permute_all(inv, [name for name in self._particle_arrays()
                                if name not in self._kept_ids])
        self._sync_walls()
        self._fingerprint = self._fingerprint_now()

    # ------------------------------------------------------------------ walls
    def _wall_arrays(self):
        nw = len(self.walls)
        wp = np.array([w.point for w in self.walls]).reshape(nw, 2)
        wg = np.array([w.geometry() for w in self.walls]).reshape(nw, NGEO)
        wm = np.array([-1 if w.material is None else self.materials.index(w.material)
                       for w in self.walls], np.int64)
        return wp, wg, wm

    def _wall_velocities(self, t0: float, dt: float, k: int) -> np.ndarray:
        nw = len(self.walls)
        out = np.zeros((k, nw, 2))
        tm = t0 + (np.arange(k) + 0.5) * dt
        for w, wall in enumerate(self.walls):
            out[:, w] = wall.velocities(tm)
        return out

    def _sync_walls(self) -> None:
        for w, wall in enumerate(self.walls):
            wall.point = self._wall_p[w].copy()
            wall.force = self._wall_force[w].copy()

    # ------------------------------------------------------------------ running
    def _set_threads(self):
        # default: what the process may really use (CPU affinity and cgroup quota, see
        # bondem.parallel), one thread below PARALLEL_MIN_PARTICLES
        from .parallel import default_threads

        numba.set_num_threads(self.threads if self.threads is not None
                              else default_threads(self.particles.n, PARALLEL_MIN_PARTICLES))

    def _scratch(self):
        n = self.particles.n
        self._cos_sin = np.zeros((2, n if len(self.bonds) else 0))
        nb = (n + engine.BLOCK - 1) // engine.BLOCK
        nw = len(self.walls)
        self._img = np.zeros((9, 2))  # the periodic cell's image shifts h s
        return (np.zeros((64, 8)), np.zeros((max(nb, 1), engine.NEBLOCK)),
                np.zeros((max(nb, 1), nw, 2)), np.zeros(engine.chunk_shape(n, nw)),
                np.zeros(n, np.int64))

    def _rebuild_and_probe(self, scratch, failure: bool = False) -> None:
        """Fresh list (canonical order, history kept by id) and forces without advancing
        (``failure``: bonds fail, damage and yield at this state; see ``compute_forces``)."""
        p = self.particles
        estrip, eblock, wblock, wchunk, wtouch = scratch
        while not engine.rebuild(
                p.x, p.v, p.theta, p.omega, p.force, p.torque, p.radius, p.mass, p.inertia,
                p.material, p.id, p.dof, p.ext_force, p.ext_torque, self._xbuild,
                self._wall_hist, wtouch, False, False, self.skin, self._start, self._partner,
                self._hist, self._pos_of_id, self._hist_flip, self._cell_start, self._strips,
                self._info, self.bonds.int, self.bonds.rec, self._bij, self._boff,
                self._bperm, self._bslot, self._cellv, self._pshift, self._img):
            self._grow_or_refuse()
        wv = self._wall_velocities(self.time, 0.0, 1)[0]
        self._prepare_cell_step()
        self._kernels().probe_forces(
            p.x, p.v, p.theta, p.omega, p.force, p.torque, p.radius, p.mass, p.inertia, p.material,
            p.dof, p.ext_force, p.ext_torque, self._wall_hist, self._start, self._partner,
            self._hist, self._strips, self._info, self._coefficients(),
            self._wall_p, self._wall_geo, wv, self._wall_mat, self._wall_force, self.gravity,
            estrip, eblock, wblock, self._pos_of_id, *self._bond_args(), self._cos_sin, wchunk,
            wtouch, self.step, failure, self._cellv, self._img, self._pshift)
        self._list_valid = True
        if self._blog_info[0]:  # (a probe with failure): logged at this step and time
            self._step_time[self.step] = self.time
            self._flush_breaks()

    def _kernels(self):
        """The step kernels of this run's law, cell and thread count (``engine.kernels``)."""
        law = self.contact.law
        if parallel.serial_kernels():
            table = engine.PERIODIC_SERIAL_KERNELS if self._cellv.shape[0] else \
                engine.SERIAL_KERNELS
        else:
            table = engine.PERIODIC_KERNELS if self._cellv.shape[0] else engine.KERNELS
        return table[law]

    def _grow_or_refuse(self) -> None:
        """After a failed rebuild: grow the list, or (info[I_NEEDED] = -1) refuse a periodic
        cell grown too narrow for the search."""
        needed = int(self._info[engine.I_NEEDED])
        if needed < 0:
            from .periodic_cell.cell import CV_H, widths

            h = self._cellv[CV_H:CV_H + 4].reshape(2, 2)
            raise BondemInputError(
                f"periodic cell: widths {widths(h)[0]:.6g} x {widths(h)[1]:.6g} m at step "
                f"{self.step}: the cell must stay at least 3 x (2 r_max + skin) = "
                f"{3 * (2 * float(self.particles.radius.max()) + self.skin):.6g} m wide "
                "across each pair of sides (more particles, or a smaller compression)")
        self._grow(needed)

    def _bond_args(self):
        b = self.bonds
        need = len(b) + 64
        if self._blog.shape[0] < need:
            self._flush_breaks()
            self._blog = np.zeros((2 * need, BL.NLOG))
        return (b.int, b.rec, b.st, self._blog, self._blog_info, self._benergy, self._bij,
                self._bslot, self._boff, self._bacc, self._bev, self._bperm)

    def _checked_dt(self) -> tuple[float, tuple[bool, int]]:
        """Validate, then the time step [s] of the run and what ``_unchanged`` found."""
        entry_state = self._unchanged()
        clean = entry_state[0]
        self._validate_state(particles=not clean)
        # the critical step depends on the model, the bonds and the particles' radii, masses
        # and inertias; a run does not change the latter, so with nothing changed since the
        # last run the value found at that run's start still holds. It is kept only for a
        # state that passed (a refused one may be undone to the last run's state)
        b = self.bonds
        key = (type(self.contact), self._coefficients().tobytes(),
               digest([b.int, b.rec]))  # (the record: ref and par, contiguous)
        if clean and self._critical_dt_key == key:
            dtc = self._critical_dt_value
        else:
            dtc = self.critical_dt()  # (a pass over every particle and bond)
        self._critical_dt_key = None
        if self._dt_user is not None and self._dt_user > dtc:
            raise BondemInputError(
                f"dt={self._dt_user:.6g} s: above the stable time step {dtc:.6g} s of this "
                f"contact model and these particles; use dt <= {dtc:.6g} s (default: "
                f"{self.safety} x that)")
        dt = self._dt_user if self._dt_user is not None else self.safety * dtc
        if math.isfinite(dt) and dt > 0.0:  # (else run refuses it)
            self._critical_dt_key, self._critical_dt_value = key, dtc
        return dt, entry_state

    def _enter(self, validated: bool = False, unchanged=None, failure: bool = False) -> None:
        self._wall_p, self._wall_geo, self._wall_mat = self._wall_arrays()
        self._wall_force = np.zeros((len(self.walls), 2))
        for w, wall in enumerate(self.walls):
            self._wall_force[w] = wall.force
        clean = self._to_internal(validated, unchanged)
        b = self.bonds
        self._bij = np.empty((len(b), bond_table.NBIJ), np.int32)  # (24 B a bond)
        # one task of the bond pass per thread (bonds.table), slots where the tasks meet
        task = bond_table.task_size(len(b), numba.get_num_threads())
        slots = bond_table.slot_capacity(b.int, self.particles.n, task)
        slot, off, acc, nev = bond_events.scratch_shapes(self.particles.n, len(b),
                                                         self._cellv.shape[0] > 0, slots)
        self._bslot = np.zeros(slot)
        self._boff = np.zeros(off, np.int64)
        if len(b):
            self._boff[-1] = task
        self._bacc = np.zeros(acc)
        self._bev = np.zeros(nev, np.int8)
        self._bperm = np.zeros(len(b) + 1, np.int32)  # the visiting order (bonds.table)
        self._bperm[-1] = 1 if self._BOND_LOCALITY else 2
        bond_table.hot_table(b.int, b.rec, self._pos_of_id, self._bij, self.particles.x,
                             self._cellv, self._boff, self._bperm, self._bslot)
        self._scratch_arrays = self._scratch()
        if not clean or failure:
            self._rebuild_and_probe(self._scratch_arrays, failure)

    def _advance(self, k: int, dt: float) -> None:
        p = self.particles
        wall_vt = self._wall_velocities(self.time, dt, k)
        estrip, eblock, wblock, wchunk, wtouch = self._scratch_arrays
        # time from a fixed origin, not accumulated per call: split runs stay bitwise equal
        if dt != self._dt_last:
            self._t_base, self._s_base, self._dt_last = self.time, self.step, dt
        self._prepare_cell_step(dt)
        done, mid = 0, False
        while done < k:
            n_done, status = self._kernels().run_steps(
                k - done, mid, dt, p.x, p.v, p.theta, p.omega, p.force, p.torque, p.radius,
                p.mass, p.inertia, p.material, p.id, p.dof, p.ext_force, p.ext_torque,
                self._xbuild, self._wall_hist, self.skin, self._start, self._partner,
                self._hist, self._pos_of_id, self._hist_flip, self._cell_start, self._strips,
                self._info,
                self._coefficients(), self._wall_p, self._wall_geo,
                wall_vt[done:], self._wall_mat, self._wall_force, self.gravity,
                self.local_damping, self._energy, estrip, eblock, wblock, *self._bond_args(),
                self.step + done, self._cos_sin, wchunk, wtouch, self._cellv, self._img,
                self._pshift)
            done += n_done
            if status == engine.BLOWUP:
                k = done
                self._blown_up = True
                break
            mid = status == engine.OVERFLOW
            if mid:
                self._grow_or_refuse()
            if self._blog_info[0]:
                for s_ in np.unique(self._blog[: self._blog_info[0], BL.L_STEP]):
                    self._step_time[int(s_)] = self._t_base + (int(s_) - self._s_base) * dt
                self._flush_breaks()
        self.step += k
        self.time = self._t_base + (self.step - self._s_base) * dt

    def _check_finite(self) -> None:
        p = self.particles
        # a NaN or an infinity makes its sum non-finite: one vectorised pass per array in
        # the common case (a finite sum that overflows only sends it to the row check)
        if math.isfinite(float(p.x.sum()) + float(p.v.sum()) + float(p.omega.sum())):
            return
        bad = ~(np.isfinite(p.x).all(axis=1) & np.isfinite(p.v).all(axis=1)
                & np.isfinite(p.omega))
        if bad.any():
            ids = np.flatnonzero(bad)[:10].tolist()
            raise FloatingPointError(
                f"step {self.step}: non-finite state for particles {ids}: the run blew up "
                f"(dt {self.dt:.3g} s vs critical {self.critical_dt():.3g} s; check stiffness "
                "and overlaps)")

    def _reset_derived(self) -> None:
        """Caches of the run entry (the names in DERIVED): none yet."""
        self._kept_ids: dict[str, np.ndarray] = {}  # see _to_internal
        self._kept_internal: dict[str, np.ndarray] = {}
        self._critical_dt_key = None
        self._critical_dt_value = math.inf

