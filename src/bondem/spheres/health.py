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
    ENERGY_INPUT_FACTOR,
    ENERGY_TOLERANCE,
    OVERLAP_LIMIT,
    BlowUpError,
    _cause,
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
    ids, where = _nonfinite(sim)
    if where:
        raise BlowUpError(f"step {sim.step}: NaN or Inf in {where} {ids}; " + _cause(sim),
                          sim.step, ids)
    p = sim.particles
    c = sim.contacts()
    if len(c["i"]):
        rel = c["overlap"] / np.minimum(p.radius[c["i"]], p.radius[c["j"]])
        k = int(np.argmax(rel))
        if rel[k] > overlap_limit:
            pair = [int(c["i"][k]), int(c["j"][k])]
            raise BlowUpError(f"step {sim.step}: overlap of particles {pair} is "
                              f"{float(rel[k]):.2f} of the smaller radius (limit "
                              f"{overlap_limit}); " + _cause(sim), sim.step, pair)
    if sim.walls:
        worst, k, w = _wall_overlap(sim)
        if worst > overlap_limit:
            raise BlowUpError(f"step {sim.step}: particle {k} overlaps wall {w} by "
                              f"{worst:.2f} of its radius (limit {overlap_limit}); "
                              + _cause(sim), sim.step, [k])
    e = sim.energy()
    r = reference or {}
    put_in = abs(e["work"] - r.get("work", 0.0)) + r.get("kinetic", 0.0) + r.get("elastic",
                                                                               0.0)
    through = put_in + e["elastic"] + e["dissipated"] - r.get("dissipated", 0.0)
    drift = abs(e["balance"] - r.get("balance", 0.0))
    seen = through > 0 and drift > energy_tolerance * through \
        and e["kinetic"] > energy_tolerance * through
    hidden = put_in > 0 and drift > ENERGY_INPUT_FACTOR * put_in and e["kinetic"] > put_in
    if seen or hidden:
        ids = np.argsort(-np.linalg.norm(p.v, axis=1))[:5].tolist()
        raise BlowUpError(f"step {sim.step}: kinetic energy {e['kinetic']:.3g} J grew "
                          f"without a source (energy balance off by {drift:.3g} J; energy "
                          f"put in {put_in:.3g} J, gone through {through:.3g} J); fastest "
                          f"particles {ids}; " + _cause(sim), sim.step, ids)


def diagnose(sim, err: Exception) -> BlowUpError:
    """The ``BlowUpError`` for a ``FloatingPointError`` of ``Simulation.run``: its message,
    the particles involved (non-finite first, else the fastest) and the likely cause."""
    if isinstance(err, BlowUpError):
        return err
    step = int(getattr(sim, "step", -1))
    try:
        ids, _ = _nonfinite(sim)
        if not ids:
            speed = np.linalg.norm(sim.particles.v, axis=1)
            speed[~np.isfinite(speed)] = np.inf
            ids = np.argsort(-speed, kind="stable")[:5].tolist()
        what = f"particles involved (fastest or non-finite first): {ids}"
    except Exception:  # noqa: BLE001 - the diagnosis must not hide the blow-up itself
        ids, what = [], "particles involved: unknown"
    text = str(err) if str(err).startswith("step ") else f"step {step}: {err}"
    return BlowUpError(f"{text}; {what}; " + _cause(sim), step, ids)


__all__ = ["check", "diagnose"]
