"""Blow-up detection: is the state of a simulation still physical?

Three symptoms, checked between compiled chunks (cheap next to the chunk itself):
non-finite values in any state array (particles, walls, bonds); an overlap (contact,
compressed bond, or a disk pressed into a wall) beyond a fraction of the smaller radius;
kinetic energy growing without a source (the energy balance of ``Simulation.energy``
drifting, since ``reference``, by more than a fraction of the energy that went into the
system: the energy it started with plus the net work done on it, while the kinetic energy
carries that much). Each gives a message naming the step, the particles involved and the
likely cause. ``diagnose`` turns the engine's own blow-up (``FloatingPointError`` from
``Simulation.run``: a displacement that is NaN or absurd) into the same kind of message.

The energy scale is the energy put in, not the energy dissipated: an unstable integration
(dt above the critical step) makes energy that the dashpots then dissipate, so a scale that
counted the dissipation would grow with the blow-up and hide it.
"""

from __future__ import annotations

import numpy as np

OVERLAP_LIMIT = 0.5  # overlap / smaller radius: contact laws of disks mean nothing beyond
# balance drift and kinetic energy / energy put in. Integration error is ~1e-3 of it, but a
# compressed bond that breaks hands its pair to the contact law with the overlap it had at
# bonding, whose elastic energy the bookkeeping does not count yet (measured: up to 0.8 of
# the work in the small Brazilian test); a blow-up exceeds the energy put in by orders of
# magnitude within one chunk (x3000 at dt = 1.2 x the critical step).
ENERGY_TOLERANCE = 1.0


class BlowUpError(FloatingPointError):
    """The run became unphysical; ``step`` and ``particles`` (ids) say where."""

    def __init__(self, message: str, step: int, particles: list[int]):
        super().__init__(message)
        self.step = step
        self.particles = particles


def _cause(sim) -> str:
    try:
        dtc = sim.critical_dt()
        ratio = sim.dt / dtc
    except Exception:  # noqa: BLE001 - the diagnosis must not fail on a broken state
        return "check dt, stiffnesses and initial overlaps"
    return (f"dt = {sim.dt:.3g} s is {ratio:.2f} x the critical step {dtc:.3g} s; likely "
            "causes: dt too large for the stiffest contact or bond, a stiffness mismatch "
            "between contacts and bonds, or huge initial overlaps")


def _nonfinite(sim) -> tuple[list[int], str]:
    """Ids of the particles whose state (or whose bonds' state) is not finite, and where."""
    p = sim.particles
    finite = np.ones(p.n, bool)
    for a in (p.x, p.v, p.force):
        finite &= np.isfinite(a).all(axis=1)
    for a in (p.theta, p.omega, p.torque):
        finite &= np.isfinite(a)
    if not finite.all():
        return np.flatnonzero(~finite)[:10].tolist(), "the state of particles"
    b = sim.bonds
    if len(b):
        bad = ~(np.isfinite(b.state).all(axis=1) & np.isfinite(b.ref).all(axis=1))
        if bad.any():
            k = np.flatnonzero(bad)[:5]
            ids = np.unique(np.concatenate([b.i[k], b.j[k]])).tolist()
            return ids, f"the state of bonds {k.tolist()} between particles"
    for w, wall in enumerate(sim.walls):
        if not (np.isfinite(wall.point).all() and np.isfinite(wall.force).all()):
            return [], f"the position or force of wall {w}; particles"
    return [], ""


def _wall_overlap(sim) -> tuple[float, int, int]:
    """Largest overlap of a disk with a wall / its radius, the particle id and the wall."""
    p = sim.particles
    worst, who, wall_id = 0.0, -1, -1
    for w, wall in enumerate(sim.walls):
        rel = (p.radius - (p.x - wall.point) @ wall.normal) / p.radius
        k = int(np.argmax(rel))
        if rel[k] > worst:
            worst, who, wall_id = float(rel[k]), k, w
    return worst, who, wall_id


def check(sim, overlap_limit: float = OVERLAP_LIMIT,
          energy_tolerance: float = ENERGY_TOLERANCE, reference: dict | None = None) -> None:
    """Raise ``BlowUpError`` if the state of ``sim`` is unphysical (see the module docstring).

    ``reference``: ``sim.energy()`` when the run started (its energy content and the
    accumulators then); None for a simulation that started at rest, unstressed, with empty
    energy accumulators."""
    ids, where = _nonfinite(sim)
    if where:
        raise BlowUpError(f"step {sim.step}: NaN or Inf in {where} {ids}; " + _cause(sim),
                          sim.step, ids)
    p = sim.particles
    c = sim.contacts()
    worst, pair = 0.0, None
    if len(c["i"]):
        rel = c["overlap"] / np.minimum(p.radius[c["i"]], p.radius[c["j"]])
        k = int(np.argmax(rel))
        worst, pair = float(rel[k]), (int(c["i"][k]), int(c["j"][k]))
    b = sim.bonds
    if len(b):
        rel = -b.dn / np.minimum(p.radius[b.i], p.radius[b.j])
        rel[~b.intact] = 0.0
        k = int(np.argmax(rel))
        if rel[k] > worst:
            worst, pair = float(rel[k]), (int(b.i[k]), int(b.j[k]))
    if worst > overlap_limit:
        raise BlowUpError(f"step {sim.step}: overlap of particles {list(pair)} is {worst:.2f} of "
                     f"the smaller radius (limit {overlap_limit}); " + _cause(sim),
                     sim.step, list(pair))
    worst, k, w = _wall_overlap(sim)
    if worst > overlap_limit:
        raise BlowUpError(f"step {sim.step}: particle {k} overlaps wall {w} by {worst:.2f} of "
                          f"its radius (limit {overlap_limit}); " + _cause(sim), sim.step, [k])
    e = sim.energy()
    r = reference or {"balance": 0.0, "work": 0.0, "kinetic": 0.0, "elastic": 0.0}
    scale = abs(e["work"] - r["work"]) + r["kinetic"] + r["elastic"]
    drift = abs(e["balance"] - r["balance"])
    if scale > 0 and drift > energy_tolerance * scale and e["kinetic"] > energy_tolerance * scale:
        speed = np.hypot(*p.v.T)
        ids = np.argsort(-speed)[:5].tolist()
        raise BlowUpError(f"step {sim.step}: kinetic energy {e['kinetic']:.3g} J grew without a "
                     f"source (energy balance off by {drift:.3g} J of {scale:.3g} J); "
                     f"fastest particles {ids}; " + _cause(sim), sim.step, ids)


def diagnose(sim, err: FloatingPointError) -> BlowUpError:
    """The ``BlowUpError`` for a ``FloatingPointError`` raised by ``Simulation.run`` (the
    engine stopped on a NaN or absurd displacement): its message plus the particles involved
    (those with a non-finite state, else the fastest) and the likely cause."""
    if isinstance(err, BlowUpError):
        return err
    step = int(getattr(sim, "step", -1))
    try:
        ids, _ = _nonfinite(sim)
        if not ids:
            speed = np.hypot(*sim.particles.v.T)
            speed[~np.isfinite(speed)] = np.inf
            ids = np.argsort(-speed, kind="stable")[:5].tolist()
        what = f"particles involved (fastest or non-finite first): {ids}"
    except Exception:  # noqa: BLE001 - the diagnosis must not hide the blow-up itself
        ids, what = [], "particles involved: unknown"
    return BlowUpError(f"{err}; {what}; " + _cause(sim), step, ids)
