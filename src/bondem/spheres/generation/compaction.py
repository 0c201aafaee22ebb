"""Isotropic compaction of spheres as a process that can be stepped, watched, checkpointed and
resumed: radius expansion inside six fixed plane walls, servo-controlled on their mean
pressure (or on the porosity) by the stage shared with 2D (``generation.servo.RadiusServo``);
the hooks here are the 3D ones (six walls' areas, sphere masses, the 3D measures).
``spheres.generation.compact`` runs one to the end; ``resume`` continues one from its
checkpoint.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from ...contact.model import ContactModel
from ...contact.normal import HERTZ
from ...generation.compaction import Packing, _model, _Process
from ...generation.servo import RadiusServo, initial_servo_state, servo_parameters
from ...io import checkpoint
from .. import measure

INITIAL_FRACTION = 0.25  # random sequential addition of spheres jams near 0.38 (less in
# a small box: the walls keep the centres a radius away)
STAGE_STEPS = 200  # steps of a growth stage (the default, as 2D)


@dataclass
class SpherePacking(Packing):
    """A compacted packing of spheres: centres ``x`` [m] (n, 3), ``radius`` [m] (n,), the
    ``box`` (xmin, xmax, ymin, ymax, zmin, zmax) [m] it fills, and what the compaction
    reached: mean wall ``pressure`` [Pa], ``porosity`` [-] of the box, mean
    ``coordination`` [-], ``stages`` and ``steps``; ``info``: ``max_overlap`` (over the
    smaller radius), ``unbalanced_force_ratio``, ``mechanical_coordination``,
    ``radius_scale_before_rescaling`` s and ``pressure_after_rescaling`` [Pa]. The
    pressure is the compaction's, before the final rescaling of every length by 1/s; in 3D
    that rescaling leaves a Hertz packing's pressure unchanged (f ∝ √R δ^(3/2) scales as
    the area) but multiplies a linear (or Luding) one's by s (f ∝ δ): a box chosen for
    s near 1 (``dense_box``) keeps both. The 2D ``generation.Packing``'s fields, in 3D."""


class SphereCompaction(RadiusServo, _Process):
    """Radius expansion of spheres inside six fixed plane walls to a mean wall ``pressure``
    [Pa] (or to a ``porosity``); see ``spheres.generation.compact`` for the parameters.

    Spheres of final radii ``r`` [m] placed at ``x`` [m] at radii ``s0 r`` in ``box``
    (``spheres.generation.sphere_compaction`` places them)."""

    kind = "spheres"
    unit = "stage"
    dimension = 3

    def __init__(self, x: np.ndarray, s0: float, r: np.ndarray, box, contact: ContactModel,
                 density: float, pressure: float, friction: float = 0.0,
                 tolerance: float = 0.02, stage_steps: int = STAGE_STEPS,
                 max_stages: int = 2000, local_damping: float = 0.7,
                 porosity: float | None = None, threads: int | None = None):
        from ..simulation import Simulation
        from ..walls import PlaneWall

        self.p = servo_parameters(box, density, pressure, tolerance, stage_steps,
                                  max_stages, porosity, INITIAL_FRACTION)
        self.r = np.asarray(r, float)
        self.sim = Simulation(_model(contact, friction), local_damping=local_damping,
                              threads=threads)
        self.sim.add_particles(x, s0 * self.r, density=density)
        b = self.p["box"]
        for axis in range(3):
            normal = np.eye(3)[axis]
            self.sim.add_wall(PlaneWall(normal * b[2 * axis], normal))
            self.sim.add_wall(PlaneWall(normal * b[2 * axis + 1], -normal))
        self.v = initial_servo_state(s0)

    # ------------------------------------------------------------------ checkpoints
    def save(self, path) -> None:
        """Checkpoint the compaction (``bondem.io.checkpoint``: the simulation, and this
        process's variables as JSON in ``extra``)."""
        st = self.state()
        checkpoint.save(path, self.sim, extra={
            "radii": st["r"], "compaction": json.dumps({k: st[k] for k in ("kind", "p", "v")})})

    @classmethod
    def load(cls, path) -> SphereCompaction:
        """The process saved by ``save`` at ``path``."""
        from ..simulation import Simulation

        sim, extra = checkpoint.load(path, kind=Simulation)
        return cls.restore(sim, dict(json.loads(extra["compaction"]), r=extra["radii"]))

    # ------------------------------------------------------------------ the servo's hooks
    def _areas(self) -> tuple[float, ...]:
        b = self.p["box"]
        lx, ly, lz = b[1] - b[0], b[3] - b[2], b[5] - b[4]
        return (ly * lz, ly * lz, lx * lz, lx * lz, lx * ly, lx * ly)

    def _wall_pressure(self) -> float:
        return float(np.mean([abs(float(w.force @ w.normal)) / a
                              for w, a in zip(self.sim.walls, self._areas(), strict=True)]))

    def _porosity(self) -> float:
        return measure.porosity(self.sim, self.p["box"])

    def _max_overlap(self) -> float:
        c = self.sim.contacts()
        if len(c["i"]) == 0:
            return 0.0
        r = self.sim.particles.radius
        return float(np.max(c["overlap"] / np.minimum(r[c["i"]], r[c["j"]])))

    def _unbalanced(self) -> float:
        return measure.unbalanced_force_ratio(self.sim)

    def _set_radii(self, r: np.ndarray) -> None:
        pt = self.sim.particles
        pt.radius = np.ascontiguousarray(r)
        pt.mass = self.p["density"] * (4.0 / 3.0 * math.pi) * r**3
        pt.inertia = 0.4 * pt.mass * r**2

    # ------------------------------------------------------------------ the result
    def packing(self) -> SpherePacking:
        """The converged packing, rescaled about the box's lower corner so that the radii
        are exactly the requested ones."""
        sim, b, scale = self.sim, self.p["box"], self.v["scale"]
        k = 1.0 / scale
        lo = np.array(b[0::2])
        hi = lo + (np.array(b[1::2]) - lo) * k
        z = measure.coordination_number(sim)
        return SpherePacking(
            x=lo + (sim.particles.x - lo) * k, radius=self.r.copy(),
            box=(float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]),
                 float(hi[2])),
            pressure=self.v["pw"], porosity=measure.porosity(sim, b),
            coordination=z["mean"], stages=self.v["stage"], steps=sim.step,
            info={"radius_scale_before_rescaling": scale,
                  "pressure_after_rescaling": self.v["pw"] * (
                      1.0 if sim.contact.law == HERTZ else scale),
                  "max_overlap": self._max_overlap(),
                  "unbalanced_force_ratio": self._unbalanced(),
                  "mechanical_coordination": z["mechanical"]})
