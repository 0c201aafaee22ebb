"""The Simulation: particles, walls, bonds, a contact model, and the user's API to build and
run them (a facade: the run's bookkeeping is in ``run_context.py``, the state checks in
``state_checks.py``, bonding in ``bonds/facade.py``, the compiled step in ``engine``). It is over
500 lines because of its docstrings: nearly half of it is the numpydoc reference of the
user's main class (parameters, returns and their units, issue 30)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np

from . import engine
from .bonds import layout as BL
from .bonds.facade import Bonding
from .bonds.store import Bonds
from .contact.model import ContactModel
from .integrator import DEFAULT_SAFETY, bond_critical_time_step, critical_time_step
from .io import checkpoint
from .materials import Material
from .periodic_cell.view import PeriodicMixin
from .run_context import DERIVED, MAX_CHUNK, SCRATCH, RunContext
from .state import FIX_ROT, FIX_X, FIX_Y, Particles
from .state_checks import StateChecks, disk_masses, label_material, particle_inputs
from .validation import (
    BondemInputError,
    check_finite_dt,
    engine_parameters,
    finite,
    finite_array,
    has_bool,
    positive,
    run_arguments,
)
from .walls import Wall


class Simulation(StateChecks, RunContext, PeriodicMixin, Bonding):
    """A 2D DEM simulation of disks (cylinders of thickness t).

    Build it (``add_particles``, ``add_wall``, ``bond``, ``prescribe``), ``run`` it, read
    its state (``particles``, ``bonds``, ``walls``, ``energy()``, ``contacts()``,
    ``breaks``). Every quantity is SI.

    Parameters
    ----------
    contact : ContactModel
        The non-bonded contact model: ``bondem.contact.Linear``, ``Hertz`` or ``Luding``.
    gravity : (2,) array_like of float, optional
        Gravitational acceleration (gx, gy) [m/s²]; default (0, 0).
    thickness : float, optional
        Thickness t of the disks [m], > 0 (mass ρ π R² t); default 1.
    dt : float or None, optional
        Time step [s], > 0 and at most ``critical_dt()`` (checked at ``run``); None (the
        default): ``safety`` × ``critical_dt()``, recomputed when the particles or bonds
        change.
    skin : float or None, optional
        Skin of the Verlet list [m], > 0; None (the default): a quarter of the smallest
        radius. It sets how often the list is rebuilt (when a particle has moved half the
        skin), not the contacts found.
    local_damping : float, optional
        Coefficient α of Cundall's local non-viscous damping [-], in [0, 1); 0 (the
        default) is off.
    safety : float, optional
        Fraction of the critical time step the automatic ``dt`` takes [-], in (0, 1];
        default ``bondem.integrator.DEFAULT_SAFETY``.
    threads : int or None, optional
        Numba threads of a run, 1 to ``NUMBA_NUM_THREADS``; None (the default): one below
        2000 particles, else the CPUs this process may use less those other processes keep
        busy (``bondem.parallel``). The trajectory is bitwise the same for any number.

    Attributes
    ----------
    particles : Particles
        The particle arrays (structure of arrays, indexed by particle id): ``x`` [m],
        ``v`` [m/s], ``theta`` [rad], ``omega`` [rad/s], ``force`` [N], ``torque`` [N m],
        ``radius`` [m], ``mass`` [kg], ``inertia`` [kg m²], ``ext_force`` [N],
        ``ext_torque`` [N m], ``material``, ``dof``, ``id``.
    bonds : Bonds
        The bonds' arrays, indexed by bond (``bondem.bonds.store.Bonds``).
    walls : list of Wall
        The walls and rigid bodies, in the order added; ``wall.force`` [N] is the force the
        particles exert on each.
    materials : list of Material
        The registered materials; ``particles.material`` indexes this list.
    contact : ContactModel
        The contact model given.
    gravity : (2,) ndarray of float
        Gravitational acceleration [m/s²].
    thickness : float
        Thickness of the disks [m].
    local_damping : float
        Cundall's local damping coefficient [-].
    threads : int or None
        The thread count given (None: chosen at each run).
    time : float
        Simulated time [s].
    step : int
        Time steps done [-].

    Raises
    ------
    BondemInputError
        A parameter out of its range, or a contact model that is not a ``ContactModel``.
    """

    def __init__(self, contact: ContactModel, gravity=(0.0, 0.0), thickness: float = 1.0,
                 dt: float | None = None, skin: float | None = None,
                 local_damping: float = 0.0, safety: float = DEFAULT_SAFETY,
                 threads: int | None = None):
        if not isinstance(contact, ContactModel):
            raise BondemInputError(f"contact={contact!r}: expected bondem.contact.Linear or "
                                   "bondem.contact.Hertz")
        self.contact = contact
        self.gravity = finite_array("gravity", [gravity], (2,))[0]
        self.thickness = positive("thickness", thickness)
        (self.safety, self._dt_user, self._skin_user, self.local_damping,
         self.threads) = engine_parameters(safety, dt, skin, local_damping, threads,
                                           numba.config.NUMBA_NUM_THREADS)
        self.particles = Particles()
        self.materials: list[Material] = []
        self.walls: list[Wall] = []
        self.time = 0.0
        self.step = 0
        self._step_time: dict[int, float] = {}
        self._t_base, self._s_base, self._dt_last = 0.0, 0, None
        self._energy = np.zeros(engine.NENERGY)
        self._nhist = contact.nhist
        self._hist_flip = np.array(contact.hist_flip)
        self._coef_key = None
        self._coef = np.zeros((0, 0, 0))
        self._fingerprint = None
        self._reset_derived()
        self.bonds = Bonds()
        self._break_rows: list[np.ndarray] = []
        self._blog = np.zeros((64, BL.NLOG))
        self._blog_info = np.zeros(1, np.int64)
        self._benergy = np.zeros(BL.NBENERGY)
        self._cellv = np.zeros(0)  # the periodic cell's state (bondem.cell); none
        self._cell_control = None
        self._init_neighbours(0, 64)

    # ------------------------------------------------------------------ building
    def add_material(self, material: Material) -> int:
        """Register a material (once: a material already registered keeps its index).

        Parameters
        ----------
        material : Material
            Contact properties (E [Pa], ν [-], μ [-], e [-]) and density [kg/m³].

        Returns
        -------
        int
            Its index in ``materials`` [-].
        """
        if not isinstance(material, Material):
            raise BondemInputError(f"material={material!r}: expected bondem.Material")
        for k, m in enumerate(self.materials):
            if m is material:
                return k
        self.materials.append(material)
        return len(self.materials) - 1

    def add_particles(self, x, radius, density=None, material: Material | None = None,
                      v=None, omega=None, theta=None, mass=None) -> np.ndarray:
        """Add n disks; returns their ids.

        The masses come from at most one of ``density`` or ``mass``, else from the
        material's density; the inertia is that of a uniform disk, I = m R²/2, in every
        case. Give at least one of ``density``, ``mass`` and ``material``. Without a
        material the disks get one whose only set field is the density (``density`` itself
        when a scalar, else the mean of the particles' densities m/(πR²t), a label: the
        masses are per particle). Disks with coincident centres (a duplicate) or centres on
        or behind a wall are refused when the state is next used (``run``,
        ``compute_forces``, ``bond``); a large overlap is not: the contact law pushes the
        disks apart.

        Parameters
        ----------
        x : (n, 2) array_like of float
            Centres [m], within ±1e9 smallest radii of the origin (float64 resolution).
        radius : float or (n,) array_like of float
            Radii [m], > 0.
        density : float or (n,) array_like of float, optional
            Densities ρ [kg/m³], > 0: m = ρ π R² t, t the ``thickness``.
        material : Material, optional
            Contact properties (E [Pa], ν [-], μ [-], e [-]) and a default density
            [kg/m³].
        v : (n, 2) array_like of float, optional
            Initial velocities [m/s]; default 0.
        omega : (n,) array_like of float, optional
            Initial angular velocities [rad/s], counter-clockwise positive; default 0.
        theta : (n,) array_like of float, optional
            Initial rotations [rad]; default 0.
        mass : float or (n,) array_like of float, optional
            Masses [kg], > 0 (instead of ``density``).

        Returns
        -------
        (n,) ndarray of int
            The new particles' ids [-] (consecutive, from the number of particles before).

        Raises
        ------
        BondemInputError
            A non-finite or out-of-range value, both ``density`` and ``mass``, or none of
            the three sources of mass.
        """
        x, r, rho, m_given = particle_inputs(x, radius, density, mass, material, 2,
                                             self.particles.radius)
        n = x.shape[0]
        mass, inertia = disk_masses(r, self.thickness, rho, m_given)
        if material is None:
            material = label_material(density, rho, mass,
                                      lambda: math.pi * r**2 * self.thickness)
        zeros2 = np.zeros((n, 2))
        v = zeros2 if v is None else finite_array("v", v, (2,), n)
        theta = np.zeros(n) if theta is None else finite_array("theta", theta, (), n)
        omega = np.zeros(n) if omega is None else finite_array("omega", omega, (), n)
        mat = self.add_material(material)  # everything checked: a refused call changes nothing
        ids = np.arange(self.particles.n, self.particles.n + n)
        self.particles.append(
            x=x, v=v, force=zeros2, ext_force=zeros2, theta=theta, omega=omega,
            torque=np.zeros(n), radius=r, mass=mass, inertia=inertia,
            ext_torque=np.zeros(n), material=np.full(n, mat), dof=np.zeros(n, np.int64),
            id=ids)
        return ids

    def add_wall(self, wall: Wall) -> int:
        """Add a wall or rigid body; returns its index in ``walls``.

        Parameters
        ----------
        wall : Wall
            A ``bondem.walls.Line``, ``Box`` or ``Circle``, not already added (its
            velocity function, if any, is called once now, so a bad one is refused here).

        Returns
        -------
        int
            Its index in ``walls`` [-].
        """
        if not isinstance(wall, Wall):
            raise BondemInputError(f"wall={wall!r}: expected bondem.walls.Line, Box or "
                                   "Circle")
        return self._append_wall(wall)

    def _append_wall(self, wall) -> int:
        """``add_wall`` once the wall's type is checked (shared with the 3D simulation)."""
        if any(w is wall for w in self.walls):
            name = type(wall).__name__
            raise BondemInputError(f"wall={wall!r}: this {name} is already sim.walls"
                                   f"[{[w is wall for w in self.walls].index(True)}] "
                                   f"(make a new {name} for a second wall)")
        if wall.velocity_of_time is not None:  # a bad function is refused now, not mid-run
            wall.velocities(np.array([self.time]))
        if wall.material is not None:
            self.add_material(wall.material)
        self.walls.append(wall)
        return len(self.walls) - 1

    def _ids(self, ids, name: str = "ids") -> np.ndarray:
        try:
            a = np.atleast_1d(np.asarray(ids))
        except (TypeError, ValueError):  # ragged nesting
            raise BondemInputError(f"{name}={ids!r:.80}: expected integer particle ids"
                                   ) from None
        if a.size == 0:
            return np.zeros(a.shape, np.int64)  # nothing to do
        if a.dtype.kind not in "iu" or has_bool(ids):
            raise BondemInputError(f"{name}={ids!r:.80}: expected integer particle ids, got "
                                   f"{a.dtype} (bools and floats are refused)")
        bad = (a < 0) | (a >= self.particles.n)
        if bad.any():
            raise BondemInputError(f"{name}: particle {int(a[bad][0])} does not exist "
                                   f"(ids are 0..{self.particles.n - 1})")
        return a.astype(np.int64, copy=False)

    def prescribe(self, ids, velocity=None, omega=None) -> None:
        """Hold the velocity and/or angular velocity of particles ``ids``.

        Forces then do not move those DOFs; gravity does not act on them. A DOF not given
        keeps its current state (held or free); ``release`` frees them.

        Parameters
        ----------
        ids : int or array_like of int
            Particle ids.
        velocity : (2,) sequence of float or None, optional
            (vx, vy) [m/s]; a component given as None (e.g. (None, 0.0)) is left as it is.
        omega : float, optional
            Angular velocity [rad/s], counter-clockwise positive.
        """
        ids = self._ids(ids)
        p = self.particles
        vel = None
        if velocity is not None:
            try:
                pair = (not isinstance(velocity, str | bytes | dict)
                        and np.ndim(velocity) == 1 and len(velocity) == 2)
            except (TypeError, ValueError):  # ragged
                pair = False
            if not pair:
                raise BondemInputError(f"velocity={velocity!r:.80}: expected (vx, vy) [m/s], "
                                       "each a number or None (free)")
            vel = [None if c is None else finite(f"velocity[{k}]", c)
                   for k, c in enumerate(velocity)]
        w = None if omega is None else finite("omega", omega)
        if vel is not None:  # all checked before anything is changed
            for c, bit in ((0, FIX_X), (1, FIX_Y)):
                if vel[c] is not None:
                    p.v[ids, c] = vel[c]
                    p.dof[ids] |= bit
        if w is not None:
            p.omega[ids] = w
            p.dof[ids] |= FIX_ROT

    def fix(self, ids) -> None:
        """Fix particles ``ids`` in place: velocity 0 [m/s] and angular velocity 0 [rad/s].

        Parameters
        ----------
        ids : int or array_like of int
            Particle ids.
        """
        self.prescribe(ids, velocity=(0.0, 0.0), omega=0.0)

    def release(self, ids) -> None:
        """Free all DOFs of particles ``ids`` (undo ``prescribe`` and ``fix``).

        Parameters
        ----------
        ids : int or array_like of int
            Particle ids.
        """
        self.particles.dof[self._ids(ids)] = 0

    @property
    def skin(self) -> float:
        """Skin of the Verlet list [m]: the one given, or a quarter of the smallest radius
        (0 without particles)."""
        if self._skin_user is not None:
            return self._skin_user
        return 0.25 * float(self.particles.radius.min()) if self.particles.n else 0.0

    def critical_dt(self) -> float:
        """The stable time step of the stiffest two-body mode of contacts and bonds.

        The central-difference limit 2(sqrt(1 + ζ²) − ζ)/ω over the normal, tangential +
        rotation and rolling modes of the lightest particles (``bondem.integrator``; for
        Hertz the stiffness at an overlap of ``overlap_ratio`` of R*).

        Returns
        -------
        float
            Critical time step [s] (inf without particles or stiffness).
        """
        p = self.particles
        dt = critical_time_step(self.contact, self._coefficients(), p.radius, p.mass,
                                p.inertia, p.material)
        return min(dt, bond_critical_time_step(self.bonds, p.radius, p.mass, p.inertia))

    @property
    def dt(self) -> float:
        """Time step [s]: the one given (settable; None restores the default), or
        ``safety`` × ``critical_dt()``."""
        if self._dt_user is not None:
            return self._dt_user
        return self.safety * self.critical_dt()

    @dt.setter
    def dt(self, value: float | None) -> None:
        self._dt_user = None if value is None else positive("dt", value)

    def run(self, steps: int, callback: Callable[[Simulation], object] | None = None,
            every: int | None = None) -> None:
        """Advance ``steps`` time steps, in compiled chunks.

        Bitwise the same trajectory for any number of threads and however the steps are
        split between calls.

        Parameters
        ----------
        steps : int
            Time steps to advance, >= 0.
        callback : callable, optional
            ``callback(sim)``, called between compiled chunks every ``every`` steps and
            after the last one.
        every : int, optional
            Steps between calls of ``callback``, >= 1; default ``steps`` (once, at the end).

        Raises
        ------
        BondemInputError
            Bad arguments, no particles, a ``dt`` above ``critical_dt()``, or a state the
            kernels cannot handle (coincident centres, a centre behind a wall...).
        FloatingPointError
            The run blew up (a non-finite state, or a particle moving more than two radii
            in one step); the state is that of the last step done.
        """
        steps, every = run_arguments(steps, callback, every, self.particles.n)
        dt, entry_state = self._checked_dt()
        check_finite_dt(dt, self.critical_dt)
        threads_before = numba.get_num_threads()
        self._set_threads()
        try:
            done_total = 0
            while True:
                k_target = self._steps_before_control(
                    min(steps - done_total, every or MAX_CHUNK, MAX_CHUNK))
                self._blown_up = False
                try:
                    # _checked_dt validated chunk one (and computed its fingerprint)
                    self._enter(validated=done_total == 0,
                                unchanged=entry_state if done_total == 0 else None)
                    self._advance(k_target, dt)
                finally:  # whatever failed (a wall velocity function...), arrays back to id order
                    self._to_ids()
                done_total += k_target
                self._check_finite()
                if self._blown_up:
                    raise FloatingPointError(
                        f"step {self.step}: a particle jumped more than two radii in one step: "
                        f"the run blew up (dt {dt:.3g} s vs critical "
                        f"{self.critical_dt():.3g} s; check stiffness and overlaps)")
                self._control_cell()
                if callback is not None and (done_total % every == 0 or done_total == steps) \
                        and k_target > 0:
                    callback(self)
                if done_total >= steps:
                    break
        finally:  # numba's thread count is process-wide: leave it as it was
            numba.set_num_threads(threads_before)

    def compute_forces(self, failure: bool = False) -> None:
        """Evaluate forces and torques of the current state without advancing time.

        By default a pure probe: bonds report δ, their loads and κ at this state (κ > 0 is
        possible: an imposed state beyond the surface), but nothing breaks, damages, yields
        or re-bonds, and nothing is dissipated. ``failure=True`` applies the criteria as a
        step would: bonds with κ >= 0 break (logged in ``sim.breaks`` at the current step and
        time, the pair handed over to the contact law at once), damage and plastic flow
        update, broken ``rebond`` bonds re-form; time does not advance.

        Parameters
        ----------
        failure : bool, optional
            Apply the bonds' failure, damage and plasticity at this state; default False.
        """
        if self.particles.n == 0:
            raise BondemInputError("compute_forces: the simulation has no particles")
        if not isinstance(failure, bool | np.bool_):
            raise BondemInputError(f"failure={failure!r}: expected True or False")
        self._resize_particle_side()
        try:
            self._enter(failure=bool(failure))
        finally:
            self._to_ids()

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self, path) -> None:
        """Write everything needed to continue bitwise as if never stopped: particles,
        contact list and history (tangential force, rolling moment, Luding's δmax), bonds
        with their reference state, damage and plastic state, break log, energies, walls,
        time and step, and the fingerprint that decides whether the next run reuses the
        list. Written atomically (temporary file, fsync, rename): a killed run never leaves
        a corrupt checkpoint. Format (``bondem.io.checkpoint``, documented there): one
        ``.npz`` archive of the state arrays plus a JSON manifest of the rest, readable with
        plain NumPy, no pickle; written at exactly ``path`` (``.npz`` by convention). A wall
        moving with a Python function is stored by its ``module:qualname``: it must be a
        module-level function (not a lambda or closure). ``bondem.io.checkpoint.save`` also
        stores a caller's ``extra`` dict.

        Parameters
        ----------
        path : path-like
            The file written.
        """
        checkpoint.save(path, self)

    @staticmethod
    def load_checkpoint(path, *, functions=None) -> Simulation:
        """Read a checkpoint written by ``save_checkpoint`` (``extra``: through
        ``bondem.io.checkpoint.load``). Nothing is imported: a wall velocity function resolves
        from ``functions`` ({"module:qualname": f}) or a module already imported.

        Parameters
        ----------
        path : path-like
            A checkpoint file.
        functions : mapping of str to callable, optional
            Wall velocity functions by ``"module:qualname"`` (or a bare ``"qualname"``).

        Returns
        -------
        Simulation
            The simulation, as it was when saved.

        Raises
        ------
        BondemInputError
            A corrupt or truncated file, an unknown format version, or a name it cannot
            resolve.
        """
        return checkpoint.load(path, functions=functions, kind=Simulation)[0]

    def __getstate__(self):
        """The state saved by checkpoints (and pickle, copy): everything but scratch."""
        state = self.__dict__.copy()
        for name in (*SCRATCH, *DERIVED):  # remade by the next run
            state.pop(name, None)
        return state

    def __setstate__(self, state) -> None:
        self.__dict__.update(state)
        self._reset_derived()

    # ------------------------------------------------------------------ outputs
    @property
    def n_pairs_listed(self) -> int:
        """Pairs in the Verlet list at the last rebuild [-] (within r_i + r_j + skin)."""
        return int(self._info[engine.I_NPAIR])

    def listed_pairs(self) -> np.ndarray:
        """The Verlet list: the pairs within r_i + r_j + ``skin`` at the last rebuild.

        Returns
        -------
        (k, 2) ndarray of int
            Particle ids, lower id first.
        """
        ip = self._internal_pid
        owner = np.repeat(np.arange(self._start.shape[0] - 1)[: ip.shape[0]],
                          np.diff(self._start[: ip.shape[0] + 1]))
        k = owner.shape[0]
        pairs = np.column_stack([ip[owner], ip[self._partner[:k]]])
        return np.sort(pairs, axis=1)

    @property
    def n_rebuilds(self) -> int:
        """Rebuilds of the Verlet list so far [-]."""
        return int(self._info[engine.I_NBUILD])

    def contacts(self) -> dict[str, np.ndarray]:
        """The touching non-bonded particle pairs and their contact history.

        Returns
        -------
        dict of str to ndarray
            ``i``, ``j``: particle ids; ``overlap`` [m]; ``ft``: the stored tangential force
            [N]; ``moment``: the rolling moment [N m] (pair orientation: the first id's
            frame; 0 without rolling resistance); ``dmax``: Luding's memory δmax [m] (0 for
            the other laws).
        """
        from .measure.energy import contact_table

        p = self.particles
        return contact_table(p, self._start, self._partner, self._hist, self._internal_pid,
                             self._pshift, self._cell_images())

    def energy(self) -> dict[str, float]:
        """The energy books since the start.

        ``balance`` = kinetic + elastic + dissipated − work is the integration's error
        (zero for an exact integration, second order in dt).

        Returns
        -------
        dict of str to float
            Energies [J]: ``kinetic`` (``kinetic_translational`` + ``kinetic_rotational``),
            ``elastic`` (``elastic_normal``, ``elastic_tangential``, ``elastic_rolling`` of
            the current contacts, ``elastic_bonds``), ``work`` done on the system
            (``work_gravity``, ``work_external``: external loads, walls, prescribed DOFs;
            ``work_cell`` with a periodic cell), ``dissipated`` (``dissipated_damping``,
            ``dissipated_friction``, ``dissipated_rolling``, ``dissipated_local_damping``,
            ``dissipated_plastic_contacts``, ``dissipated_bond_damping``,
            ``dissipated_bond_damage``, ``dissipated_bond_plastic``,
            ``released_bond_breaks``) and ``balance``.
        """
        from .measure.energy import energy_terms

        return energy_terms(self)


checkpoint.register("Simulation", Simulation)  # checkpoints hold it (bondem.io.checkpoint)

__all__ = ["Simulation"]
