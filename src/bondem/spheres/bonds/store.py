"""The 3D bond table of a simulation: named views of the bond arrays (``layout``), the rows
of new bonds from a ``BondModel``, and the break log as named columns."""

from __future__ import annotations

import numpy as np

from ...bonds.criteria import MODE_NAMES_3D
from ...bonds.model import BondModel
from . import layout as L


class Bonds:
    """Per-bond arrays of a 3D simulation (one row per bond, SI units, world frame).

    ``i``, ``j``: particle ids; the measures ``dn`` [m] (eq. 4), ``dt`` (n, 3) [m] (eq. 5 in
    3D: the shear vector ⟂ the line of centres), ``phi`` (n, 3) [rad] (the relative rotation
    log(ΔQ1 ΔQ2ᵀ), eq. 6 in 3D), ``phi_t`` [rad] and ``phi_b`` (n, 3) [rad] (its twist and
    bending parts); the loads, work conjugates of (δn, δt, φ_b, φ_t), dashpots included:
    ``fn`` [N] (tension-positive N = k_n δn), ``ft`` (n, 3) [N] (T = k_t δt), ``mb`` (n, 3)
    [N m] (M_b = k_b φ_b), ``mt`` [N m] (M_t = k_tw φ_t); ``kappa`` and its terms
    ``kappa_n``, ``kappa_t``, ``kappa_b``, ``kappa_tw``; ``damage`` η; ``intact`` (bool);
    ``mode`` (failure mode name, "none" while intact). The measures and loads are those of
    the last step of the last run (or of ``compute_forces``).

    The tables ``int`` (nb, NINT), ``ref`` (nb, NREF), ``par`` (nb, NPAR) and ``state``
    (nb, NSTATE) have the columns of ``bondem.spheres.bonds.layout``; ``ref``, ``par`` and
    ``state`` are writable views of the arrays the bond pass reads.
    """

    def __init__(self):
        self.int = np.zeros((0, L.NINT), np.int64)
        self.rec = np.zeros((0, L.NREC))
        self.st = np.zeros((L.NSTATE, 0))

    ref = property(lambda self: self.rec[:, L.REF:L.REF + L.NREF])
    par = property(lambda self: self.rec[:, L.PAR:L.PAR + L.NPAR])
    state = property(lambda self: self.st.T)

    def __len__(self) -> int:
        return self.int.shape[0]

    def append(self, ints, par) -> np.ndarray:
        """Add bonds with the rows ``ints`` (k, NINT) and ``par`` (k, NPAR); their reference
        (set by the caller) and state 0."""
        k0, k = len(self), len(ints)
        self.int = np.concatenate([self.int, ints])
        rec = np.zeros((k0 + k, L.NREC))
        rec[:k0] = self.rec
        rec[k0:, L.PAR:] = par
        self.rec = rec
        st = np.zeros((L.NSTATE, k0 + k))
        st[:, :k0] = self.st
        self.st = st
        return np.arange(k0, k0 + k)

    def derive(self) -> None:
        """The record's derived columns: the inverse strengths (at each run entry, so that a
        strength the user edited in ``par`` acts)."""
        for q, p in ((L.Q_FN, L.P_FN), (L.Q_FC, L.P_FC), (L.Q_FT, L.P_FT), (L.Q_MB, L.P_MB),
                     (L.Q_MT, L.P_MT)):
            c = self.rec[:, L.PAR + p]
            with np.errstate(divide="ignore"):
                self.rec[:, q] = np.where(np.isinf(c), 0.0, 1.0 / c)  # (as the kernels'
                # ``criteria.inverse_strength``: 0 for an infinite strength)

    def __getstate__(self) -> dict:
        return {"int": self.int, "record": self.rec[:, L.REF:], "st": self.st}

    def __setstate__(self, state: dict) -> None:
        self.int = np.ascontiguousarray(state["int"], np.int64)
        self.rec = np.zeros((self.int.shape[0], L.NREC))
        self.rec[:, L.REF:] = state["record"]
        self.st = np.ascontiguousarray(state["st"], np.float64)
        self.derive()

    def _vec(self, c: int) -> np.ndarray:
        return self.st[c:c + 3].T

    i = property(lambda self: self.int[:, L.I_ID1])
    j = property(lambda self: self.int[:, L.I_ID2])
    intact = property(lambda self: self.int[:, L.I_INTACT] == 1)
    dn = property(lambda self: self.st[L.S_DN])
    dt = property(lambda self: self._vec(L.S_DT))
    phi = property(lambda self: self._vec(L.S_PHI))
    fn = property(lambda self: self.st[L.S_FN])
    ft = property(lambda self: self._vec(L.S_FT))
    mb = property(lambda self: self._vec(L.S_MB))
    mt = property(lambda self: self.st[L.S_MT])
    kappa = property(lambda self: self.st[L.S_KAPPA])
    kappa_n = property(lambda self: self.st[L.S_KN])
    kappa_t = property(lambda self: self.st[L.S_KT])
    kappa_b = property(lambda self: self.st[L.S_KB])
    kappa_tw = property(lambda self: self.st[L.S_KW])
    damage = property(lambda self: self.st[L.S_ETA])
    # the strengths (tension, compression, shear, bending, twist) [N], [N m], writable (a
    # Weibull scatter multiplies them: ``bondem.generation.bond_packing``)
    strength = property(lambda self: self.par[:, L.P_FN:L.P_MT + 1])

    @property
    def u(self) -> np.ndarray:
        """The bond axes u = (x2 - x1)/d [-] (n, 3) at the recorded state."""
        return self._vec(L.S_U)

    @property
    def phi_t(self) -> np.ndarray:
        """Twist φ_t = φ·u [rad]."""
        return np.einsum("ij,ij->i", self.phi, self.u)

    @property
    def phi_b(self) -> np.ndarray:
        """Bending φ_b = φ - φ_t u [rad] (n, 3)."""
        return self.phi - self.phi_t[:, None] * self.u

    @property
    def mode(self) -> np.ndarray:
        """Failure mode names [-] ("none" while intact)."""
        return np.array(MODE_NAMES_3D, dtype=object)[self.int[:, L.I_MODE]]

    def counts_by_mode(self) -> dict[str, int]:
        """Broken bonds per failure mode [-]."""
        modes = self.int[~self.intact, L.I_MODE]
        return {name: int(np.sum(modes == k)) for k, name in enumerate(MODE_NAMES_3D)
                if k and name != "moment"}  # ("moment": the 2D mode; 3D has bending, twist)

    @property
    def broken_fraction(self) -> float:
        """Fraction of the bonds broken [-]."""
        return float(np.mean(~self.intact)) if len(self) else 0.0


