"""The Simulation: particles, walls, a contact model, and the compiled step loop."""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np

from . import engine
from .bonds import kernel as bond_kernel
from .bonds import layout as BL
from .bonds.kernel import set_reference
from .bonds.model import BondModel
from .bonds.store import Bonds
from .contact.model import ContactModel
from .integrator import DEFAULT_SAFETY, bond_critical_time_step, critical_time_step
from .materials import Material
from .neighbors import cell_capacity, pairs_within, suggested_capacity
from .state import FIX_ROT, FIX_X, FIX_Y, Particles, digest
from .validation import (
    COINCIDENT_TOLERANCE,
    MAX_COORDINATE_RADII,
    BondemInputError,
    finite,
    finite_array,
    has_bool,
    integer,
    positive,
)
from .walls import Line

MAX_CHUNK = 20_000  # steps per compiled call when no callback is due (bounds wall tables)
PAIRS_PER_PARTICLE = 4.0  # initial list capacity; the list grows on overflow
# particle arrays a run reads but never writes (the rebuilds only reorder them)
RUN_CONSTANT = ("ext_force", "radius", "mass", "inertia", "ext_torque", "material", "dof", "id")
DERIVED = ("_kept_ids", "_kept_internal", "_critical_dt_key",
           "_critical_dt_value")  # caches of the run entry, not saved (see _reset_derived)
# below this many particles a run uses one thread unless ``threads`` is given: a parallel
# region costs more than it saves there, and much more on a loaded machine (a thread waits
# for a core); trajectories do not depend on the thread count
PARALLEL_MIN_PARTICLES = 2000


