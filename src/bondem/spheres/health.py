"""Blow-up detection for 3D simulations: is the state still physical? The three symptoms
and their thresholds are those of the 2D ``bondem.health`` (shared: ``BlowUpError``, the
limits and the likely cause, from the time step against the critical one): non-finite
values (particles, walls), an overlap (pair or wall) beyond a fraction of the smaller
radius, and kinetic energy growing without a source (the energy balance drifting by more
than a fraction of the energy gone through while the kinetic energy carries that much, or
by far more than the energy ever put in). Each message names the step, the particles
involved and the likely cause."""

from __future__ import annotations

import numpy as np

from ..health import (
    ENERGY_TOLERANCE,
    OVERLAP_LIMIT,
    BlowUpError,
    _check_finite,
    _check_overlaps,
    _contact_overlap,
    _diagnose,
    check_energy,
)
from . import layout as L


def _nonfinite(sim) -> tuple[list[int], str]:
    p = sim.particles
    ok = np.ones(p.n, bool)
    for a in (p.x, p.v, p.q, p.omega, p.force, p.torque):
        ok &= np.isfinite(a).all(axis=1)
    if not ok.all():
        return np.flatnonzero(~ok)[:10].tolist(), "the state of particles"
    for w, wall in enumerate(sim.walls):
        if not (np.isfinite(wall.point).all() and np.isfinite(wall.force).all()):
            return [], f"the position or force of wall {w}; particles"
    return [], ""


def _wall_overlap(sim) -> tuple[float, int, int]:
    """Largest overlap of a sphere with a wall / its radius, the particle id, the wall."""
    from .forces import wall_overlaps

    if not sim.walls:
        return 0.0, -1, -1
    p = sim.particles
    wp = np.array([w.point for w in sim.walls], float).reshape(-1, 3)
    wg = np.array([w.geometry() for w in sim.walls]).reshape(-1, L.NGEO)
    rel = wall_overlaps(p.x, p.radius, wp, wg) / p.radius[:, None]
    k, w = np.unravel_index(int(np.argmax(rel)), rel.shape)
    return float(rel[k, w]), int(k), int(w)


def check(sim, overlap_limit: float = OVERLAP_LIMIT,
          energy_tolerance: float = ENERGY_TOLERANCE, reference: dict | None = None) -> None:
    """Raise ``bondem.health.BlowUpError`` if the state of the 3D ``sim`` is unphysical.

    Parameters
    ----------
    sim : Simulation
        The simulation, between runs.
    overlap_limit : float, optional
        Largest overlap / smaller radius [-] accepted.
    energy_tolerance : float, optional
        Largest balance drift / energy gone through [-] accepted.
    reference : dict, optional
        ``sim.energy()`` when the run started (None: started at rest, unstressed).
    """
    _check_finite(sim, _nonfinite)
    worst, pair = _contact_overlap(sim)
    _check_overlaps(sim, worst, pair, _wall_overlap, overlap_limit)
    check_energy(sim, energy_tolerance, reference)


def diagnose(sim, err: Exception) -> BlowUpError:
    """The ``BlowUpError`` for a ``FloatingPointError`` of ``Simulation.run``: its message,
    the particles involved (non-finite first, else the fastest) and the likely cause."""
    return _diagnose(sim, err, _nonfinite)


__all__ = ["check", "diagnose"]
