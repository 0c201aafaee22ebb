"""Blow-up detection: is the state of a simulation still physical?

Three symptoms, checked between compiled chunks (cheap next to the chunk itself):
non-finite values in any state array (particles, walls, bonds); an overlap (contact,
compressed bond, or a disk pressed into a wall) beyond a fraction of the smaller radius;
kinetic energy growing without a source (the energy balance of ``Simulation.energy``
drifting, since ``reference``, by more than a fraction of the energy that went through the
system while the kinetic energy carries that much; or by far more than the energy ever put
in, while the kinetic energy alone exceeds it). Each gives a message naming the step, the
particles involved and the likely cause. ``diagnose`` turns the engine's own blow-up
(``FloatingPointError`` from ``Simulation.run``: a displacement that is NaN or absurd) into
the same kind of message.

Why two energy tests: an unstable integration (dt above the critical step) makes energy
that the dashpots dissipate as fast as it is made; the energy gone through (work, elastic,
dissipated) then grows with the blow-up itself and hides it, so the drift is also compared
with the energy put in (the energy at the start plus the net work): x3000 at dt = 1.2 x the
critical step, within one chunk.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

OVERLAP_LIMIT = 0.5  # overlap / smaller radius: contact laws of disks mean nothing beyond
# balance drift and kinetic energy / energy gone through. The integration error of a sound
# run is first order in dt: 3e-3 of the work in the flagship (brittle failure included, the
# bond -> contact hand-over being booked exactly), 1.3e-2 in the long Luding run; a blow-up
# grows past any bound within a chunk (x3000 measured), so the margin costs nothing
ENERGY_TOLERANCE = 0.25
ENERGY_INPUT_FACTOR = 10.0  # balance drift / energy put in (with kinetic > energy put in)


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
    head = f"dt = {sim.dt:.3g} s is {ratio:.2f} x the critical step {dtc:.3g} s"
    if ratio > 1.0:
        return head + ("; likely cause: dt too large for the stiffest contact or bond (lower "
                       "dt or loading.safety)")
    return head + ("; likely causes: a stiffness mismatch between contacts and bonds (an "
                   "interaction stiffer than the critical step assumes), huge overlaps, or a "
                   "state set between runs (velocities, positions, boundaries far too fast)")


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
        rel = (p.radius - wall.distance(p.x, p.radius)) / p.radius
        k = int(np.argmax(rel))
        if rel[k] > worst:
            worst, who, wall_id = float(rel[k]), k, w
    return worst, who, wall_id


def check(sim, overlap_limit: float = OVERLAP_LIMIT,
          energy_tolerance: float = ENERGY_TOLERANCE, reference: dict | None = None) -> None:
    """Raise ``BlowUpError`` if the state of ``sim`` is unphysical (see the module docstring).

    ``reference``: ``sim.energy()`` when the run started (its energy content and the
    accumulators then: ``balance``, ``work``, ``kinetic``, ``elastic``, ``dissipated``);
    None for a simulation that started at rest, unstressed, with empty accumulators."""
    _check_finite(sim, _nonfinite)
    p = sim.particles
    worst, pair = _contact_overlap(sim)
    b = sim.bonds
    if len(b):
        rel = -b.dn / np.minimum(p.radius[b.i], p.radius[b.j])
        rel[~b.intact] = 0.0
        k = int(np.argmax(rel))
        if rel[k] > worst:
            worst, pair = float(rel[k]), (int(b.i[k]), int(b.j[k]))
    _check_overlaps(sim, worst, pair, _wall_overlap, overlap_limit)
    check_energy(sim, energy_tolerance, reference)


def _check_finite(sim, nonfinite: Callable) -> None:
    """``BlowUpError`` if ``nonfinite(sim)`` (the dimension's own) finds a non-finite state."""
    ids, where = nonfinite(sim)
    if where:
        raise BlowUpError(f"step {sim.step}: NaN or Inf in {where} {ids}; " + _cause(sim),
                          sim.step, ids)


def _contact_overlap(sim) -> tuple[float, tuple[int, int] | None]:
    """The largest overlap of the contacts / the smaller radius [-] and its pair (2D or 3D;
    0 and None without contacts)."""
    p = sim.particles
    c = sim.contacts()
    if not len(c["i"]):
        return 0.0, None
    rel = c["overlap"] / np.minimum(p.radius[c["i"]], p.radius[c["j"]])
    k = int(np.argmax(rel))
    return float(rel[k]), (int(c["i"][k]), int(c["j"][k]))


def _check_overlaps(sim, worst: float, pair, wall_overlap: Callable,
                    overlap_limit: float) -> None:
    """``BlowUpError`` if the largest pair overlap ``worst`` / smaller radius (of ``pair``)
    or the largest wall overlap / radius (``wall_overlap(sim)``, the dimension's own: it,
    the particle, the wall) exceeds ``overlap_limit``."""
    if worst > overlap_limit:
        raise BlowUpError(f"step {sim.step}: overlap of particles {list(pair)} is {worst:.2f} of "
                     f"the smaller radius (limit {overlap_limit}); " + _cause(sim),
                     sim.step, list(pair))
    worst, k, w = wall_overlap(sim)
    if worst > overlap_limit:
        raise BlowUpError(f"step {sim.step}: particle {k} overlaps wall {w} by {worst:.2f} of "
                          f"its radius (limit {overlap_limit}); " + _cause(sim), sim.step, [k])


def _speed(v: np.ndarray) -> np.ndarray:
    """Speeds [m/s] of velocities (n, 2) or (n, 3)."""
    return np.hypot(*v.T) if v.shape[1] == 2 else np.linalg.norm(v, axis=1)


def check_energy(sim, energy_tolerance: float = ENERGY_TOLERANCE,
                 reference: dict | None = None) -> None:
    """Raise ``BlowUpError`` if the kinetic energy of ``sim`` grew without a source.

    The test of ``check`` (see the module docstring), for a 2D or a 3D simulation.

    Parameters
    ----------
    sim : Simulation
        A ``bondem.Simulation`` or ``bondem.spheres.Simulation``, between runs.
    energy_tolerance : float, optional
        Largest balance drift / energy gone through [-] accepted.
    reference : dict, optional
        ``sim.energy()`` [J] when the run started (None: started at rest, unstressed).

    Raises
    ------
    BlowUpError
        Naming the step, the five fastest particles and the likely cause.
    """
    e = sim.energy()
    r = reference or {}
    put_in = abs(e["work"] - r.get("work", 0.0)) + r.get("kinetic", 0.0) + r.get("elastic", 0.0)
    through = put_in + e["elastic"] + e["dissipated"] - r.get("dissipated", 0.0)
    drift = abs(e["balance"] - r.get("balance", 0.0))
    seen = through > 0 and drift > energy_tolerance * through \
        and e["kinetic"] > energy_tolerance * through
    hidden = put_in > 0 and drift > ENERGY_INPUT_FACTOR * put_in and e["kinetic"] > put_in
    if seen or hidden:
        speed = _speed(sim.particles.v)
        ids = np.argsort(-speed)[:5].tolist()
        raise BlowUpError(f"step {sim.step}: kinetic energy {e['kinetic']:.3g} J grew without a "
                     f"source (energy balance off by {drift:.3g} J; energy put in "
                     f"{put_in:.3g} J, gone through {through:.3g} J); "
                     f"fastest particles {ids}; " + _cause(sim), sim.step, ids)


def diagnose(sim, err: Exception) -> BlowUpError:
    """The ``BlowUpError`` for a ``FloatingPointError`` raised by ``Simulation.run`` (the
    engine stopped on a NaN or absurd displacement), or for the input error of a state that
    the run itself made invalid: its message plus the particles involved (those with a
    non-finite state, else the fastest) and the likely cause."""
    return _diagnose(sim, err, _nonfinite)


def _diagnose(sim, err: Exception, nonfinite: Callable) -> BlowUpError:
    """``diagnose`` with the dimension's own ``nonfinite(sim)``."""
    if isinstance(err, BlowUpError):
        return err
    step = int(getattr(sim, "step", -1))
    try:
        ids, _ = nonfinite(sim)
        if not ids:
            speed = _speed(sim.particles.v)
            speed[~np.isfinite(speed)] = np.inf
            ids = np.argsort(-speed, kind="stable")[:5].tolist()
        what = f"particles involved (fastest or non-finite first): {ids}"
    except Exception:  # noqa: BLE001 - the diagnosis must not hide the blow-up itself
        ids, what = [], "particles involved: unknown"
    text = str(err) if str(err).startswith("step ") else f"step {step}: {err}"
    return BlowUpError(f"{text}; {what}; " + _cause(sim), step, ids)
