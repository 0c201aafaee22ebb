"""The dimension-free reductions of the measures, shared by the disks' ``bondem.measure`` and
the spheres' ``bondem.spheres.measure``: coordination counting (mean and mechanical), the
unbalanced-force ratio of summed magnitudes, and the invariants of a stress tensor."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


def coordination(z: np.ndarray, interactions: int, min_contacts: int,
                 pairs: np.ndarray | None = None) -> dict:
    """Mean and mechanical coordination of a network.

    ``z`` (n,): interactions of each particle; ``interactions``: their number (each counted
    once, Σ z = 2 × interactions). Rattlers are the particles with fewer than
    ``min_contacts`` interactions (2 for disks, Thornton 2000; 4 for frictional spheres).
    Not iterated (``pairs`` None): Z_m is the mean interactions of the other particles,
    their interactions with rattlers included (2D: (2C - N1)/(N - N0 - N1)). Iterated
    (``pairs`` (k, 2), the interacting pairs): rattlers are removed with their
    interactions until every particle left has at least ``min_contacts``, and Z_m is the
    mean over those, counting only interactions among them. NaN when none is left.

    Returns ``mean`` (2 × interactions / n) and ``mechanical`` [-], ``rattlers``.
    """
    n = z.shape[0]
    keep = z >= min_contacts
    if pairs is None:
        active = int(np.sum(keep))
        total = int(np.sum(z[keep]))
    else:
        pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
        zz = z.copy()
        while True:  # each pass removes every rattler at once: at most n passes
            live = keep[pairs[:, 0]] & keep[pairs[:, 1]]
            zz = np.bincount(pairs[live].ravel(), minlength=n)
            now = keep & (zz >= min_contacts)
            if np.array_equal(now, keep):
                break
            keep = now
        active = int(np.sum(keep))
        total = int(np.sum(zz[keep]))
    return {"mean": 2.0 * interactions / n,
            "mechanical": total / active if active else math.nan,
            "rattlers": n - active}


def force_ratio(mean_net: float, force_sum: float, count: int) -> float:
    """Unbalanced-force ratio [-]: ``mean_net`` (mean |net force| of the free particles,
    [N]) over the mean interaction force ``force_sum`` / ``count`` [N]; 0 when nothing is
    unbalanced and nothing acts, NaN for net forces with no interaction force."""
    if count == 0 or force_sum == 0.0:
        return 0.0 if mean_net == 0.0 else math.nan
    return mean_net / (force_sum / count)


def stress_invariants(sigma: ArrayLike) -> dict:
    """Invariants of a (d, d) stress tensor σ [Pa] (tension-positive; its symmetric part):
    ``pressure`` p = -tr σ / d, ``deviator`` s = σ - (tr σ / d) I, ``principal`` values
    (ascending: the most compressive first), ``q`` = sqrt(3/2 s:s) [Pa] (von Mises; in 3D
    under axisymmetric loads |σ_1 - σ_3|).

    Parameters
    ----------
    sigma : array_like
        σ [Pa], shape (d, d).

    Returns
    -------
    dict
        ``pressure`` [Pa], ``deviator`` [Pa] (d, d), ``principal`` [Pa] (d,), ``q`` [Pa].
    """
    s = np.asarray(sigma, float)
    s = 0.5 * (s + s.T)
    d = s.shape[0]
    mean = float(np.trace(s)) / d
    dev = s - mean * np.eye(d)
    return {"pressure": -mean, "deviator": dev, "principal": np.linalg.eigvalsh(s),
            "q": math.sqrt(1.5 * float(np.sum(dev * dev)))}