class Simulation:
    """A 2D DEM simulation of disks.

    contact: the non-bonded contact model (``bondem.contact.Linear`` or ``Hertz``);
    gravity [m/s²]; thickness t [m] of the disks (mass ρ π R² t); dt [s] (default:
    ``safety`` × the critical step, recomputed when particles change); skin [m] of the
    Verlet list (default: a quarter of the smallest radius); local_damping α [-] of
    Cundall's non-viscous damping (0 = off); threads: numba threads (default: all, or one
    below 2000 particles; the trajectory is the same for any number).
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
        self.safety = positive("safety", safety)
        if self.safety > 1.0:
            raise BondemInputError(f"safety={safety!r}: must be in (0, 1]")
        self._dt_user = None if dt is None else positive("dt", dt)
        self._skin_user = None if skin is None else positive("skin", skin)
        self.local_damping = positive("local_damping", local_damping, allow_zero=True)
        if self.local_damping >= 1.0:
            raise BondemInputError(f"local_damping={local_damping!r}: must be in [0, 1)")
        if threads is not None:
            threads = integer("threads", threads, 1, numba.config.NUMBA_NUM_THREADS)
        self.threads = threads
        self.particles = Particles()
        self.materials: list[Material] = []
        self.walls: list[Line] = []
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
        self._init_neighbours(0, 64)

    # ------------------------------------------------------------------ building
    def add_material(self, material: Material) -> int:
        """Register a material; returns its index."""
        if not isinstance(material, Material):
            raise BondemInputError(f"material={material!r}: expected bondem.Material")
        for k, m in enumerate(self.materials):
            if m is material:
                return k
        self.materials.append(material)
        return len(self.materials) - 1

    def add_particles(self, x, radius, density=None, material: Material | None = None,
                      v=None, omega=None, theta=None, mass=None) -> np.ndarray:
        """Add disks at centres ``x`` [m] (n, 2) with ``radius`` [m] (scalar or (n,)).

        ``material`` (a ``bondem.Material``) gives the contact properties (E, ν, μ, e) and a
        default density. The masses come from at most one of ``density`` [kg/m³] (scalar or
        (n,): m = ρπR²t, t the thickness) or ``mass`` [kg] (scalar or (n,)), else from the
        material's density; the inertia is that of a uniform disk, I = m R²/2, in every case.
        Give at least one of the three. Without a material the disks get one whose only set
        field is the density (``density`` itself when a scalar, else the mean of the
        particles' densities m/(πR²t), a label: the masses are per particle). Returns their
        ids. Coordinates must lie within ±1e9 smallest radii of the origin (float64
        resolution). Disks with coincident centres (a duplicate) or centres on or behind a
        wall are refused when the state is next used (``run``, ``compute_forces``, ``bond``);
        a large overlap is not: the contact law pushes the disks apart.
        """

        def per_particle(name, value):
            """(n,) floats, each finite and > 0, from a scalar or an (n,) sequence."""
            if np.isscalar(value) or (isinstance(value, np.ndarray) and value.ndim == 0):
                return np.full(n, positive(name, value))
            a = finite_array(name, value, (), n)
            if (a <= 0).any():
                k = int(np.argmax(a <= 0))
                raise BondemInputError(f"{name}[{k}]={float(a[k])!r}: must be > 0")
            return a

        x = finite_array("x", x, (2,))
        n = x.shape[0]
        if n == 0:
            raise BondemInputError("x: no particles given (shape (0, 2))")
        r = finite_array("radius", radius, (), n)
        if (r <= 0).any():
            k = int(np.argmax(r <= 0))
            raise BondemInputError(f"radius[{k}]={float(r[k])!r}: radii must be > 0")
        if density is not None and mass is not None:
            raise BondemInputError("add_particles: give density= or mass=, not both "
                                   "(material= may go with either: its contact properties)")
        if material is None and density is None and mass is None:
            raise BondemInputError("add_particles: give density=, mass= or material=")
        if material is not None and not isinstance(material, Material):
            raise BondemInputError(f"material={material!r}: expected bondem.Material")
        rho = None if density is None else per_particle("density", density)
        m_given = None if mass is None else per_particle("mass", mass)
        rmin = min(float(r.min()), float(self.particles.radius.min()) if self.particles.n
                   else math.inf)
        big = np.abs(x) > MAX_COORDINATE_RADII * rmin
        if big.any():
            k, c = (int(v) for v in np.argwhere(big)[0])
            raise BondemInputError(
                f"x[{k}, {c}]={float(x[k, c])!r}: coordinates must be within "
                f"±{MAX_COORDINATE_RADII:.0e} × the smallest radius "
                f"({MAX_COORDINATE_RADII * rmin:.6g} m), or float64 positions cannot resolve "
                "the overlaps; move the origin near the particles")
        if m_given is None and rho is None:
            rho = np.full(n, float(material.density))
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            mass = m_given if m_given is not None else rho * math.pi * r**2 * self.thickness
            inertia = 0.5 * mass * r**2
        bad = ~(np.isfinite(mass) & (mass > 0) & np.isfinite(inertia) & (inertia > 0))
        if bad.any():
            k = int(np.argmax(bad))
            if m_given is not None:
                raise BondemInputError(
                    f"mass[{k}]={float(mass[k])!r}: with radius[{k}]={float(r[k])!r} m the "
                    f"inertia mR²/2 = {float(inertia[k])!r} kg m² is not a finite number > 0 "
                    "in float64 (SI units: kg, metres)")
            raise BondemInputError(
                f"radius[{k}]={float(r[k])!r}: with density {float(rho[k])!r} kg/m³ and "
                f"thickness {self.thickness!r} m the mass ρπR²t = {float(mass[k])!r} kg or "
                f"the inertia mR²/2 = {float(inertia[k])!r} kg m² is not a finite number > 0 "
                "in float64 (SI units: metres, kg/m³)")
        if material is None:
            if rho is not None and np.ndim(density) == 0:
                label = float(rho[0])  # the material a scalar density always made
            else:
                with np.errstate(over="ignore", under="ignore", invalid="ignore"):
                    label = float(np.mean(mass / (math.pi * r**2 * self.thickness)))
            material = Material(density=label if math.isfinite(label) and label > 0
                                else Material.density)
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

    def add_wall(self, wall: Line) -> int:
        """Add a wall; returns its index in ``walls``."""
        if not isinstance(wall, Line):
            raise BondemInputError(f"wall={wall!r}: expected bondem.walls.Line")
        if any(w is wall for w in self.walls):
            raise BondemInputError(f"wall={wall!r}: this Line is already sim.walls"
                                   f"[{[w is wall for w in self.walls].index(True)}] "
                                   "(make a new Line for a second wall)")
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
        """Hold the velocity [m/s] and/or angular velocity [rad/s] of particles ``ids``.

        A component given as None in ``velocity`` (e.g. (None, 0.0)) stays free.
        Forces then do not move those DOFs; gravity does not act on them.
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
            vel = [None if c is None else finite_value(f"velocity[{k}]", c)
                   for k, c in enumerate(velocity)]
        w = None if omega is None else finite_value("omega", omega)
        if vel is not None:  # all checked before anything is changed
            for c, bit in ((0, FIX_X), (1, FIX_Y)):
                if vel[c] is not None:
                    p.v[ids, c] = vel[c]
                    p.dof[ids] |= bit
        if w is not None:
            p.omega[ids] = w
            p.dof[ids] |= FIX_ROT

    def fix(self, ids) -> None:
        """Fix particles ``ids`` in place (zero velocity and rotation)."""
        self.prescribe(ids, velocity=(0.0, 0.0), omega=0.0)

    def release(self, ids) -> None:
        """Free all DOFs of particles ``ids``."""
        self.particles.dof[self._ids(ids)] = 0

    # ------------------------------------------------------------------ bonds
    def bond(self, pairs, model: BondModel) -> np.ndarray:
        """Bond particle pairs ``pairs`` (k, 2) of ids with ``model``; returns bond indices.

        Each bond takes the current configuration as its unstressed reference (eqs. 4-6): its
        material points I1, I2 coincide on the line of centres, where the disks touch (the
        middle of the overlap, or of the gap for an interposed binder), and δn is measured
        from the current distance (R1 + R2 for disks exactly in contact).
        """
        if not isinstance(model, BondModel):
            raise BondemInputError(f"model={model!r}: expected bondem.bonds.BondModel")
        given = pairs
        try:
            pairs = np.atleast_2d(np.asarray(pairs))
        except (TypeError, ValueError):  # ragged nesting
            raise BondemInputError(f"pairs={given!r:.80}: expected (k, 2) integer particle "
                                   "ids") from None
        if pairs.size == 0:
            return np.zeros(0, np.int64)
        if pairs.ndim != 2 or pairs.shape[1] != 2:
            raise BondemInputError(f"pairs: expected shape (k, 2), got {pairs.shape}")
        if has_bool(given):  # numpy turns them into 0/1
            raise BondemInputError(f"pairs={given!r:.80}: expected integer particle ids "
                                   "(bools are refused)")
        ids = self._ids(pairs.ravel(), "pairs").reshape(-1, 2)
        same = ids[:, 0] == ids[:, 1]
        if same.any():
            raise BondemInputError(f"pairs[{int(np.argmax(same))}]: a particle cannot be "
                                   "bonded to itself")
        lo, hi = ids.min(axis=1), ids.max(axis=1)
        key = lo * self.particles.n + hi
        old = self.bonds.int[:, :2]
        old_key = old.min(axis=1) * self.particles.n + old.max(axis=1)
        dup = np.isin(key, old_key) | (np.unique(key, return_counts=True)[1].max() > 1)
        if np.any(dup):
            raise BondemInputError("pairs: a pair is given twice or is already bonded")
        self._validate_state()
        p = self.particles
        k = ids.shape[0]
        r1, r2 = p.radius[ids[:, 0]], p.radius[ids[:, 1]]
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            kn, kt, kr = model.law.stiffness(r1, r2)
        for name, k_ in (("kn", kn), ("kt", kt), ("kr", kr)):
            if not (np.isfinite(k_).all() and (k_ >= 0).all()):
                b = int(np.argmax(~(np.isfinite(k_) & (k_ >= 0))))
                raise BondemInputError(
                    f"model.law: bond {name}={float(k_[b])!r} for the radii "
                    f"{float(r1[b])!r}, {float(r2[b])!r} m of pairs[{b}] is not a finite "
                    "number >= 0 (binder young × width_ratio too large for float64?)")
        m1, m2 = p.mass[ids[:, 0]], p.mass[ids[:, 1]]
        i1, i2 = p.inertia[ids[:, 0]], p.inertia[ids[:, 1]]
        zeta = model.law.damping_ratio
        crit = model.criterion
        par = np.zeros((k, BL.NPAR))
        par[:, BL.P_KN], par[:, BL.P_KT], par[:, BL.P_KR] = kn, kt, kr
        par[:, BL.P_CN] = 2 * zeta * np.sqrt(m1 * m2 / (m1 + m2) * kn)
        par[:, BL.P_CT] = 2 * zeta * np.sqrt(m1 * m2 / (m1 + m2) * kt)
        par[:, BL.P_CR] = 2 * zeta * np.sqrt(i1 * i2 / (i1 + i2) * kr)
        par[:, BL.P_FN], par[:, BL.P_FC] = crit.fn_c, crit.fc_c
        par[:, BL.P_FT], par[:, BL.P_MC] = crit.ft_c, crit.m_c
        par[:, BL.P_SOFT] = model.damage.softening_ratio if model.damage else 1.0
        if model.plasticity is not None:
            par[:, BL.P_HARD] = model.plasticity.hardening
            par[:, BL.P_PULT] = model.plasticity.ultimate
        ints = np.zeros((k, BL.NINT), np.int64)
        ints[:, BL.I_ID1], ints[:, BL.I_ID2] = ids[:, 0], ids[:, 1]
        ints[:, BL.I_SLOT] = -1
        ints[:, BL.I_CRIT] = crit.kind
        ints[:, BL.I_INELASTIC] = model.inelastic_code
        ints[:, BL.I_REBOND] = int(model.rebond)
        ref = np.zeros((k, BL.NREF))
        new = self.bonds.append(ints, ref, par)
        for b in new:  # few calls, at set-up; the kernel does the geometry
            set_reference(b, self.bonds.int[b, 0], self.bonds.int[b, 1], p.x, p.theta,
                          p.radius, self.bonds.int, self.bonds.ref)
        self._list_valid = False  # the contact list must learn which pairs are bonded
        return new

    def bond_touching(self, model: BondModel, gap: float = 0.0) -> np.ndarray:
        """Bond every pair closer than r_i + r_j + ``gap`` [m] (0: touching or overlapping;
        pairs at exact contact count, with a tolerance of 1e-9 of the smallest radius)."""
        gap = positive("gap", gap, allow_zero=True)
        p = self.particles
        if p.n == 0:
            return self.bond(np.zeros((0, 2), np.int64), model)  # checks the model
        self._validate_state()
        pairs = pairs_within(p.x, p.radius, gap + 1e-9 * float(p.radius.min()))
        return self.bond(pairs, model)

    @property
    def breaks(self) -> dict[str, np.ndarray]:
        """Every bond failure so far: step, time, bond, particle ids i, j, position x, y [m],
        mode, and the forces (tension-positive fn, ft [N], moment [N m]) and κ terms at
        failure."""
        from .bonds.criteria import MODE_NAMES

        rows = (np.vstack(self._break_rows) if self._break_rows
                else np.zeros((0, BL.NLOG)))
        out = {"step": rows[:, BL.L_STEP].astype(np.int64),
               "bond": rows[:, BL.L_BOND].astype(np.int64),
               "i": rows[:, BL.L_ID1].astype(np.int64), "j": rows[:, BL.L_ID2].astype(np.int64),
               "x": rows[:, BL.L_X], "y": rows[:, BL.L_Y],
               "mode": np.array(MODE_NAMES, dtype=object)[rows[:, BL.L_MODE].astype(int)],
               "fn": rows[:, BL.L_FN], "ft": rows[:, BL.L_FT], "moment": rows[:, BL.L_M],
               "kappa_n": rows[:, BL.L_KN], "kappa_t": rows[:, BL.L_KT],
               "kappa_m": rows[:, BL.L_KM]}
        out["time"] = np.array([self._step_time.get(int(k), np.nan) for k in out["step"]])
        return out

    def _flush_breaks(self) -> None:
        n = int(self._blog_info[0])
        if n:
            self._break_rows.append(self._blog[:n].copy())
            self._blog_info[0] = 0

    # ------------------------------------------------------------------ parameters
    @property
    def skin(self) -> float:
        if self._skin_user is not None:
            return self._skin_user
        return 0.25 * float(self.particles.radius.min()) if self.particles.n else 0.0

    def _coefficients(self) -> np.ndarray:
        key = (id(self.contact), len(self.materials))
        if key != self._coef_key:
            self._coef = np.ascontiguousarray(self.contact.table(self.materials))
            self._coef_key = key
        return self._coef

    def critical_dt(self) -> float:
        """Two-body stable time step [s] of contacts and bonds (see ``bondem.integrator``)."""
        p = self.particles
        dt = critical_time_step(self.contact, self._coefficients(), p.radius, p.mass,
                                p.inertia, p.material)
        return min(dt, bond_critical_time_step(self.bonds, p.radius, p.mass, p.inertia))

    @property
    def dt(self) -> float:
        """Time step [s]: the user's, or ``safety`` × ``critical_dt()``."""
        if self._dt_user is not None:
            return self._dt_user
        return self.safety * self.critical_dt()

    @dt.setter
    def dt(self, value: float | None) -> None:
        self._dt_user = None if value is None else positive("dt", value)

    # ------------------------------------------------------------------ neighbour state
    def _init_neighbours(self, n: int, cap: int) -> None:
        nh = self._nhist
        self._start = np.zeros(n + 1, np.int64)
        self._start2 = np.zeros(n + 1, np.int64)
        self._partner = np.zeros(cap, np.int64)
        self._partner2 = np.zeros(cap, np.int64)
        self._hist = np.zeros((cap, nh))
        self._hist2 = np.zeros((cap, nh))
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
        for name in ("_partner", "_partner2"):
            a = np.zeros(cap, np.int64)
            old = getattr(self, name)
            a[: old.shape[0]] = old
            setattr(self, name, a)
        for name in ("_hist", "_hist2"):
            a = np.zeros((cap, self._nhist))
            old = getattr(self, name)
            a[: old.shape[0]] = old
            setattr(self, name, a)

    def _match_history_columns(self) -> None:
        """A contact model needing more history columns (rolling resistance, Luding's δmax)
        than the list has was set: add them, zero (no moment, no plastic memory yet)."""
        need = self.contact.nhist
        if self._nhist >= need:
            return
        for name in ("_hist", "_hist2", "_wall_hist"):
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
            self._start2 = np.zeros_like(start)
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
        walls = [a for w in self.walls for a in (w.point, w.normal)]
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

    def _validate_state(self, particles: bool = True) -> None:
        """Refuse bad state with a clear message. ``particles`` False: the particle arrays
        are as the last run left them (validated at its start, then advanced by the engine,
        which stops on a blow-up), so only the bonds' writable strengths are checked."""
        if particles:
            self._validate_particles()
        self._validate_bonds()

    def _validate_particles(self) -> None:
        p = self.particles
        n = p.n
        for name in ("x", "v", "ext_force"):
            setattr(p, name, finite_array(f"particles.{name}", getattr(p, name), (2,), n))
        for name in ("theta", "omega", "ext_torque"):
            setattr(p, name, finite_array(f"particles.{name}", getattr(p, name), (), n))
        for name in ("radius", "mass", "inertia"):
            a = finite_array(f"particles.{name}", getattr(p, name), (), n)
            if (a <= 0).any():
                k = int(np.argmax(a <= 0))
                raise BondemInputError(f"particles.{name}[{k}]={float(a[k])!r}: must be > 0")
            setattr(p, name, a)
        if n and (p.material.min() < 0 or p.material.max() >= len(self.materials)):
            raise BondemInputError("particles.material: index out of range of sim.materials")
        if n:
            self._validate_geometry()

    def _validate_bonds(self) -> None:
        if len(self.bonds):  # ``strength`` is writable per bond
            st = self.bonds.strength
            bad = ~(st > 0.0)  # NaN compares false; inf: never reached
            if bad.any():
                b, c = (int(v) for v in np.argwhere(bad)[0])
                name = ("fn_c", "fc_c", "ft_c", "m_c")[c]
                raise BondemInputError(
                    f"bonds.strength[{b}, {c}]={float(st[b, c])!r}: bond strengths ({name} "
                    "of bond " f"{b}) must be > 0 (inf: never reached)")

    def _validate_geometry(self) -> None:
        """Refuse what the kernels cannot handle: coordinates too large for float64 to
        resolve the radii, coincident centres (no contact normal) and centres on or behind a
        wall (the wall would push them through with a force of the order of k_n × distance).
        A large but finite overlap is left to the contact law (the disks are pushed apart;
        a run that blows up stops with FloatingPointError)."""
        p = self.particles
        rmin = float(p.radius.min())
        lim = MAX_COORDINATE_RADII * rmin
        big = np.abs(p.x) > lim
        if big.any():
            k, c = (int(v) for v in np.argwhere(big)[0])
            raise BondemInputError(
                f"particles.x[{k}, {c}]={float(p.x[k, c])!r}: coordinates must be within "
                f"±{MAX_COORDINATE_RADII:.0e} × the smallest radius ({lim:.6g} m), or float64 "
                "positions cannot resolve the overlaps; move the origin near the particles")
        if self._skin_user is not None and self._skin_user < 1e-12 * rmin:
            raise BondemInputError(f"skin={self._skin_user!r}: must be >= 1e-12 × the smallest "
                                   f"radius ({1e-12 * rmin:.6g} m)")
        for w, wall in enumerate(self.walls):
            dist = (p.x - wall.point) @ wall.normal
            behind = ~(dist > 0.0)
            if behind.any():
                k = int(np.argmax(behind))
                raise BondemInputError(
                    f"particles.x[{k}]={p.x[k].tolist()}: the centre of particle {k} is on or "
                    f"behind wall {w} ({wall!r}; signed distance {float(dist[k]):.6g} m along "
                    "its normal); a wall pushes the particles on the side its normal points "
                    "to: move the particle or the wall, or flip the normal")
        if p.n > 1:
            pairs = pairs_within(p.x, p.radius, 0.0)
            if len(pairs):
                i, j = pairs[:, 0], pairs[:, 1]
                d = np.hypot(p.x[i, 0] - p.x[j, 0], p.x[i, 1] - p.x[j, 1])
                close = d <= COINCIDENT_TOLERANCE * np.minimum(p.radius[i], p.radius[j])
                if close.any():
                    k = int(np.argmax(close))
                    a, b = sorted((int(i[k]), int(j[k])))
                    raise BondemInputError(
                        f"particles.x: particles {a} and {b} have coincident centres "
                        f"({p.x[a].tolist()} and {p.x[b].tolist()}, distance {float(d[k])!r} m "
                        f"<= {COINCIDENT_TOLERANCE:g} × the smaller radius): a contact has no "
                        "normal; remove the duplicate or move it")

    # ------------------------------------------------------------------ walls
    def _wall_arrays(self):
        nw = len(self.walls)
        wp = np.array([w.point for w in self.walls]).reshape(nw, 2)
        wn = np.array([w.normal for w in self.walls]).reshape(nw, 2)
        wm = np.array([-1 if w.material is None else self.materials.index(w.material)
                       for w in self.walls], np.int64)
        return wp, wn, wm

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
        if self.threads is not None:
            numba.set_num_threads(self.threads)
        elif self.particles.n < PARALLEL_MIN_PARTICLES:
            numba.set_num_threads(1)
        else:
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)

    def _scratch(self):
        n = self.particles.n
        self._cos_sin = np.zeros((2, n if len(self.bonds) else 0))
        nb = (n + engine.BLOCK - 1) // engine.BLOCK
        nw = len(self.walls)
        return (np.zeros((64, 4)), np.zeros((max(nb, 1), engine.NEBLOCK)),
                np.zeros((max(nb, 1), nw, 3)), np.zeros(engine.chunk_shape(n, nw)),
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
                self._hist,
                self._start2, self._partner2, self._hist2, self._pos_of_id, self._hist_flip,
                self._cell_start, self._strips, self._info, self.bonds.int, self.bonds.ref,
                self._bij):
            self._grow(int(self._info[engine.I_NEEDED]))
        wv = self._wall_velocities(self.time, 0.0, 1)[0]
        engine.KERNELS[self.contact.law].probe_forces(
            p.x, p.v, p.theta, p.omega, p.force, p.torque, p.radius, p.mass, p.inertia, p.material,
            p.dof, p.ext_force, p.ext_torque, self._wall_hist, self._start, self._partner,
            self._hist, self._strips, self._info, self._coefficients(),
            self._wall_p, self._wall_n, wv, self._wall_mat, self._wall_force, self.gravity,
            estrip, eblock, wblock, self._pos_of_id, *self._bond_args(), self._cos_sin, wchunk,
            wtouch, self.step, failure)
        self._list_valid = True
        if self._blog_info[0]:  # (a probe with failure): logged at this step and time
            self._step_time[self.step] = self.time
            self._flush_breaks()

    def _bond_args(self):
        b = self.bonds
        need = len(b) + 64
        if self._blog.shape[0] < need:
            self._flush_breaks()
            self._blog = np.zeros((2 * need, BL.NLOG))
        return (b.int, b.ref, b.par, b.state, self._blog, self._blog_info, self._benergy,
                self._bhot, self._bij)

    def run(self, steps: int, callback: Callable[[Simulation], object] | None = None,
            every: int | None = None) -> None:
        """Advance ``steps`` time steps, compiled; call ``callback(sim)`` every ``every`` steps."""
        if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 0:
            raise BondemInputError(f"steps={steps!r}: must be an integer >= 0")
        steps = int(steps)
        if every is not None:
            if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
                raise BondemInputError(f"every={every!r}: must be an integer >= 1")
            every = int(every)
        if callback is not None and not callable(callback):
            raise BondemInputError(f"callback={callback!r:.80}: expected a function f(sim) "
                                   "or None")
        if callback is not None and every is None:
            every = steps or 1
        if self.particles.n == 0:
            raise BondemInputError("run: the simulation has no particles")
        dt, entry_state = self._checked_dt()
        if not (math.isfinite(dt) and dt > 0.0):
            raise BondemInputError(
                f"dt={dt!r} s: the time step must be finite and > 0; the stable step "
                f"{self.critical_dt()!r} s of these stiffnesses and masses is not (stiffness "
                "too large or masses too small for float64: check the units)")
        threads_before = numba.get_num_threads()
        self._set_threads()
        try:
            done_total = 0
            while True:
                k_target = min(steps - done_total, every or MAX_CHUNK, MAX_CHUNK)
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
                if callback is not None and (done_total % every == 0 or done_total == steps) \
                        and k_target > 0:
                    callback(self)
                if done_total >= steps:
                    break
        finally:  # numba's thread count is process-wide: leave it as it was
            numba.set_num_threads(threads_before)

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
               digest([b.int, b.ref, b.par]))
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
        self._wall_p, self._wall_n, self._wall_mat = self._wall_arrays()
        self._wall_force = np.zeros((len(self.walls), 2))
        for w, wall in enumerate(self.walls):
            self._wall_force[w] = wall.force
        clean = self._to_internal(validated, unchanged)
        b = self.bonds
        self._bhot = np.empty((len(b), bond_kernel.NHOT))
        self._bij = np.empty((len(b), bond_kernel.NBIJ), np.int64)
        bond_kernel.hot_table(b.int, b.ref, b.par, self._pos_of_id, self._bhot, self._bij)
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
        done, mid = 0, False
        while done < k:
            n_done, status = engine.KERNELS[self.contact.law].run_steps(
                k - done, mid, dt, p.x, p.v, p.theta, p.omega, p.force, p.torque, p.radius,
                p.mass, p.inertia, p.material, p.id, p.dof, p.ext_force, p.ext_torque,
                self._xbuild, self._wall_hist, self.skin, self._start, self._partner,
                self._hist, self._start2, self._partner2, self._hist2, self._pos_of_id,
                self._hist_flip, self._cell_start, self._strips, self._info,
                self._coefficients(), self._wall_p, self._wall_n,
                wall_vt[done:], self._wall_mat, self._wall_force, self.gravity,
                self.local_damping, self._energy, estrip, eblock, wblock, *self._bond_args(),
                self.step + done, self._cos_sin, wchunk, wtouch)
            done += n_done
            if status == engine.BLOWUP:
                k = done
                self._blown_up = True
                break
            mid = status == engine.OVERFLOW
            if mid:
                self._grow(int(self._info[engine.I_NEEDED]))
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

    def compute_forces(self, failure: bool = False) -> None:
        """Evaluate forces and torques of the current state without advancing time.

        By default a pure probe: bonds report δ, their loads and κ at this state (κ > 0 is
        possible: an imposed state beyond the surface), but nothing breaks, damages, yields
        or re-bonds, and nothing is dissipated. ``failure=True`` applies the criteria as a
        step would: bonds with κ >= 0 break (logged in ``sim.breaks`` at the current step and
        time, the pair handed over to the contact law at once), damage and plastic flow
        update, broken ``rebond`` bonds re-form; time does not advance.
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
        """
        from .io import checkpoint

        checkpoint.save(path, self)

    @staticmethod
    def load_checkpoint(path) -> Simulation:
        """Read a checkpoint written by ``save_checkpoint`` (or ``bondem.io.checkpoint.save``,
        whose ``extra`` ``bondem.io.checkpoint.load`` returns). A corrupt or truncated file,
        or an unknown format version, raises ``BondemInputError``."""
        from .io import checkpoint

        return checkpoint.load(path)[0]

    def __getstate__(self):
        """The state saved by checkpoints (and pickle, copy): everything but scratch."""
        state = self.__dict__.copy()
        for name in ("_scratch_arrays", "_bhot", "_bij", *DERIVED):  # remade by the next run
            state.pop(name, None)
        return state

    def __setstate__(self, state) -> None:
        self.__dict__.update(state)
        self._reset_derived()

    def _reset_derived(self) -> None:
        """Caches of the run entry (the names in DERIVED): none yet."""
        self._kept_ids: dict[str, np.ndarray] = {}  # see _to_internal
        self._kept_internal: dict[str, np.ndarray] = {}
        self._critical_dt_key = None
        self._critical_dt_value = math.inf

    # ------------------------------------------------------------------ outputs
    @property
    def n_pairs_listed(self) -> int:
        return int(self._info[engine.I_NPAIR])

    def listed_pairs(self) -> np.ndarray:
        """The Verlet list as (k, 2) particle ids, lower id first (pairs within r_i+r_j+skin
        at the last rebuild)."""
        ip = self._internal_pid
        owner = np.repeat(np.arange(self._start.shape[0] - 1)[: ip.shape[0]],
                          np.diff(self._start[: ip.shape[0] + 1]))
        k = owner.shape[0]
        pairs = np.column_stack([ip[owner], ip[self._partner[:k]]])
        return np.sort(pairs, axis=1)

    @property
    def n_rebuilds(self) -> int:
        return int(self._info[engine.I_NBUILD])

    def contacts(self) -> dict[str, np.ndarray]:
        """Touching non-bonded particle pairs (by id) with their overlap [m], stored tangential
        force [N], rolling moment [N m] (pair orientation: first id's frame) and, for Luding's
        law, the memory δmax [m]."""
        from .energy import contact_table

        p = self.particles
        return contact_table(p, self._start, self._partner, self._hist, self._internal_pid)

    def energy(self) -> dict[str, float]:
        """Energy terms [J]: kinetic, elastic (from the current contacts), work done on the
        system (gravity, external: forces, walls, prescribed DOFs) and energy dissipated
        (dashpots, Coulomb slip, rolling friction, local damping). ``balance`` = kinetic +
        elastic + dissipated - work, constant in time up to integration error."""
        from .energy import energy_terms

        return energy_terms(self)


def finite_value(name: str, value) -> float:
    """``value`` as a float; any sign allowed; NaN, Inf and non-numbers refused."""
    return finite(name, value)


__all__ = ["Simulation"]
