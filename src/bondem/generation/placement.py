"""Random sequential addition in a box of any dimension, shared by the disks'
``generation.place_random`` and the spheres' ``spheres.generation.place_random``."""

from __future__ import annotations

import numba
import numpy as np

TRIES_PER_PARTICLE = 400


@numba.njit(cache=True)
def _place_rsa(r, lo, hi, rng, tries):
    """Random sequential addition in the box [lo, hi] (d = len(lo) dimensions): particle k
    takes the first of up to ``tries`` uniform random positions (its coordinates drawn in
    order from ``rng``) that overlaps no placed particle. Returns the positions and the
    index of the first particle that found no room (-1 if all placed). Cell list of side
    2 max(R) (neighbours: the 3^d cells around)."""
    n = r.shape[0]
    d = lo.shape[0]
    h = 2.0 * r.max()
    ncell = np.empty(d, np.int64)
    side = np.empty(d)
    for c in range(d):
        ncell[c] = max(1, int((hi[c] - lo[c]) / h))
        side[c] = (hi[c] - lo[c]) / ncell[c]
    stride = np.ones(d, np.int64)  # row-major: the last axis fastest
    for c in range(d - 2, -1, -1):
        stride[c] = stride[c + 1] * ncell[c + 1]
    head = np.full(stride[0] * ncell[0], -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    x = np.zeros((n, d))
    p = np.empty(d)
    cell = np.empty(d, np.int64)
    near = 3**d
    for k in range(n):
        rk = r[k]
        placed = False
        for _ in range(tries):
            for c in range(d):
                p[c] = lo[c] + rk + rng.random() * (hi[c] - lo[c] - 2 * rk)
                cell[c] = min(ncell[c] - 1, int((p[c] - lo[c]) / side[c]))
            free = True
            for m in range(near):
                flat = 0
                rest = m
                inside = True
                for c in range(d - 1, -1, -1):
                    g = cell[c] + rest % 3 - 1
                    rest //= 3
                    if g < 0 or g >= ncell[c]:
                        inside = False
                        break
                    flat += g * stride[c]
                if not inside:
                    continue
                q = head[flat]
                while q >= 0:
                    s = 0.0
                    for c in range(d):
                        s += (p[c] - x[q, c]) * (p[c] - x[q, c])
                    if s < (rk + r[q]) ** 2:
                        free = False
                        break
                    q = nxt[q]
                if not free:
                    break
            if free:
                flat = 0
                for c in range(d):
                    x[k, c] = p[c]
                    flat += cell[c] * stride[c]
                nxt[k] = head[flat]
                head[flat] = k
                placed = True
                break
        if not placed:
            return x, k
    return x, -1


def place(r: np.ndarray, lo, hi, rng: np.random.Generator) -> tuple[np.ndarray, int]:
    """Centres [m] (n, d) of particles of radii ``r`` [m] placed at random without overlap
    in the box [lo, hi] [m], largest first (``_place_rsa``), and the rank (in that order) of
    the first particle that found no room, -1 when all did."""
    order = np.argsort(-r, kind="stable")
    x, failed = _place_rsa(r[order], np.asarray(lo, float), np.asarray(hi, float), rng,
                           TRIES_PER_PARTICLE)
    out = np.empty_like(x)
    out[order] = x
    return out, int(failed)
