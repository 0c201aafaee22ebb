"""Bonding particles: the ``Simulation``'s ``bond``, ``bond_touching`` and ``breaks`` (a
mixin, so that the facade stays one file a concept; the bond table is ``bonds.store``, the
reference state ``bonds.table.set_reference``)."""

from __future__ import annotations

import numpy as np

from ..neighbors import pairs_within
from ..validation import BondemInputError, has_bool, positive
from . import layout as BL
from .model import BondModel
from .store import break_table
from .table import set_reference

__all__ = ["Bonding", "new_bond_pairs"]


class Bonding:
    """The bonding part of ``bondem.Simulation`` (documented there)."""

    def bond(self, pairs, model: BondModel) -> np.ndarray:
        """Bond particle pairs with ``model``; returns the new bonds' indices.

        Each bond takes the current configuration as its unstressed reference (eqs. 4-6): its
        material points I1, I2 coincide on the line of centres, where the disks touch (the
        middle of the overlap, or of the gap for an interposed binder), and δn is measured
        from the current distance (R1 + R2 for disks exactly in contact).

        Parameters
        ----------
        pairs : (k, 2) array_like of int
            Particle ids, each pair once, not already bonded, no particle with itself.
        model : BondModel
            The cohesion law (stiffnesses [N/m], [N m/rad]), failure criterion (strengths
            [N], [N m]), damage and plasticity of the bonds.

        Returns
        -------
        (k,) ndarray of int
            The new bonds' indices in ``bonds`` [-].
        """
        if not isinstance(model, BondModel):
            raise BondemInputError(f"model={model!r}: expected bondem.bonds.BondModel")
        if not model.criterion.usable_in_2d:
            raise BondemInputError(f"model.criterion={model.criterion!r}: acts in 3D only "
                                   "(a twist strength, LinearSum or Beam); the 2D bond has "
                                   "no twist: use bondem.spheres")
        if model.law.ktw_given:
            raise BondemInputError(f"model.law: ktw={model.law.ktw!r} acts in 3D only (the "
                                   "2D bond has no twist): leave it out")
        ids = new_bond_pairs(self, pairs)
        if ids.size == 0:
            return np.zeros(0, np.int64)
        self._validate_state()
        p = self.particles
        k = ids.shape[0]
        r1, r2 = p.radius[ids[:, 0]], p.radius[ids[:, 1]]
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            kn, kt, kr = model.law.stiffness(r1, r2)
        for name, k_ in (("kn", kn), ("kt", kt), ("kr", kr)):
            if not (np.isfinite(k_).all() and (k_ >= 0).all()):
                b = int(np.argmax(~(np.isfinite(k_) & (k_ >= 0))))
                raise BondemInputError(
                    f"model.law: bond {name}={float(k_[b])!r} for the radii "
                    f"{float(r1[b])!r}, {float(r2[b])!r} m of pairs[{b}] is not a finite "
                    "number >= 0 (binder young × width_ratio too large for float64?)")
        ints, par = model.table(ids, (kn, kt, kr), p.mass[ids], p.inertia[ids])
        new = self.bonds.append(ints, np.zeros((k, BL.NREF)), par)
        off = self._image_offsets(ids)
        for k_, b in enumerate(new):  # few calls, at set-up; the kernel does the geometry
            set_reference(b, self.bonds.int[b, 0], self.bonds.int[b, 1], p.x, p.theta,
                          p.radius, self.bonds.int, self.bonds.ref, off[k_, 0], off[k_, 1])
        self._list_valid = False  # the contact list must learn which pairs are bonded
        return new

    def bond_touching(self, model: BondModel, gap: float = 0.0) -> np.ndarray:
        """Bond every pair closer than r_i + r_j + ``gap`` (in 2D across the periodic cell's
        sides too). Shared by the 2D and 3D simulations (``_touching_pairs``: each its own
        cell search).

        Parameters
        ----------
        model : BondModel
            The bonds' law, criterion, damage and plasticity (see ``bond``).
        gap : float, optional
            Largest surface gap bonded [m], >= 0; 0 (the default): touching or overlapping
            pairs (pairs at exact contact count, with a tolerance of 1e-9 of the smallest
            radius).

        Returns
        -------
        (k,) ndarray of int
            The new bonds' indices in ``bonds`` [-].
        """
        gap = positive("gap", gap, allow_zero=True)
        p = self.particles
        if p.n == 0:
            return self.bond(np.zeros((0, 2), np.int64), model)  # checks the model
        self._validate_state()
        return self.bond(self._touching_pairs(gap + 1e-9 * float(p.radius.min())), model)

    def _touching_pairs(self, reach: float) -> np.ndarray:
        """The pairs (k, 2) of ids closer than r_i + r_j + ``reach`` [m], across the periodic
        cell's sides when there is one."""
        p = self.particles
        return (self._periodic_pairs(reach) if self._cellv.shape[0]
                else pairs_within(p.x, p.radius, reach))

    @property
    def breaks(self) -> dict[str, np.ndarray]:
        """Every bond failure so far, one entry per break, as named columns (a dict of
        arrays): ``step`` [-], ``time`` [s], ``bond`` (its index), particle ids ``i``,
        ``j``, the bond point ``x``, ``y`` [m], ``mode`` ("tension", "compression",
        "shear", "moment", "mixed"), the elastic loads at failure (``fn`` [N],
        tension-positive, ``ft`` [N], ``moment`` [N m]) and the criterion's terms
        ``kappa_n``, ``kappa_t``, ``kappa_m`` [-]."""
        return break_table(self._break_rows, self._step_time)

    # ------------------------------------------------------------------ parameters


def new_bond_pairs(sim, pairs) -> np.ndarray:
    """The particle ids (k, 2) of ``pairs`` to bond in ``sim`` (a 2D or 3D simulation:
    ``sim._ids``, ``sim.particles.n``, ``sim.bonds.int``), checked: a (k, 2) table of ids
    (no bools), no particle with itself, no pair twice nor already bonded; (0, 2) for none.
    Shared by the 2D and 3D ``bond``."""
    given = pairs
    try:
        pairs = np.atleast_2d(np.asarray(pairs))
    except (TypeError, ValueError):  # ragged nesting
        raise BondemInputError(f"pairs={given!r:.80}: expected (k, 2) integer particle "
                               "ids") from None
    if pairs.size == 0:
        return np.zeros((0, 2), np.int64)
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise BondemInputError(f"pairs: expected shape (k, 2), got {pairs.shape}")
    if has_bool(given):  # numpy turns them into 0/1
        raise BondemInputError(f"pairs={given!r:.80}: expected integer particle ids "
                               "(bools are refused)")
    ids = sim._ids(pairs.ravel(), "pairs").reshape(-1, 2)
    same = ids[:, 0] == ids[:, 1]
    if same.any():
        raise BondemInputError(f"pairs[{int(np.argmax(same))}]: a particle cannot be "
                               "bonded to itself")
    n = sim.particles.n
    key = ids.min(axis=1) * n + ids.max(axis=1)
    old = sim.bonds.int[:, :2].astype(np.int64)  # (int32 table: the keys need 64 bits)
    old_key = old.min(axis=1) * n + old.max(axis=1)
    dup = np.isin(key, old_key) | (np.unique(key, return_counts=True)[1].max() > 1)
    if np.any(dup):
        raise BondemInputError("pairs: a pair is given twice or is already bonded")
    return ids
