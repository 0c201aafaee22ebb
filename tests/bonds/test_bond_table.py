"""The bond table's integers (issue 28: int32, 32 B a bond): ids and flags fit, and what is
computed from them in NumPy is computed in 64 bits."""

from __future__ import annotations

import numpy as np
import pytest

import bondem
from bondem.bonds import BondModel, LinearElastic, TensionOnly
from bondem.validation import BondemInputError


def test_a_pair_bonded_twice_is_refused_beyond_46341_particles():
    """The duplicate check keys a pair (i, j) as min * n + max: with n = 50 000 particles the
    key of the last pair is ~2.5e9, beyond int32 (2.1e9), so keys from the int32 table must be
    formed in 64 bits or the same pair is taken for a new one."""
    n = 50_000
    sim = bondem.Simulation(bondem.contact.Linear(kn=1e5))
    x = np.column_stack([np.arange(n) * 3e-3, np.zeros(n)])
    sim.add_particles(x, np.full(n, 1e-3), density=2500.0)
    model = BondModel(LinearElastic(1e5, 5e4, 1e-3), TensionOnly(fn_c=1.0))
    sim.bond([[n - 2, n - 1]], model)
    assert sim.bonds.int.dtype == np.int32 and sim.bonds.int.nbytes == 32 * len(sim.bonds)
    with pytest.raises(BondemInputError, match="already bonded"):
        sim.bond([[n - 1, n - 2]], model)
    sim.bond([[n - 3, n - 2]], model)  # a new pair is taken
    assert len(sim.bonds) == 2
