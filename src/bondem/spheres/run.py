"""The run context of a 3D ``Simulation``: the Verlet list and its contact history (in the
list's internal order), the walls' list and its history (``spheres.wall_list``), the
internal particle order, the fingerprint that tells whether the state changed since the
last run, and the steps of a run: enter (validate, reorder, rebuild and probe unless
nothing changed), advance in compiled chunks, leave (back to id order). A mixin: the
attributes live in the simulation's ``__dict__``, which a checkpoint saves
(``spheres.checkpoint``)."""

from __future__ import annotations

import math

import numba
import numpy as np

from .. import parallel
from ..state import digest
from . import layout as L
from .neighbors import cell_capacity3
from .pair import hist3_flip, nhist3
from .step import run_steps, run_steps_serial

MAX_CHUNK = 20_000  # steps per compiled call when no callback is due (bounds wall tables)
PAIRS_PER_PARTICLE = 5.0  # initial list capacity; the list grows on overflow (a settled
# pile of spheres, radii ±20 %, skin 0.2 d: 4.3 listed pairs a sphere)
HEADROOM = 1.15  # capacity / pairs needed after an overflow (each pair costs 153 B: partner,
# rpair, 8 history columns, its bond flag, its loads fpair, tpi, tpj)
PARALLEL_MIN_PARTICLES = 2000  # below: one thread unless ``threads`` is given (as 2D)
SCRATCH = ("_eblock", "_wblock", "_wall_p", "_wall_geo", "_wall_mat", "_wall_force",
           "_inside", "_bij", "_bload", "_bacc", "_bev", "_gev", "_pstart", "_pent")
# (remade at each run entry, not saved; the bonds' scratch by ``Bonding3._refresh_bonds``)
LIST_ROWS = ("_partner", "_rpair", "_hist", "_pflag", "_fpair", "_tpi", "_tpj")  # a row a
# listed pair, grown together
# not saved, remade empty on load: the pairs' loads (no step reads them before writing
# them) and the list's bond flags (derived from the history at each run entry and rebuild,
# before any step reads them: ``bonds.table.refresh_bonds``)
BUFFERS = ("_fpair", "_tpi", "_tpj", "_pflag")


