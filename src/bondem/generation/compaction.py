"""Isotropic compaction as a process that can be stepped, watched, checkpointed and resumed.

``generation.compact`` and ``generation.compact_periodic`` run these to the end in one call;
``bondem.scenarios.preparation`` steps them itself, to show progress, honour signals and
write checkpoints (a compaction killed and resumed gives bitwise the same packing). Each
process exposes

* ``advance()``: one unit of work (a growth stage between walls, a servo period block in a
  cell); True once converged, ``BondemInputError`` when the target cannot be reached;
* ``status()``: what a progress bar shows (pressure [Pa], target, error, unbalanced force);
* ``state()`` / ``restore(sim, state)``: the Python-side variables, plain numbers and one
  array, for a checkpoint of ``sim`` (``bondem.io.checkpoint``);
* ``packing()``: the result, a ``generation.Packing``, with ``info["max_overlap"]`` (the
  largest overlap over the smaller radius) and ``info["unbalanced_force_ratio"]``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from ..contact.model import ContactModel
from ..validation import BondemInputError, in_range, integer, positive
from .servo import FAST_GROWTH, RadiusServo, initial_servo_state, servo_parameters

__all__ = ["FAST_GROWTH", "INITIAL_FRACTION", "STAGE_STEPS", "CellCompaction", "Packing",
           "WallCompaction", "restore"]

INITIAL_FRACTION = 0.40  # random sequential placement succeeds well below its 0.547 limit
STAGE_STEPS = 200  # steps of a growth stage between walls (the default)


@dataclass
class Packing:
    """A compacted packing: centres x [m] (n, 2), radii [m], the box (xmin, xmax, ymin, ymax)
    [m] it fills, and what the compaction reached: mean wall pressure [Pa] (before the final
    rescaling, which leaves it unchanged for a linear contact law only), porosity [-],
    coordination number [-], stages and steps it took.

    Parameters
    ----------
    x : numpy.ndarray
        Centres [m], shape (n, 2).
    radius : numpy.ndarray
        Radii [m], shape (n,).
    box : tuple of float
        The rectangle (xmin, xmax, ymin, ymax) [m] it fills (a periodic packing: its cell).
    pressure : float
        Mean wall (or cell) pressure reached [Pa].
    porosity : float
        Porosity reached [-] (NaN where not computed, e.g. after ``carve_disk``).
    coordination : float
        Mean coordination number reached [-] (NaN where not computed).
    stages : int
        Compaction stages it took.
    steps : int
        Time steps it took.
    info : dict, optional
        Further facts (``info["periodic"]``: True for a periodic cell).
    """

    x: np.ndarray
    radius: np.ndarray
    box: tuple[float, float, float, float]
    pressure: float
    porosity: float
    coordination: float
    stages: int
    steps: int
    info: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.radius.shape[0])


def _wall_pressure(sim, box, thickness) -> float:
    w, h = box[1] - box[0], box[3] - box[2]
    lengths = (h, h, w, w)
    return float(np.mean([abs(float(wall.force @ wall.normal)) / (length * thickness)
                          for wall, length in zip(sim.walls, lengths, strict=True)]))


def _max_overlap(sim) -> float:
    """Largest contact overlap over the smaller radius [-]."""
    c = sim.contacts()
    if len(c["i"]) == 0:
        return 0.0
    r = sim.particles.radius
    return float(np.max(c["overlap"] / np.minimum(r[c["i"]], r[c["j"]])))


def _unbalanced(sim) -> float:
    from ..measure import unbalanced_force_ratio

    return unbalanced_force_ratio(sim)


def _model(contact: ContactModel, friction: float) -> ContactModel:
    if not isinstance(contact, ContactModel):
        raise BondemInputError(f"contact={contact!r}: expected a bondem contact model")
    model = copy.copy(contact)
    model.friction = positive("friction", friction, allow_zero=True)
    return model


class _Process:
    def run_to_end(self) -> Packing:
        """Advance until converged; returns the packing."""
        while not self.advance():
            pass
        return self.packing()


class WallCompaction(RadiusServo, _Process):
    """Radius expansion inside four fixed walls to a mean wall ``pressure`` [Pa] (or to a
    ``porosity``); see ``generation.compact`` for the method and the parameters (the
    stage itself is the shared ``servo.RadiusServo``)."""

    kind = "walls"
    unit = "stage"

    def __init__(self, x: np.ndarray, s0: float, r: np.ndarray, box, contact: ContactModel,
                 density: float, pressure: float, friction: float = 0.0,
                 thickness: float = 1.0, tolerance: float = 0.02,
                 stage_steps: int = STAGE_STEPS,
                 max_stages: int = 2000, local_damping: float = 0.7,
                 porosity: float | None = None, threads: int | None = None):
        """Disks of final radii ``r`` [m] placed at ``x`` [m] at radii ``s0 r`` in ``box``
        (``generation.wall_compaction`` places them)."""
        from ..simulation import Simulation
        from ..walls import Line

        self.p = servo_parameters(box, density, pressure, tolerance, stage_steps,
                                  max_stages, porosity, INITIAL_FRACTION,
                                  thickness=float(thickness))
        model = _model(contact, friction)
        self.r = np.asarray(r, float)
        self.sim = Simulation(contact=model, thickness=thickness, local_damping=local_damping,
                              threads=threads)
        self.sim.add_particles(x=x, radius=s0 * self.r, density=density)
        (x0, x1, y0, y1) = self.p["box"]
        for point, normal in (((x0, 0), (1, 0)), ((x1, 0), (-1, 0)), ((0, y0), (0, 1)),
                              ((0, y1), (0, -1))):
            self.sim.add_wall(Line(point=point, normal=normal))
        self.v = initial_servo_state(s0)

    # ------------------------------------------------------------------ the servo's hooks
    def _wall_pressure(self) -> float:
        box, t = self.p["box"], self.p["thickness"]
        w, h = box[1] - box[0], box[3] - box[2]
        lengths = (h, h, w, w)
        return float(np.mean([abs(float(wall.force @ wall.normal)) / (length * t)
                              for wall, length in zip(self.sim.walls, lengths, strict=True)]))

    def _porosity(self) -> float:
        from ..measure import porosity as porosity_in

        return porosity_in(self.sim, self.p["box"])

    def _max_overlap(self) -> float:
        return _max_overlap(self.sim)

    def _unbalanced(self) -> float:
        return _unbalanced(self.sim)

    def _set_radii(self, r) -> None:
        pt = self.sim.particles
        pt.radius = np.ascontiguousarray(r)
        pt.mass = self.p["density"] * np.pi * r**2 * self.p["thickness"]
        pt.inertia = 0.5 * pt.mass * r**2

    def packing(self):
        from ..measure import coordination_number
        from ..measure import porosity as porosity_in

        sim, box, scale = self.sim, self.p["box"], self.v["scale"]
        k = 1.0 / scale  # rescale about the lower-left corner so the radii are the requested
        c = np.array([box[0], box[2]])
        xs = c + (sim.particles.x - c) * k
        new_box = (box[0], box[0] + (box[1] - box[0]) * k, box[2],
                   box[2] + (box[3] - box[2]) * k)
        return Packing(x=xs, radius=self.r.copy(), box=new_box, pressure=self.v["pw"],
                       porosity=porosity_in(sim, box),
                       coordination=coordination_number(sim)["mean"], stages=self.v["stage"],
                       steps=sim.step,
                       info={"radius_scale_before_rescaling": scale,
                             "max_overlap": _max_overlap(sim),
                             "unbalanced_force_ratio": _unbalanced(sim)})


class CellCompaction(_Process):
    """Shrinking a periodic cell with its stress servo to ``pressure`` [Pa]; see
    ``generation.compact_periodic`` for the method and the parameters."""

    kind = "cell"
    unit = "step"

    def __init__(self, x: np.ndarray, r: np.ndarray, width: float, height: float,
                 contact: ContactModel, density: float, pressure: float,
                 friction: float = 0.0, thickness: float = 1.0, tolerance: float = 0.01,
                 every: int = 50, max_steps: int = 2_000_000, local_damping: float = 0.7,
                 max_rate: float | None = None, threads: int | None = None):
        """Disks of radii ``r`` [m] placed at ``x`` [m] in a ``width`` × ``height`` [m] cell
        (``generation.cell_compaction`` places them)."""
        from ..periodic_cell.control import Stress
        from ..simulation import Simulation

        self.p = {"pressure": positive("pressure", pressure),
                  "tolerance": in_range("tolerance", tolerance, 1e-6, 0.5),
                  "max_steps": integer("max_steps", max_steps, 1), "every": int(every)}
        model = _model(contact, friction)
        self.r = np.asarray(r, float)
        self.sim = Simulation(contact=model, thickness=thickness, local_damping=local_damping,
                              threads=threads)
        self.sim.add_particles(x=x, radius=self.r, density=density)
        cell = self.sim.set_cell([[width, 0.0], [0.0, height]])
        target = Stress(-self.p["pressure"], max_rate=max_rate)
        cell.control(xx=target, yy=target, every=every)
        self.v = {"converged": False, "error": math.inf}

    def state(self) -> dict:
        return {"kind": self.kind, "p": self.p, "v": self.v, "r": self.r}

    @classmethod
    def restore(cls, sim, state: dict) -> CellCompaction:
        self = cls.__new__(cls)
        self.sim, self.r = sim, np.asarray(state["r"], float)
        self.p, self.v = dict(state["p"]), dict(state["v"])
        return self

    def advance(self) -> bool:
        """20 servo periods; True once both stresses are at the target and in balance."""
        p, sim = self.p, self.sim
        if self.v["converged"]:
            return True
        if sim.step >= p["max_steps"]:
            raise BondemInputError(f"compact_periodic: no equilibrium at {p['pressure']:.4g} "
                                   f"Pa after {sim.step} steps; raise max_steps or check the "
                                   "stiffness")
        sim.run(20 * p["every"])
        s = sim.cell.stress()["total"]
        target = -p["pressure"]
        err = self.v["error"] = max(abs(s[0, 0] / target - 1.0), abs(s[1, 1] / target - 1.0))
        if err < p["tolerance"] and _unbalanced(sim) < 1e-2:
            self.v["converged"] = True
        return self.v["converged"]

    def status(self) -> dict:
        pw = -0.5 * float(np.trace(self.sim.cell.stress()["total"]))
        return {"pressure": pw, "target": self.p["pressure"], "stage": self.sim.step}

    def packing(self):
        from ..measure import coordination_number
        from ..measure import porosity as porosity_of

        sim = self.sim
        cell = sim.cell
        h = cell.h
        pw = -0.5 * float(np.trace(cell.stress()["total"]))
        return Packing(x=cell.wrap(sim.particles.x), radius=self.r.copy(),
                       box=(0.0, float(h[0, 0]), 0.0, float(h[1, 1])), pressure=pw,
                       porosity=porosity_of(sim),
                       coordination=coordination_number(sim)["mean"],
                       stages=sim.step // self.p["every"], steps=sim.step,
                       info={"periodic": True, "max_overlap": _max_overlap(sim),
                             "unbalanced_force_ratio": _unbalanced(sim)})


PROCESSES = {"walls": WallCompaction, "cell": CellCompaction}


def restore(sim, state: dict):
    """The compaction process of ``state`` (``state()`` of either kind) driving ``sim``."""
    return PROCESSES[state["kind"]].restore(sim, state)
