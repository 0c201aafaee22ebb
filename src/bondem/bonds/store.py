"""The bond table of a simulation: named views of the bond arrays and the break log."""

from __future__ import annotations

import numpy as np

from . import layout as L
from .criteria import MODE_NAMES


class Bonds:
    """Per-bond arrays readable from Python (one row per bond, SI units).

    i, j: particle ids; dn [m], dt [m], theta [rad] (eqs. 4-6); the loads fn [N], ft [N],
    moment [N m], work conjugates of dn, dt, theta (tension-positive fn = k_n dn, ft = k_t dt,
    moment = k_r theta for the linear law, dashpots included; the moment acting on particle i
    is -moment, see ``bondem.bonds.conjugates``); kappa (eq. 8), its terms kappa_n, kappa_t,
    kappa_m; damage η; intact (bool); mode (failure mode name, "none" while intact); plastic
    displacements plastic (n, 3).
    """

    def __init__(self):
        self.int = np.zeros((0, L.NINT), np.int64)
        self.ref = np.zeros((0, L.NREF))
        self.par = np.zeros((0, L.NPAR))
        self.state = np.zeros((0, L.NSTATE))

    def __len__(self) -> int:
        return self.int.shape[0]

    def append(self, ints, ref, par) -> np.ndarray:
        k0 = len(self)
        self.int = np.ascontiguousarray(np.vstack([self.int, ints]))
        self.ref = np.ascontiguousarray(np.vstack([self.ref, ref]))
        self.par = np.ascontiguousarray(np.vstack([self.par, par]))
        self.state = np.ascontiguousarray(np.vstack([self.state,
                                                     np.zeros((len(ints), L.NSTATE))]))
        return np.arange(k0, len(self))

    i = property(lambda self: self.int[:, L.I_ID1])
    j = property(lambda self: self.int[:, L.I_ID2])
    intact = property(lambda self: self.int[:, L.I_INTACT] == 1)
    dn = property(lambda self: self.state[:, L.S_DN])
    dt = property(lambda self: self.state[:, L.S_DT])
    theta = property(lambda self: self.state[:, L.S_TH])
    fn = property(lambda self: self.state[:, L.S_FN])
    ft = property(lambda self: self.state[:, L.S_FT])
    moment = property(lambda self: self.state[:, L.S_M])
    kappa = property(lambda self: self.state[:, L.S_KAPPA])
    kappa_n = property(lambda self: self.state[:, L.S_KN])
    kappa_t = property(lambda self: self.state[:, L.S_KT])
    kappa_m = property(lambda self: self.state[:, L.S_KM])
    damage = property(lambda self: self.state[:, L.S_ETA])
    plastic = property(lambda self: self.state[:, L.S_DPN:L.S_DPR + 1])
    strength = property(lambda self: self.par[:, L.P_FN:L.P_MC + 1])

    @property
    def mode(self) -> np.ndarray:
        return np.array(MODE_NAMES, dtype=object)[self.int[:, L.I_MODE]]

    def counts_by_mode(self) -> dict[str, int]:
        """Broken bonds per failure mode."""
        broken = ~self.intact
        modes = self.int[broken, L.I_MODE]
        return {name: int(np.sum(modes == k)) for k, name in enumerate(MODE_NAMES) if k}

    @property
    def broken_fraction(self) -> float:
        return float(np.mean(~self.intact)) if len(self) else 0.0


def break_table(chunks, step_time) -> dict[str, np.ndarray]:
    """``Simulation.breaks``: the break log rows (a list of (k, NLOG) arrays) as named
    columns, with the time of each step from ``step_time`` (step -> time [s])."""
    rows = np.vstack(chunks) if chunks else np.zeros((0, L.NLOG))
    out = {"step": rows[:, L.L_STEP].astype(np.int64),
           "bond": rows[:, L.L_BOND].astype(np.int64),
           "i": rows[:, L.L_ID1].astype(np.int64), "j": rows[:, L.L_ID2].astype(np.int64),
           "x": rows[:, L.L_X], "y": rows[:, L.L_Y],
           "mode": np.array(MODE_NAMES, dtype=object)[rows[:, L.L_MODE].astype(int)],
           "fn": rows[:, L.L_FN], "ft": rows[:, L.L_FT], "moment": rows[:, L.L_M],
           "kappa_n": rows[:, L.L_KN], "kappa_t": rows[:, L.L_KT],
           "kappa_m": rows[:, L.L_KM]}
    out["time"] = np.array([step_time.get(int(k), np.nan) for k in out["step"]])
    return out
