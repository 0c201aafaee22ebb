"""Bonding spheres: the 3D ``Simulation``'s ``bond``, ``bond_touching``, ``bonds`` and
``breaks`` (a mixin; the table is ``store``, the reference ``geometry.set_reference``, the
pass ``kernel``)."""

from __future__ import annotations

import numpy as np

from ...bonds.facade import Bonding, new_bond_pairs
from ...bonds.model import BondModel
from ...validation import BondemInputError
from ..neighbors import pairs_within3
from . import kernel as K
from . import layout as BL
from . import table as T
from .geometry import set_reference
from .store import Bonds, break_table, model_rows

__all__ = ["Bonding3"]


class Bonding3:
    """The bonding part of ``bondem.spheres.Simulation`` (documented there)."""

    def _init_bonds(self) -> None:
        self.bonds = Bonds()
        self._break_rows: list[np.ndarray] = []
        self._step_time: dict[int, float] = {}
        self._blog = np.zeros((64, BL.NLOG))
        self._blog_info = np.zeros(1, np.int64)
        self._benergy = np.zeros(BL.NBENERGY)

    def bond(self, pairs, model: BondModel) -> np.ndarray:
        """Bond sphere pairs with ``model``; returns the new bonds' indices.

        Each bond takes the current configuration as its unstressed reference: its material
        points I1, I2 coincide on the line of centres, in the middle of the gap (or of the
        overlap) between the spheres; δn is measured from the current distance, the
        relative rotation from the current orientations (``bondem.spheres.bonds.geometry``).

        Parameters
        ----------
        pairs : (k, 2) array_like of int
            Particle ids, each pair once, not already bonded, no particle with itself.
        model : BondModel
            The cohesion law (stiffnesses k_n, k_t [N/m], bending ``kr`` and twisting
            ``ktw`` [N m/rad]), criterion (strengths [N], [N m]), damage or plasticity.

        Returns
        -------
        (k,) ndarray of int
            The new bonds' indices in ``bonds`` [-].
        """
        if not isinstance(model, BondModel):
            raise BondemInputError(f"model={model!r}: expected bondem.bonds.BondModel")
        ids = new_bond_pairs(self, pairs)
        if ids.size == 0:
            return np.zeros(0, np.int64)
        p = self.particles
        self._validate_state()
        r1, r2 = p.radius[ids[:, 0]], p.radius[ids[:, 1]]
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            ints, par = model_rows(model, ids, r1, r2, p.mass[ids], p.inertia[ids])
        bad = ~(np.isfinite(par[:, :BL.P_FN]) & (par[:, :BL.P_FN] >= 0)).all(axis=1)
        if bad.any():
            b = int(np.argmax(bad))
            raise BondemInputError(
                f"model.law: bond stiffnesses {par[b, :BL.P_CN].tolist()} for the radii "
                f"{float(r1[b])!r}, {float(r2[b])!r} m of pairs[{b}] are not finite numbers "
                ">= 0")
        new = self.bonds.append(ints, par)
        ref = self.bonds.ref
        for k_, b in enumerate(new):  # a few calls at set-up; the kernel does the geometry
            set_reference(b, ids[k_, 0], ids[k_, 1], p.x, p.q, p.radius, self.bonds.int, ref)
        self._list_valid = False  # the contact list must learn which pairs are bonded
        return new

    bond_touching = Bonding.bond_touching  # dimension-free: the 2D method itself

    def _touching_pairs(self, reach: float) -> np.ndarray:
        """The pairs (k, 2) of ids closer than r_i + r_j + ``reach`` [m] (the 3D cell list)."""
        return pairs_within3(self.particles.x, self.particles.radius, reach)

    @property
    def breaks(self) -> dict[str, np.ndarray]:
        """Every bond failure so far, one entry per break, as named columns: ``step`` [-],
        ``time`` [s], ``bond`` (its index), particle ids ``i``, ``j``, the bond point ``x``,
        ``y``, ``z`` [m], ``mode`` ("tension", "compression", "shear", "bending", "twist",
        "mixed"), the loads at failure (``fn`` [N] tension-positive, ``ft`` = |T| [N],
        ``mb`` = |M_b| [N m], ``mt`` [N m]) and the criterion's terms ``kappa_n``,
        ``kappa_t``, ``kappa_b``, ``kappa_tw`` [-]."""
        return break_table(self._break_rows, self._step_time)

    # ------------------------------------------------------------------ run side
    def _bond_scratch(self) -> None:
        """Size the pass's scratch to the bonds and particles (remade at each run entry)."""
        nb, n = len(self.bonds), self.particles.n
        ng = (nb + K.GROUP - 1) // K.GROUP
        self._bij = np.zeros((nb, T.NBIJ), np.int64)
        self._bload = np.zeros((nb, BL.NLOAD))
        self._bacc = np.zeros((K.NACC, nb))
        self._bev = np.zeros(nb, np.int8)
        self._gev = np.zeros(ng, np.int8)
        self._pstart = np.zeros(n + 1, np.int64)
        self._pent = np.zeros(2 * nb, np.int64)
        if self._blog.shape[0] < nb + 64:
            self._flush_breaks()
            self._blog = np.zeros((2 * nb + 64, BL.NLOG))

    def _refresh_bonds(self) -> None:
        """After a rebuild or at a run entry (internal order): the pass's particle rows,
        the list's flags and the bonds by particle (``table.refresh_bonds``)."""
        if "_bij" not in self.__dict__ or self._bij.shape[0] != len(self.bonds) \
                or self._pstart.shape[0] != self.particles.n + 1:
            self._bond_scratch()
        self.bonds.derive()
        T.refresh_bonds(self.bonds.int, self.bonds.rec, self.particles.radius,
                        self._pos_of_id, self._start, self._partner, self._hist,
                        self._pflag, self._bij, self._pstart, self._pent)

    def _bond_args(self) -> tuple:
        b = self.bonds
        return (b.int, b.rec, b.st, self._bij, self._bload, self._bacc, self._bev, self._gev,
                self._pstart, self._pent, self._blog, self._blog_info, self._benergy)

    def _flush_breaks(self, t_base: float = 0.0, s_base: int = 0, dt: float = 0.0) -> None:
        """Move the log's rows to ``_break_rows`` with the time of their steps."""
        n = int(self._blog_info[0])
        if n:
            for s_ in np.unique(self._blog[:n, BL.L_STEP]):
                self._step_time.setdefault(int(s_), t_base + (int(s_) - s_base) * dt)
            self._break_rows.append(self._blog[:n].copy())
            self._blog_info[0] = 0
