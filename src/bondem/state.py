"""Particle state: a structure of NumPy arrays, SI units, indexed by particle id between runs.

During ``Simulation.run`` the arrays are reordered into cell order for speed; they are put
back into id order before any callback sees them and when the run returns.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# per-particle DOF control bits (see Simulation.prescribe)
FIX_X = 1
FIX_Y = 2
FIX_ROT = 4

FIELDS_2 = ("x", "v", "force", "ext_force")
FIELDS_1 = ("theta", "omega", "torque", "radius", "mass", "inertia", "ext_torque")
FIELDS_INT = ("material", "dof", "id")


class Particles:
    """Disks (cylinders of thickness ``thickness``).

    x [m] (n, 2) centres; v [m/s] (n, 2); theta [rad] rotation; omega [rad/s]; force [N] (n, 2)
    and torque [N m]: the net force and moment of the last step (contacts, walls, gravity,
    external; local damping excluded); radius [m]; mass [kg] = ρ π R² t; inertia [kg m²] =
    m R²/2; material: index into ``Simulation.materials``; dof: bits FIX_X | FIX_Y | FIX_ROT
    of velocity components held at their prescribed value; id: stable particle id;
    ext_force [N] / ext_torque [N m]: constant external loads added every step.
    """

    def __init__(self):
        for f in FIELDS_2:
            setattr(self, f, np.zeros((0, 2)))
        for f in FIELDS_1:
            setattr(self, f, np.zeros(0))
        self.material = np.zeros(0, np.int64)
        self.dof = np.zeros(0, np.int64)
        self.id = np.zeros(0, np.int64)

    @property
    def n(self) -> int:
        return int(self.radius.shape[0])

    def __len__(self) -> int:
        return self.n

    def arrays(self) -> dict[str, np.ndarray]:
        return {f: getattr(self, f) for f in FIELDS_2 + FIELDS_1 + FIELDS_INT}

    def append(self, **cols: np.ndarray) -> None:
        for f, a in self.arrays().items():
            setattr(self, f, np.ascontiguousarray(np.concatenate([a, cols[f]])))


_FNV_PRIME = np.uint64(0x100000001B3)
_FNV_OFFSET = np.uint64(0xCBF29CE484222325)
_SHIFT = np.uint64(29)


@njit(cache=True, inline="always")
def _step(h, w):
    # FNV-1a, then an xor-shift that carries the high bits down: without it a change
    # confined to the top bit (a sign flip: a velocity reversed) stays in the top bit, and
    # two sign flips cancel. Both parts are bijections of h.
    h = (h ^ w) * _FNV_PRIME
    return h ^ (h >> _SHIFT)


@njit(cache=True)
def _fold_words(words, h):
    # four interleaved lanes (four independent multiply chains instead of one), folded into
    # one at the end. Each step is a bijection of its lane's running value and the fold is a
    # bijection of each lane, so a change of any one word always changes the digest.
    n = words.shape[0]
    h0 = h
    h1 = h ^ np.uint64(1)
    h2 = h ^ np.uint64(2)
    h3 = h ^ np.uint64(3)
    m = n - n % 4
    for k in range(0, m, 4):
        h0 = _step(h0, words[k])
        h1 = _step(h1, words[k + 1])
        h2 = _step(h2, words[k + 2])
        h3 = _step(h3, words[k + 3])
    for k in range(m, n):
        h0 = _step(h0, words[k])
    return _step(_step(_step(h0, h1), h2), h3)


def digest(arrays) -> int:
    """A 64-bit digest of the contents, dtypes and shapes of ``arrays``, to notice that a
    user changed the state between two runs. Not cryptographic: hashlib's blake2b took
    ~0.4 µs per particle at each run call (~10 % of a 300-step run of 10 000 disks); this
    pass over the words takes a tenth of that."""
    h = _FNV_OFFSET
    for a in arrays:
        a = np.ascontiguousarray(a)
        head = np.array([a.dtype.num, a.ndim, *a.shape], np.int64).view(np.uint64)
        h = np.uint64(_fold_words(head, h))  # numba hands uint64 back as a Python int
        if a.dtype.itemsize == 8:
            words = a.reshape(-1).view(np.uint64)
        else:  # rare (arrays not yet validated to float64 / int64): pad the bytes
            raw = a.tobytes()
            words = np.frombuffer(raw + bytes(-len(raw) % 8), np.uint64)
        h = np.uint64(_fold_words(words, h))
    return int(h)
