"""The 3D Simulation of spheres: the user's API (``from bondem.spheres import Simulation``),
mirroring the 2D ``bondem.Simulation``. The run's bookkeeping is in ``run.py``, the state
checks in ``checks.py``, the compiled step in ``step.py``."""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np

from ..contact.model import ContactModel
from ..integrator import DEFAULT_SAFETY, critical_time_step
from ..io import checkpoint as io_checkpoint
from ..io.checkpoint import register
from ..materials import Material
from ..simulation import Simulation as Disks
from ..state_checks import label_material, particle_inputs
from ..validation import (
    BondemInputError,
    check_finite_dt,
    engine_parameters,
    finite,
    finite_array,
    run_arguments,
)
from . import checkpoint
from . import layout as L
from .bonds.facade import Bonding3
from .bonds.store import critical_time_step as bond_critical_time_step
from .checks import StateChecks3
from .run import BUFFERS, MAX_CHUNK, SCRATCH, RunContext3
from .state import DOF_NAMES, FIX_BITS, Spheres, sphere_masses
from .wall_list import dense_wall_list
from .walls import Wall3


class Simulation(StateChecks3, RunContext3, Bonding3):
    """A 3D DEM simulation of spheres.

    Parameters
    ----------
    contact : ContactModel
        The contact model (``bondem.contact.Linear``, ``Hertz`` or ``Luding``), with
        optional rolling and twisting resistance.
    gravity : tuple of float, optional
        Gravity (gx, gy, gz) [m/s²]; default none.
    dt : float, optional
        Time step [s]; default ``safety`` × ``critical_dt()``.
    skin : float, optional
        Verlet skin [m]; default a quarter of the smallest radius.
    local_damping : float, optional
        Cundall's local damping α [-], in [0, 1); default 0.
    safety : float, optional
        Fraction [-] in (0, 1] of the critical step taken by default.
    threads : int, optional
        numba threads (default: one below 2000 particles, else ``bondem.parallel``'s
        choice); the trajectory is bitwise the same for any number.
    """

    def __init__(self, contact: ContactModel, gravity=(0.0, 0.0, 0.0), dt: float | None = None,
                 skin: float | None = None, local_damping: float = 0.0,
                 safety: float = DEFAULT_SAFETY, threads: int | None = None):
        if not isinstance(contact, ContactModel):
            raise BondemInputError(f"contact={contact!r}: expected bondem.contact.Linear, "
                                   "Hertz or Luding")
        contact.check_dimension(3)
        self.contact = contact
        self.gravity = finite_array("gravity", [gravity], (3,))[0]
        (self.safety, self._dt_user, self._skin_user, self.local_damping,
         self.threads) = engine_parameters(safety, dt, skin, local_damping, threads,
                                           numba.config.NUMBA_NUM_THREADS)
        self.particles = Spheres()
        self.materials: list[Material] = []
        self.walls: list[Wall3] = []
        self.time = 0.0
        self.step = 0
        self._t_base, self._s_base, self._dt_last = 0.0, 0, None
        self._energy = np.zeros(L.NENERGY)
        self._coef_key = None
        self._coef = np.zeros((0, 0, 0))
        self._fingerprint = None
        self._init_neighbours()
        self._init_bonds()

    # ------------------------------------------------------------------ building
    # dimension-free members, shared with the 2D simulation (not copied)
    add_material = Disks.add_material
    _append_wall = Disks._append_wall
    _ids = Disks._ids
    skin = Disks.skin
    dt = Disks.dt

    def add_particles(self, x, radius, density=None, material: Material | None = None,
                      v=None, omega=None, q=None, mass=None) -> np.ndarray:
        """Add spheres at centres ``x`` [m] (n, 3) with ``radius`` [m] (scalar or (n,)).

        The masses come from at most one of ``density`` [kg/m³] (m = 4/3 π R³ ρ) or
        ``mass`` [kg] (scalar or (n,)), else from ``material``'s density; the inertia is a
        uniform sphere's, I = 2/5 m R². ``v`` [m/s] (n, 3), ``omega`` [rad/s] (n, 3, world
        frame), ``q`` (n, 4) unit quaternions (w, x, y, z) (default identity). Returns
        their ids.
        """
        x, r, rho, m_given = particle_inputs(x, radius, density, mass, material, 3,
                                             self.particles.radius)
        n = x.shape[0]
        mass_, inertia = sphere_masses(r, rho, m_given)
        if material is None:
            material = label_material(density, rho, mass_,
                                      lambda: 4.0 / 3.0 * math.pi * r**3)
        zeros = np.zeros((n, 3))
        v = zeros if v is None else finite_array("v", v, (3,), n)
        omega = zeros if omega is None else finite_array("omega", omega, (3,), n)
        if q is None:
            q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        else:
            q = finite_array("q", q, (4,), n)
            norm = np.linalg.norm(q, axis=1)
            if not (norm > 0).all():
                k = int(np.argmax(~(norm > 0)))
                raise BondemInputError(f"q[{k}]={q[k].tolist()}: a zero quaternion is no "
                                       "orientation (expected (w, x, y, z), normalised here)")
            q = q / norm[:, None]
        mat = self.add_material(material)
        ids = np.arange(self.particles.n, self.particles.n + n)
        self.particles.append(
            x=x, v=v, force=zeros, ext_force=zeros, omega=omega, torque=zeros,
            ext_torque=zeros, q=q, radius=r, mass=mass_, inertia=inertia,
            material=np.full(n, mat, np.int64), dof=np.zeros(n, np.int64), id=ids)
        return ids

    def add_wall(self, wall: Wall3) -> int:
        """Add a ``PlaneWall``, ``DrivenSphere`` or ``DrivenBox``; returns its index."""
        if not isinstance(wall, Wall3):
            raise BondemInputError(f"wall={wall!r}: expected bondem.spheres.PlaneWall, "
                                   "DrivenSphere or DrivenBox")
        return self._append_wall(wall)

    @staticmethod
    def _triple(name: str, value, unit: str) -> list:
        try:
            ok = (not isinstance(value, str | bytes | dict) and np.ndim(value) == 1
                  and len(value) == 3)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise BondemInputError(f"{name}={value!r:.80}: expected (x, y, z) [{unit}], each "
                                   "a number or None (free)")
        return [None if c is None else finite(f"{name}[{k}]", c) for k, c in enumerate(value)]

    def prescribe(self, ids, velocity=None, omega=None) -> None:
        """Hold the velocity [m/s] and/or angular velocity [rad/s] (world frame) of
        particles ``ids``: 3-tuples whose None components stay free. A held DOF keeps its
        value: forces do not move it, gravity does not act on it; a held ω turns the
        particle's orientation q."""
        ids = self._ids(ids)
        vel = None if velocity is None else self._triple("velocity", velocity, "m/s")
        w = None if omega is None else self._triple("omega", omega, "rad/s")
        p = self.particles
        for vals, arr, bits in ((vel, p.v, FIX_BITS[:3]), (w, p.omega, FIX_BITS[3:])):
            if vals is None:
                continue
            for c, bit in enumerate(bits):
                if vals[c] is not None:
                    arr[ids, c] = vals[c]
                    p.dof[ids] |= bit

    def fix(self, ids) -> None:
        """Fix particles ``ids`` in place: zero velocity and rotation, all DOFs held."""
        self.prescribe(ids, velocity=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0))

    def release(self, ids, dofs=None) -> None:
        """Free the DOFs ``dofs`` (names among "x", "y", "z", "rx", "ry", "rz"; default
        all) of particles ``ids``."""
        ids = self._ids(ids)
        names = DOF_NAMES if dofs is None else ([dofs] if isinstance(dofs, str) else dofs)
        mask = 0
        for d in names:
            if d not in DOF_NAMES:
                raise BondemInputError(f"dofs: {d!r} is not a DOF (allowed: {DOF_NAMES})")
            mask |= FIX_BITS[DOF_NAMES.index(d)]
        self.particles.dof[ids] &= ~mask

    # ------------------------------------------------------------------ parameters
    def critical_dt(self) -> float:
        """Two-body stable time step [s] of the contacts (``bondem.integrator``: normal,
        tangential with rotation, rolling; and twisting, k_tw 2/I) and of the bonds
        (``spheres.bonds.store.critical_time_step``: the stiffest of their four modes)."""
        p = self.particles
        dt = critical_time_step(self.contact, self._coefficients(), p.radius, p.mass,
                                p.inertia, p.material)
        return min(dt, bond_critical_time_step(self.bonds, p.mass, p.inertia))

    def _checked_dt(self) -> float:
        dtc = self.critical_dt()
        if self._dt_user is not None and self._dt_user > dtc:
            raise BondemInputError(f"dt={self._dt_user:.6g} s: above the stable time step "
                                   f"{dtc:.6g} s of this contact model and these particles; "
                                   f"use dt <= {dtc:.6g} s")
        dt = self.dt
        check_finite_dt(dt, lambda: dtc)
        return dt

    # ------------------------------------------------------------------ running
    def run(self, steps: int, callback: Callable[[Simulation], object] | None = None,
            every: int | None = None) -> None:
        """Advance ``steps`` time steps, compiled; call ``callback(sim)`` every ``every``
        steps (and after the last)."""
        steps, every = run_arguments(steps, callback, every, self.particles.n)
        dt = self._checked_dt()
        threads_before = numba.get_num_threads()
        self._set_threads()
        try:
            done = 0
            while done < steps:
                k = min(steps - done, every or MAX_CHUNK, MAX_CHUNK)
                try:
                    self._enter()
                    ok = self._advance(k, dt)
                finally:
                    self._to_ids()
                done += k
                self._check_finite()
                if not ok:
                    raise FloatingPointError(
                        f"step {self.step}: a particle jumped more than two radii in one "
                        f"step: the run blew up (dt {dt:.3g} s vs critical "
                        f"{self.critical_dt():.3g} s; check stiffness and overlaps)")
                if callback is not None and (done % every == 0 or done == steps):
                    callback(self)
        finally:
            numba.set_num_threads(threads_before)

    def compute_forces(self) -> None:
        """Evaluate the forces and torques of the current state without advancing time
        (a probe: springs and energies do not move)."""
        if self.particles.n == 0:
            raise BondemInputError("compute_forces: the simulation has no particles")
        try:
            self._enter()
            if self._list_valid:
                self._probe()
        finally:
            self._to_ids()

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self, path) -> None:
        """Write everything needed to continue bitwise as if never stopped (particles,
        contact list and history, wall history, energies, walls, time and step), atomically,
        in bondem's checkpoint format (``bondem.io.checkpoint``: npz + JSON manifest, no
        pickle; ``bondem.spheres.checkpoint``: the 3D entries). A wall moving with a Python
        function is stored by its ``module:qualname``."""
        io_checkpoint.save(path, self)

    @staticmethod
    def load_checkpoint(path, *, functions=None) -> Simulation:
        """Read a checkpoint written by ``save_checkpoint``. Nothing is imported: a wall
        velocity function resolves from ``functions`` ({"module:qualname": f}) or a module
        already imported."""
        return io_checkpoint.load(path, functions=functions, kind=Simulation)[0]

    CHECKPOINT_ENTRIES = checkpoint.ENTRIES  # bondem.io.checkpoint's hooks of the class

    def _checkpoint_loaded(self, path, doc: dict) -> None:
        checkpoint.loaded(path, self, doc)

    def __getstate__(self):
        """The state saved by checkpoints: everything but the scratch of a run."""
        state = self.__dict__.copy()
        for name in (*SCRATCH, *BUFFERS, "_coef_key", "_coef"):  # remade (below)
            state.pop(name, None)
        return state

    def __setstate__(self, state) -> None:
        if "bonds" not in state:  # a checkpoint written before 3D bonds existed
            self._init_bonds()
        self.__dict__.update(state)
        if "_wstart" not in state:  # written before the walls' list: dense wall history
            nw = len(self.walls)
            n = self._wall_hist.shape[0] // nw if nw else self._start.shape[0] - 1
            self._wstart, self._wlist = dense_wall_list(n, nw)  # lists all: valid as is
            self._wtravel = np.zeros(1 + nw)
        self._coef_key = None
        self._coef = np.zeros((0, 0, 0))
        cap = self._partner.shape[0]
        for name in ("_fpair", "_tpi", "_tpj"):
            setattr(self, name, np.zeros((cap, 3)))
        self._pflag = np.zeros(cap, np.int8)

    # ------------------------------------------------------------------ outputs
    @property
    def n_pairs_listed(self) -> int:
        """Pairs in the Verlet list."""
        return int(self._info[L.I_NPAIR])

    def listed_pairs(self) -> np.ndarray:
        """The Verlet list as (k, 2) particle ids, lower id first (the pairs closer than
        r_i + r_j + skin at the last rebuild)."""
        n = self.particles.n
        k = int(self._info[L.I_NPAIR]) if self._start.shape[0] == n + 1 else 0
        ip = self._internal_pid
        owner = np.repeat(np.arange(n), np.diff(self._start[: n + 1]))[:k]
        return np.sort(np.column_stack([ip[owner], ip[self._partner[:k]]]), axis=1)

    @property
    def n_rebuilds(self) -> int:
        """Neighbour-list rebuilds so far."""
        return int(self._info[L.I_NBUILD])

    def contacts(self) -> dict[str, np.ndarray]:
        """Touching pairs (by id, i < j) with their overlap [m], normal n (i to j), stored
        tangential force on i [N] (k, 3) and, with rolling/twisting resistance, the rolling
        moment on i [N m] (k, 3) and the twisting moment on i along n [N m]."""
        from .energy import contact_table

        return contact_table(self)

    def energy(self) -> dict[str, float]:
        """Energy terms [J]: kinetic (translation, rotation), elastic (normal, tangential,
        rolling, twisting springs of the current contacts), the work done on the system
        (gravity, external loads and prescribed DOFs, walls) and the energy dissipated
        (dashpots, slip, rolling, twisting, plastic hysteresis, local damping).
        ``balance`` = kinetic + elastic + dissipated - work: constant up to the integration
        error. The elastic terms are those of the contact list of the last ``run`` or
        ``compute_forces`` (before either, none: as in 2D)."""
        from .energy import energy_terms

        return energy_terms(self)


register("spheres.Simulation", Simulation)  # checkpoints hold it (spheres.checkpoint)

__all__ = ["Simulation"]