def model_rows(model: BondModel, ids, r1, r2, mass, inertia) -> tuple[np.ndarray, np.ndarray]:
    """The integer and parameter rows (``layout``) of 3D bonds between particles ``ids``
    (k, 2) of radii r1, r2 [m], masses and inertias (k, 2) [kg], [kg m²]: stiffnesses from
    ``model.law.stiffness3``, strengths from ``model.criterion.strengths3``, dashpots
    c = 2ζ sqrt(m* k) (I* for bending and twist)."""
    kn, kt, kb, ktw = model.law.stiffness3(r1, r2)
    fn, fc, ft, mb, mt, tanphi = model.criterion.strengths3(r1, r2)
    k = ids.shape[0]
    m_star = mass[:, 0] * mass[:, 1] / (mass[:, 0] + mass[:, 1])
    i_star = inertia[:, 0] * inertia[:, 1] / (inertia[:, 0] + inertia[:, 1])
    zeta = model.law.damping_ratio
    par = np.zeros((k, L.NPAR))
    par[:, L.P_KN], par[:, L.P_KT], par[:, L.P_KB], par[:, L.P_KTW] = kn, kt, kb, ktw
    par[:, L.P_CN] = 2 * zeta * np.sqrt(m_star * kn)
    par[:, L.P_CT] = 2 * zeta * np.sqrt(m_star * kt)
    par[:, L.P_CB] = 2 * zeta * np.sqrt(i_star * kb)
    par[:, L.P_CTW] = 2 * zeta * np.sqrt(i_star * ktw)
    par[:, L.P_FN], par[:, L.P_FC], par[:, L.P_FT] = fn, fc, ft
    par[:, L.P_MB], par[:, L.P_MT], par[:, L.P_TANPHI] = mb, mt, tanphi
    par[:, L.P_SOFT] = model.damage.softening_ratio if model.damage else 1.0
    if model.plasticity is not None:
        par[:, L.P_HARD] = model.plasticity.hardening
        par[:, L.P_PULT] = model.plasticity.ultimate
    ints = np.zeros((k, L.NINT), np.int64)
    ints[:, L.I_ID1], ints[:, L.I_ID2] = ids[:, 0], ids[:, 1]
    ints[:, L.I_SLOT] = -1
    ints[:, L.I_CRIT] = model.criterion.kind
    ints[:, L.I_INELASTIC] = model.inelastic_code
    ints[:, L.I_REBOND] = int(model.rebond)
    return ints, par