class RunContext3:
    """Mixin of ``bondem.spheres.Simulation``: the run's bookkeeping (module doc)."""

    def _coefficients(self) -> np.ndarray:
        key = (id(self.contact), len(self.materials))
        if key != self._coef_key:
            self._coef = np.ascontiguousarray(self.contact.table(self.materials, dimension=3))
            self._coef_key = key
        return self._coef

    # ------------------------------------------------------------------ list state
    def _init_neighbours(self, cap: int = 64) -> None:
        nh = nhist3(self.contact)
        self._nhist = nh
        self._hist_flip = np.array(hist3_flip(self.contact))
        n = self.particles.n
        self._start = np.zeros(n + 1, np.int64)
        self._rstart = np.zeros(n + 1, np.int64)
        self._partner = np.zeros(cap, np.int64)
        self._rpair = np.zeros(cap, np.int64)
        self._hist = np.zeros((cap, nh))
        self._pflag = np.zeros(cap, np.int8)
        self._fpair = np.zeros((cap, 3))
        self._tpi = np.zeros((cap, 3))
        self._tpj = np.zeros((cap, 3))
        self._pos_of_id = np.full(n, -1, np.int64)
        self._cell_start = np.zeros(cell_capacity3(n), np.int64)
        self._info = np.zeros(L.NINFO, np.int64)
        self._xbuild = np.zeros((n, 3))
        self._wstart = np.zeros(n + 1, np.int64)
        self._wlist = np.zeros(64, np.int64)
        self._wall_hist = np.zeros((64, nh))
        self._wtravel = np.zeros(1 + len(self.walls))
        self._internal_pid = np.arange(n)
        self._list_valid = False

    def _grow_rows(self, names: tuple, needed: int, headroom: float = HEADROOM) -> None:
        """The arrays ``names`` (one row per list entry) to ``headroom`` × ``needed`` rows."""
        cap = max(64, math.ceil(headroom * needed), getattr(self, names[0]).shape[0])
        for name in names:
            old = getattr(self, name)
            a = np.zeros((cap, *old.shape[1:]), old.dtype)
            a[: old.shape[0]] = old
            setattr(self, name, a)

    def _grow(self, needed: int, headroom: float = HEADROOM) -> None:
        self._grow_rows(LIST_ROWS, needed, headroom)

    def _grow_lists(self) -> None:
        """After an overflow: the pairs' list or the walls' to the capacity ``info`` asks."""
        if self._info[L.I_NEEDED] > 0:
            self._grow(int(self._info[L.I_NEEDED]))
        if self._info[L.I_WNEEDED] > 0:
            self._grow_rows(("_wlist", "_wall_hist"), int(self._info[L.I_WNEEDED]))

    def _resize_particle_side(self) -> None:
        """Particles or walls were added (or the model needs more history columns):
        extend the per-particle and per-wall arrays, in the list's internal order."""
        n, nw = self.particles.n, len(self.walls)
        need = nhist3(self.contact)
        if need != self._nhist:  # another model: its own history columns
            cap = self._partner.shape[0]
            a = np.zeros((cap, need))
            m = min(need, self._nhist)
            a[:, :m] = self._hist[:, :m]
            self._hist = a
            wh = np.zeros((self._wall_hist.shape[0], need))
            wh[:, : min(need, self._nhist)] = self._wall_hist[:, : min(need, self._nhist)]
            self._wall_hist = wh
            self._nhist = need
            self._hist_flip = np.array(hist3_flip(self.contact))
            self._list_valid = False
        n_old = self._pos_of_id.shape[0]
        nw_old = self._wtravel.shape[0] - 1
        if n_old != n or nw_old != nw:
            pos = np.full(n, -1, np.int64)
            pos[:n_old] = self._pos_of_id
            self._pos_of_id = pos
            for name in ("_start", "_rstart", "_wstart"):
                a = np.zeros(n + 1, np.int64)
                old = getattr(self, name)
                a[: min(n + 1, old.shape[0])] = old[: n + 1]
                setattr(self, name, a)
            self._cell_start = np.zeros(cell_capacity3(n), np.int64)
            xb = np.zeros((n, 3))
            xb[:n_old] = self._xbuild[:n_old]
            self._xbuild = xb
            # the walls' list keeps its entries (walls are only appended: their indices
            # stay); the rebuild at the next run lists the new spheres and walls
            wt = np.zeros(1 + nw)
            wt[: min(nw_old, nw) + 1] = self._wtravel[: min(nw_old, nw) + 1]
            self._wtravel = wt
            ip = np.arange(n)
            ip[:n_old] = self._internal_pid[:n_old]
            self._internal_pid = ip
            self._list_valid = False
            if self._partner.shape[0] < PAIRS_PER_PARTICLE * n:  # (no head-room on top)
                self._grow(int(PAIRS_PER_PARTICLE * n), headroom=1.0)

    # ------------------------------------------------------------------ order changes
    def _fingerprint_now(self) -> int:
        walls = [a for w in self.walls for a in (w.point, w.geometry(), w.force)]
        return digest([*self.particles.arrays().values(), *walls, self.gravity,
                       self._coefficients()])

    def _to_internal(self) -> bool:
        """Validate unless nothing changed since the last run left; reorder the particles
        into the list's internal order. Returns whether the list is still valid."""
        self._resize_particle_side()
        clean = self._list_valid and self._fingerprint_now() == self._fingerprint
        if not clean:
            self._validate_state()
        self.particles.permute(self._internal_pid)
        self._inside = True
        return clean

    def _to_ids(self) -> None:
        """Leave the run: arrays back to id order; remember the internal order."""
        if not self.__dict__.pop("_inside", False):
            return  # refused before the arrays were reordered: nothing to undo
        p = self.particles
        self._internal_pid = p.id.copy()
        inv = np.empty_like(self._internal_pid)
        inv[self._internal_pid] = np.arange(p.n)
        p.permute(inv)
        for w, wall in enumerate(self.walls):
            wall.point = self._wall_p[w].copy()
            wall.force = self._wall_force[w].copy()
        self._fingerprint = self._fingerprint_now()

    # ------------------------------------------------------------------ walls
    def _wall_velocities(self, t0: float, dt: float, k: int) -> np.ndarray:
        out = np.zeros((k, len(self.walls), 3))
        tm = t0 + (np.arange(k) + 0.5) * dt
        for w, wall in enumerate(self.walls):
            out[:, w] = wall.velocities(tm)
        return out

    # ------------------------------------------------------------------ running
    def _set_threads(self) -> None:
        from ..parallel import default_threads

        numba.set_num_threads(self.threads if self.threads is not None
                              else default_threads(self.particles.n, PARALLEL_MIN_PARTICLES))

    def _enter(self) -> None:
        nw = len(self.walls)
        self._wall_p = np.array([w.point for w in self.walls], float).reshape(nw, 3)
        self._wall_geo = np.array([w.geometry() for w in self.walls]).reshape(nw, L.NGEO)
        self._wall_mat = np.array([-1 if w.material is None
                                   else self.materials.index(w.material)
                                   for w in self.walls], np.int64)
        self._wall_force = np.array([w.force for w in self.walls], float).reshape(nw, 3)
        nb = max(1, (self.particles.n + L.BLOCK - 1) // L.BLOCK)
        self._eblock = np.zeros((nb, L.NEBLOCK))
        self._wblock = np.zeros((nb, nw, 3))
        if not self._to_internal():
            self._rebuild_and_probe()
        else:
            self._refresh_bonds()

    def _rebuild(self) -> None:
        from .rebuild import rebuild

        p = self.particles
        while not rebuild(p.x, p.v, p.q, p.omega, p.force, p.torque, p.ext_force,
                          p.ext_torque, p.radius, p.mass, p.inertia, p.material, p.dof, p.id,
                          self._xbuild, self._wall_p, self._wall_geo, self._wstart,
                          self._wlist, self._wall_hist, self._wtravel, self.skin,
                          self._start, self._partner, self._hist, self._pos_of_id,
                          self._hist_flip, self._cell_start, self._rstart, self._rpair, self._info):
            self._grow_lists()
        self._refresh_bonds()

    def _probe(self) -> None:
        self._steps(0, L.PROBE, 0.0, self._wall_velocities(self.time, 0.0, 1))

    def _steps(self, k: int, mode: int, dt: float, wall_vt: np.ndarray, done: int = 0):
        p = self.particles
        steps = run_steps_serial if parallel.serial_kernels() else run_steps
        return steps(
            numba.get_num_threads() == 1, self.contact.law, k, mode, dt, p.x, p.v, p.q,
            p.omega, p.force, p.torque, p.ext_force, p.ext_torque, p.radius, p.mass,
            p.inertia, p.material, p.id, p.dof,
            self._xbuild, self._wstart, self._wlist, self._wall_hist, self._wtravel, self.skin,
            self._start, self._partner, self._hist, self._pflag,
            self._pos_of_id, self._hist_flip,
            self._cell_start, self._rstart, self._rpair, self._info, self._fpair, self._tpi,
            self._tpj, self._coefficients(), self._wall_p, self._wall_geo,
            np.ascontiguousarray(wall_vt), self._wall_mat, self._wall_force, self.gravity,
            self.local_damping, self._energy, self._eblock, self._wblock, self.step + done,
            *self._bond_args())

    def _rebuild_and_probe(self) -> None:
        """A fresh list (canonical order, history kept by id) and the forces of the state."""
        self._rebuild()
        self._check_coincident()
        self._probe()
        self._list_valid = True

    def _advance(self, k: int, dt: float) -> bool:
        """Run k steps; returns False if the run blew up (then ``self.step`` counts the
        steps done)."""
        wall_vt = np.ascontiguousarray(self._wall_velocities(self.time, dt, k))
        if dt != self._dt_last:  # time from a fixed origin: split runs stay bitwise equal
            self._t_base, self._s_base, self._dt_last = self.time, self.step, dt
        done, mode, ok = 0, L.STEPS, True
        while done < k:
            n_done, status = self._steps(k - done, mode, dt, wall_vt[done:], done)
            done += n_done
            self._flush_breaks(self._t_base, self._s_base, dt)
            if status == L.BLOWUP:
                ok = False
                break
            # after an overflow the step is retried as it was: with a pair rebuild, or with
            # the walls' list alone (a pair rebuild there would reorder the spheres: other
            # bits than a run that never overflowed)
            mode = {L.OVERFLOW: L.MID_STEP, L.OVERFLOW_WALLS: L.MID_STEP_WALLS}.get(
                status, L.STEPS)
            if mode != L.STEPS:
                self._grow_lists()
        self.step += done
        self.time = self._t_base + (self.step - self._s_base) * dt
        return ok

    def _check_finite(self) -> None:
        p = self.particles
        if math.isfinite(float(p.x.sum()) + float(p.v.sum()) + float(p.omega.sum())):
            return
        bad = ~(np.isfinite(p.x).all(axis=1) & np.isfinite(p.v).all(axis=1)
                & np.isfinite(p.omega).all(axis=1))
        ids = np.flatnonzero(bad)[:10].tolist()
        raise FloatingPointError(
            f"step {self.step}: non-finite state for particles {ids}: the run blew up (dt "
            f"{self.dt:.3g} s vs critical {self.critical_dt():.3g} s; check stiffness and "
            "overlaps)")
