"""The parallel bond pass (``bonds.kernel``, ``bonds.table``): one task of bonds per thread,
the loads of a particle whose bonds are in one task added in place, those of the others
through slots the pair pass adds; either way in increasing bond index, so that every run is
bitwise the serial loop's, whatever the thread count and the tasks.

The tasks are forced small here (``task_size`` -> one group of GROUP bonds: about 40 % of
the particles then have slots) as well as one per thread, on 1 and 2 threads: the
trajectory digest of ``tests/reliability/test_trajectory_digest.py`` (recorded with the
serial pass) must come out, and so must the break log, the energies and, in a periodic
cell, the cell's state.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

import bondem
from bondem import bonds
from bondem.bonds import layout as BL
from bondem.bonds import table
from bondem.contact import Linear
from bondem.state import digest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reliability"))
from test_trajectory_digest import EXPECTED, trajectory_digest  # noqa: E402

THREADS = sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)})
TASK_SIZE = table.task_size


@pytest.fixture(params=["per_thread", "small"])
def tasks(request, monkeypatch):
    """One task per thread (the default), or tasks of one group each."""
    if request.param == "small":
        monkeypatch.setattr(table, "task_size", lambda nb, threads: table.GROUP)
    return request.param


@pytest.mark.parametrize("threads", THREADS)
def test_the_digest_run_is_the_serial_pass_s(threads, tasks):
    assert trajectory_digest(threads) == EXPECTED


def _slots(sim):
    """(number of particles with slots, total slots) of the last run's layout."""
    boff = sim._boff
    n = sim.particles.n
    return int(np.count_nonzero(np.diff(boff[: n + 1]))), int(boff[n])


def test_small_tasks_give_slots_in_bond_order(monkeypatch):
    """With tasks of one group, many particles have bonds in several tasks: each has one
    slot per bond, laid out in increasing bond index; every other particle has none."""
    monkeypatch.setattr(table, "task_size", lambda nb, threads: table.GROUP)
    sim = _lattice(threads=1)
    sim.run(1)
    nb, n = len(sim.bonds), sim.particles.n
    bij, boff = sim._bij, sim._boff
    assert boff[n + 1] == table.GROUP
    ends = np.column_stack([bij[:, table.J_P1], bij[:, table.J_P2]])
    slot = np.column_stack([bij[:, table.J_S1], bij[:, table.J_S2]])
    tasks = np.empty(nb, np.int64)  # each bond's task: ranges of the visiting order
    tasks[sim._bperm[:nb]] = np.arange(nb) // table.GROUP
    with_slots, total = _slots(sim)
    assert 0.2 * n < with_slots < n and total == np.count_nonzero(slot >= 0)
    for p in range(n):
        b, side = np.nonzero(ends == p)
        order = np.argsort(b)
        b, side = b[order], side[order]
        if len(set(tasks[b])) > 1:
            assert slot[b, side].tolist() == list(range(boff[p], boff[p + 1]))
        else:
            assert (slot[b, side] == -1).all() and boff[p] == boff[p + 1]


R = 1e-3


def _lattice(threads, n=10, m=10):
    """A periodic triangular lattice, a quarter of its bonds damaging, a quarter plastic, a
    quarter re-bonding, dashpots everywhere, sheared until bonds break and re-form."""
    d = 2 * R
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    x = np.column_stack([((i + 0.5 * (j % 2)) * d + 0.25 * d).ravel(),
                         (j * d * math.sqrt(3) / 2 + 0.25 * d).ravel()])
    rng = np.random.default_rng(2)
    sim = bondem.Simulation(Linear(kn=1e6, kt=4e5, friction=0.3, damping_ratio=0.05),
                            threads=threads)
    sim.add_particles(x, R * rng.uniform(0.97, 1.0, len(x)), density=2500.0)
    sim.set_cell([[n * d, 0.0], [0.0, m * d * math.sqrt(3) / 2]])
    model = bonds.BondModel(bonds.LinearElastic(1e6, 4e5, 0.05, damping_ratio=0.1),
                            bonds.Paraboloid(fn_c=3.0, ft_c=2.0, m_c=2e-3))
    sim.bond_touching(model, gap=0.1 * R)
    b = sim.bonds
    k = len(b) // 4
    b.int[:k, BL.I_INELASTIC] = 2  # exponential damage
    b.par[:k, BL.P_SOFT] = 1.5
    b.int[k:2 * k, BL.I_INELASTIC] = 3  # plasticity
    b.par[k:2 * k, BL.P_HARD] = 0.2
    b.par[k:2 * k, BL.P_PULT] = 2.0
    b.int[2 * k:3 * k, BL.I_REBOND] = 1
    sim.particles.v[:] = rng.normal(0, 1e-3, (sim.particles.n, 2))
    sim.particles.omega[:] = rng.normal(0, 1.0, sim.particles.n)
    sim.cell.velocity_gradient = [[-2.0, 40.0], [0.0, 1.0]]
    return sim


def _periodic_digest(threads):
    sim = _lattice(threads)
    sim.run(1500)
    sim.run(1000)
    p, b, br = sim.particles, sim.bonds, sim.breaks
    assert len(br["step"]) > 100 and np.any(b.intact)  # breaks and re-bonds happened
    return digest([p.x, p.v, p.theta, p.omega, p.force, p.torque, b.int, b.ref, b.state,
                   sim._cellv, np.array(list(sim.energy().values())),
                   *[np.asarray(br[k]) for k in sorted(br) if np.asarray(br[k]).dtype.kind
                     in "fiu"]])


@pytest.fixture(scope="module")
def periodic_reference():
    with pytest.MonkeyPatch.context() as mp:  # one task, whatever test asks first
        mp.setattr(table, "task_size", TASK_SIZE)
        return _periodic_digest(1)


@pytest.mark.parametrize("threads", THREADS)
def test_a_periodic_run_with_every_bond_kind_is_the_same_for_any_tasks(
        threads, tasks, periodic_reference):
    """Breaks (the log, in bond order), damage, plasticity, re-bonds, dashpots and the
    cell's virial (the servo's input) are bitwise those of one task on one thread."""
    assert _periodic_digest(threads) == periodic_reference
