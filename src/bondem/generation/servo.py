"""The radius-expansion servo shared by the 2D and 3D compactions between fixed walls.

A stage runs the simulation, measures the mean wall pressure (and, for a porosity target,
the porosity), and chooses the factor that multiplies every radius for the next stage: fast
growth while the packing is loose, then a secant step on p(scale) towards the target
pressure (clipped: the contact network is stiff near jamming), shrinking when it
overshoots; for a porosity target, growth by the factor that would close the gap
((1 - n_target)/(1 - n))^(1/d) (the solid volume grows as scale^d), capped by the fast
growth, then relaxation. Converged when the target is met and the unbalanced force ratio is
below ``MAX_UNBALANCED``.

The dimension enters only through the hooks a subclass provides (``_run_stage``,
``_wall_pressure``, ``_porosity``, ``_max_overlap``, ``_unbalanced``, ``_set_radii``) and
the exponent 1/d: ``generation.compaction.WallCompaction`` (disks) and
``spheres.generation.compaction.SphereCompaction`` (spheres) are the two.
"""

from __future__ import annotations

import math

import numpy as np

from ..validation import BondemInputError, in_range, integer, positive

FAST_GROWTH = 2e-3  # the fastest radius growth of a stage [-]
MAX_UNBALANCED = 1e-2  # the unbalanced force ratio of a converged stage [-]
MAX_STAGE_OVERLAP = 0.05  # the overlap (over the smaller radius) a porosity target may cost


def servo_parameters(box, density: float, pressure: float, tolerance: float,
                     stage_steps: int, max_stages: int, porosity: float | None,
                     initial_fraction: float, **extra) -> dict:
    """The checked parameters ``p`` of a radius servo (``extra``: further plain entries,
    e.g. the 2D thickness). Refuses a porosity outside (0, 1 - ``initial_fraction``)."""
    p = {"box": tuple(float(b) for b in box), "density": float(density), **extra,
         "pressure": positive("pressure", pressure),
         "tolerance": in_range("tolerance", tolerance, 1e-6, 0.5),
         "stage_steps": integer("stage_steps", stage_steps, 1),
         "max_stages": integer("max_stages", max_stages, 1),
         "porosity": None if porosity is None else float(porosity)}
    phi = p["porosity"]
    if phi is not None and not 0.0 < phi < 1.0 - initial_fraction:
        raise BondemInputError(f"porosity={porosity!r}: must be in "
                               f"(0, {1 - initial_fraction})")
    return p


def initial_servo_state(s0: float) -> dict:
    """The servo's variables ``v`` at the start (radius scale ``s0``)."""
    return {"scale": s0, "prev": None, "stage": 0, "pw": 0.0, "phi": math.nan,
            "converged": False}


def porosity_growth(phi: float, target: float, dimension: int) -> float:
    """The radius growth [-] that brings porosity ``phi`` to ``target`` (solid volume as
    scale^d), capped by FAST_GROWTH."""
    ratio = (1 - target) / (1 - phi)
    root = math.sqrt(ratio) if dimension == 2 else ratio ** (1.0 / dimension)
    return min(FAST_GROWTH, root - 1)


def pressure_growth(pw: float, pressure: float, scale: float, prev) -> float:
    """The radius growth [-] of the next stage at wall pressure ``pw`` [Pa] against the
    target ``pressure`` [Pa], from the radius ``scale`` and the last stage's
    ``prev`` = [scale, pressure] (None at the first stage)."""
    err = pw / pressure - 1.0
    if pw < 0.05 * pressure or prev is None or pw == prev[1]:
        return FAST_GROWTH if err < 0 else -2e-4  # loose: grow fast (nothing to servo on)
    # secant on p(scale), clipped: the contact network is stiff near jamming
    slope = (pw - prev[1]) / (scale - prev[0])
    growth = (pressure - pw) / slope / scale if slope > 0 else 2e-4 * -np.sign(err)
    return float(np.clip(growth, -5e-4, 1e-3))


class RadiusServo:
    """The stage of a radius-expansion compaction (module doc); ``self.p`` holds the
    parameters (``servo_parameters``), ``self.v`` the variables (``initial_servo_state``),
    ``self.r`` the final radii [m]."""

    dimension = 2
    name = "compact"

    def advance(self) -> bool:
        """One growth stage; True once converged (the radii are then left as they are)."""
        p, v = self.p, self.v
        if v["converged"]:
            return True
        if v["stage"] >= p["max_stages"]:
            goal = (f"porosity {p['porosity']}" if p["porosity"] is not None
                    else f"{p['pressure']:.4g} Pa")
            raise BondemInputError(f"{self.name}: no equilibrium at {goal} after "
                                   f"{p['max_stages']} stages (reached {v['pw']:.4g} Pa); "
                                   "raise max_stages or check the stiffness")
        v["stage"] += 1
        self._run_stage()
        pw = v["pw"] = self._wall_pressure()
        scale, prev, target_phi = v["scale"], v["prev"], p["porosity"]
        if target_phi is not None:
            phi = v["phi"] = self._porosity()
            if self._max_overlap() > MAX_STAGE_OVERLAP:
                raise BondemInputError(f"porosity={target_phi!r}: not reachable by compaction"
                                       f" (overlaps beyond 5 % of the radii at porosity "
                                       f"{phi:.4f}, wall pressure {pw:.4g} Pa)")
            reached = phi <= target_phi + 1e-4
            if reached and self._unbalanced() < MAX_UNBALANCED:
                v["converged"] = True
                return True
            # once there, only relax
            growth = 0.0 if reached else porosity_growth(phi, target_phi, self.dimension)
        else:
            err = pw / p["pressure"] - 1.0
            if abs(err) < p["tolerance"] and self._unbalanced() < MAX_UNBALANCED:
                v["converged"] = True
                return True
            growth = pressure_growth(pw, p["pressure"], scale, prev)
        v["prev"] = [scale, pw]
        v["scale"] = scale * (1.0 + growth)
        self._set_radii(v["scale"] * self.r)
        return False

    # ------------------------------------------------------------------ checkpoints
    def state(self) -> dict:
        """The Python-side variables (plain numbers, the radii array) for a checkpoint."""
        return {"kind": self.kind, "p": self.p, "v": self.v, "r": self.r}

    @classmethod
    def restore(cls, sim, state: dict):
        """The process of ``state()`` driving ``sim`` (from a checkpoint)."""
        self = cls.__new__(cls)
        self.sim, self.r = sim, np.asarray(state["r"], float)
        self.p = dict(state["p"], box=tuple(state["p"]["box"]))
        self.v = dict(state["v"])
        return self

    def status(self) -> dict:
        """What a progress bar shows: pressure [Pa], target [Pa] (NaN for a porosity
        target), stage."""
        target = self.p["pressure"] if self.p["porosity"] is None else math.nan
        return {"pressure": self.v["pw"], "target": target, "stage": self.v["stage"]}

    # hooks of a dimension
    def _run_stage(self) -> None:
        self.sim.run(self.p["stage_steps"])

    def _wall_pressure(self) -> float:
        raise NotImplementedError

    def _porosity(self) -> float:
        raise NotImplementedError

    def _max_overlap(self) -> float:
        raise NotImplementedError

    def _unbalanced(self) -> float:
        raise NotImplementedError

    def _set_radii(self, r: np.ndarray) -> None:
        raise NotImplementedError