def break_table(chunks, step_time) -> dict[str, np.ndarray]:
    """``Simulation.breaks`` of 3D bonds: the log rows (a list of (k, NLOG) arrays) as named
    columns, with the time of each step from ``step_time`` (step -> time [s])."""
    rows = np.vstack(chunks) if chunks else np.zeros((0, L.NLOG))
    out = {"step": rows[:, L.L_STEP].astype(np.int64),
           "bond": rows[:, L.L_BOND].astype(np.int64),
           "i": rows[:, L.L_ID1].astype(np.int64), "j": rows[:, L.L_ID2].astype(np.int64),
           "x": rows[:, L.L_X], "y": rows[:, L.L_X + 1], "z": rows[:, L.L_X + 2],
           "mode": np.array(MODE_NAMES_3D, dtype=object)[rows[:, L.L_MODE].astype(int)],
           "fn": rows[:, L.L_FN], "ft": rows[:, L.L_FT], "mb": rows[:, L.L_MB],
           "mt": rows[:, L.L_MT], "kappa_n": rows[:, L.L_KN], "kappa_t": rows[:, L.L_KT],
           "kappa_b": rows[:, L.L_KB], "kappa_tw": rows[:, L.L_KW]}
    out["time"] = np.array([step_time.get(int(k), np.nan) for k in out["step"]])
    return out


def critical_time_step(bonds: Bonds, mass, inertia) -> float:
    """Two-body stable step [s] of the 3D bonds (as 2D's ``integrator.bond_critical_time_step``
    with the twist): normal k_n/m*, shear with the rotations of both spheres about their
    centres k_t (1/m1 + 1/m2 + l1²/I1 + l2²/I2), bending k_b (1/I1 + 1/I2), twist
    k_tw (1/I1 + 1/I2); l_i the lever lengths; the central-difference limit
    2(sqrt(1 + ζ²) - ζ)/ω with the normal dashpot's ζ. Particle arrays in id order."""
    if len(bonds) == 0:
        return np.inf
    i, j = bonds.int[:, L.I_ID1], bonds.int[:, L.I_ID2]
    par, ref = bonds.par, bonds.ref
    kn, kt, kb, ktw = (par[:, c] for c in (L.P_KN, L.P_KT, L.P_KB, L.P_KTW))
    inv_m = 1.0 / mass[i] + 1.0 / mass[j]
    inv_i = 1.0 / inertia[i] + 1.0 / inertia[j]
    w2 = np.maximum.reduce([kn * inv_m, kt * (inv_m + ref[:, L.R_L1] ** 2 / inertia[i]
                                              + ref[:, L.R_L2] ** 2 / inertia[j]),
                            kb * inv_i, ktw * inv_i])
    zeta = np.maximum(par[:, L.P_CN] / (2 * np.sqrt(kn / inv_m)), 0.0)
    return float((2.0 * (np.sqrt(1.0 + zeta**2) - zeta) / np.sqrt(w2)).min())
