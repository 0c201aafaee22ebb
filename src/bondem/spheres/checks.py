"""Validation of a 3D simulation's state before a run (a mixin of ``Simulation``, as the 2D
``state_checks``): what the kernels cannot handle is refused with a ``BondemInputError``
naming the array, the index, the value and what is allowed."""

from __future__ import annotations

import numpy as np

from ..state_checks import check_masses, check_walls
from ..validation import (
    COINCIDENT_TOLERANCE,
    BondemInputError,
    check_coordinates,
    finite_array,
)


class StateChecks3:
    """Mixin of ``bondem.spheres.Simulation``: checks of the particles and walls."""

    def _validate_state(self) -> None:
        """Non-finite state, radii, masses or inertias not > 0, a material index out of
        range, non-unit quaternions, coordinates beyond ±1e9 smallest radii, a centre on or
        behind a wall (inside a body); coincident centres are refused after the rebuild
        (``_check_coincident``: the list holds the candidate pairs)."""
        p = self.particles
        n = p.n
        for name in ("x", "v", "omega", "ext_force", "ext_torque", "force", "torque"):
            setattr(p, name, finite_array(f"particles.{name}", getattr(p, name), (3,), n))
        p.q = finite_array("particles.q", p.q, (4,), n)
        norm = np.linalg.norm(p.q, axis=1)
        bad = ~(np.abs(norm - 1.0) <= 1e-6)
        if bad.any():
            k = int(np.argmax(bad))
            raise BondemInputError(f"particles.q[{k}]={p.q[k].tolist()}: orientations must be "
                                   f"unit quaternions (w, x, y, z) (norm {float(norm[k])!r})")
        for name in ("material", "dof", "id"):
            a = np.ascontiguousarray(getattr(p, name), np.int64)
            if a.shape != (n,):
                raise BondemInputError(f"particles.{name}: shape {a.shape}, expected ({n},)")
            setattr(p, name, a)
        check_masses(self)
        if not np.array_equal(np.sort(p.id), np.arange(n)):
            raise BondemInputError("particles.id: must be the ids 0..n-1 (do not edit)")
        if not n:
            return
        check_coordinates("particles.x", p.x, float(p.radius.min()))
        check_walls(self)

    def _check_coincident(self) -> None:
        """Refuse coincident centres (no contact normal) among the listed pairs (called
        after a rebuild, particles in the list's order)."""
        p = self.particles
        npair = int(self._info[0])
        if npair == 0:
            return
        owner = np.repeat(np.arange(p.n), np.diff(self._start[: p.n + 1]))
        j = self._partner[:npair]
        d = np.linalg.norm(p.x[owner] - p.x[j], axis=1)
        close = d <= COINCIDENT_TOLERANCE * np.minimum(p.radius[owner], p.radius[j])
        if close.any():
            k = int(np.argmax(close))
            a, b = sorted((int(p.id[owner[k]]), int(p.id[j[k]])))
            raise BondemInputError(
                f"particles.x: particles {a} and {b} have coincident centres (distance "
                f"{float(d[k])!r} m <= {COINCIDENT_TOLERANCE:g} × the smaller radius): a "
                "contact has no normal; remove the duplicate or move it")
