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

    The tables ``int`` (nb, NINT), ``ref`` (nb, NREF), ``par`` (nb, NPAR) and ``state``
    (nb, NSTATE) have the columns of ``bondem.bonds.layout``; ``ref``, ``par`` and ``state``
    are writable views of the record the bond pass reads (``rec``, ``st``: see the layout's
    module doc), so there is one copy of each number.
    """

    def __init__(self):
        self.int = np.zeros((0, L.NINT), np.int32)
        self.rec = np.zeros((0, L.NREC))  # inverse strengths, ref, par (``layout``)
        self.st = np.zeros((L.NSTATE, 0))  # the state, column-wise

    # the user's tables: views of the record (``layout``), writable
    ref = property(lambda self: self.rec[:, L.REF:L.REF + L.NREF])
    par = property(lambda self: self.rec[:, L.PAR:L.PAR + L.NPAR])
    state = property(lambda self: self.st.T)

    @ref.setter
    def ref(self, value) -> None:
        self.rec[:, L.REF:L.REF + L.NREF] = value

    @par.setter
    def par(self, value) -> None:
        self.rec[:, L.PAR:L.PAR + L.NPAR] = value

    @state.setter
    def state(self, value) -> None:
        self.st[:] = np.asarray(value).T

    def __len__(self) -> int:
        return self.int.shape[0]

    def append(self, ints, ref, par) -> np.ndarray:
        """Add bonds with the rows ``ints`` (k, NINT), ``ref`` (k, NREF) and ``par``
        (k, NPAR); their state 0. Each table is allocated once at its new size (no
        intermediate copy: at set-up this is the peak of a large sample's memory)."""
        k0 = len(self)
        n = k0 + len(ints)
        grown = np.empty((n, L.NINT), np.int32)
        grown[:k0] = self.int
        grown[k0:] = ints
        self.int = grown
        rec = np.empty((n, L.NREC))
        rec[:k0] = self.rec
        rec[k0:, :L.REF] = 0.0  # (derived at the run's entry)
        rec[k0:, L.REF:L.REF + L.NREF] = ref
        rec[k0:, L.PAR:L.PAR + L.NPAR] = par
        self.rec = rec
        st = np.zeros((L.NSTATE, n))  # (pages never written, e.g. an elastic bond's
        st[:, :k0] = self.st  # damage and plastic rows, take no memory)
        self.st = st
        return np.arange(k0, n)

    def __getstate__(self) -> dict:
        """Checkpoint format 6: ``int`` (int32), ``rec`` without its derived inverse strengths
        (``record``: ref then par) and ``st`` (column-wise); format 5 had ``int`` in int64."""
        return {"int": self.int, "record": self.rec[:, L.REF:], "st": self.st}

    def __setstate__(self, state: dict) -> None:
        """Format 6 (``__getstate__``), 5 (the same with ``int`` in int64, read as int32: ids
        and flags fit) or formats 1 to 4 (``int``, ``ref``, ``par``, row-wise ``state``; 1 to 3
        without the dashpot loads S_FDN..S_FDM, read as 0)."""
        state = dict(state)
        self.int = np.ascontiguousarray(state.pop("int"), np.int32)
        nb = self.int.shape[0]
        self.rec = np.zeros((nb, L.NREC))
        if "record" in state:
            self.rec[:, L.REF:] = state.pop("record")
            self.st = np.ascontiguousarray(state.pop("st"), np.float64)
        else:
            self.rec[:, L.REF:L.REF + L.NREF] = state.pop("ref")
            self.rec[:, L.PAR:L.PAR + L.NPAR] = state.pop("par")
            old = np.asarray(state.pop("state"), np.float64)
            self.st = np.zeros((L.NSTATE, nb))
            self.st[:old.shape[1]] = old.T
        self.__dict__.update(state)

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
