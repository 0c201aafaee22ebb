"""Locality of the bond pass (``bonds.table.bond_order``): the bonds are visited in the
particles' cell order, as far as it keeps each particle's bonds in increasing bond index,
refreshed at each list rebuild; the stable bond ids, the record and the break log stay in
bond order, and every run is bitwise the one in index order (``RunContext._BOND_LOCALITY``
off, the default), on any thread count and tasks.

The sample is the periodic lattice of ``test_parallel_pass`` (damage, plasticity, re-bonds,
dashpots, shear until 100+ bonds break) with its bonds made in a random order, so that the
visiting order is far from the index order and the dashpots' dissipation goes through the
per-bond rows (``bonds.events.A_ED``).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

import bondem
from bondem import bonds
from bondem.bonds import layout as BL
from bondem.bonds import table
from bondem.contact import Linear
from bondem.run_context import RunContext
from bondem.state import digest

THREADS = sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)})
R = 1e-3


def _shuffled_lattice(threads, n=10, m=10, seed=5):
    d = 2 * R
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    x = np.column_stack([((i + 0.5 * (j % 2)) * d + 0.25 * d).ravel(),
                         (j * d * math.sqrt(3) / 2 + 0.25 * d).ravel()])
    rng = np.random.default_rng(seed)
    sim = bondem.Simulation(Linear(kn=1e6, kt=4e5, friction=0.3, damping_ratio=0.05),
                            threads=threads)
    sim.add_particles(x, R * rng.uniform(0.97, 1.0, len(x)), density=2500.0)
    sim.set_cell([[n * d, 0.0], [0.0, m * d * math.sqrt(3) / 2]])
    model = bonds.BondModel(bonds.LinearElastic(1e6, 4e5, 0.05, damping_ratio=0.1),
                            bonds.Paraboloid(fn_c=3.0, ft_c=2.0, m_c=2e-3))
    pairs = sim._periodic_pairs(0.1 * R + 1e-9 * float(sim.particles.radius.min()))
    sim.bond(pairs[rng.permutation(len(pairs))], model)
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


def _check_order(sim):
    """bperm is a permutation that visits each particle's bonds in increasing index."""
    nb = len(sim.bonds)
    perm = sim._bperm[:nb]
    assert np.array_equal(np.sort(perm), np.arange(nb))
    ends = sim._bij[perm][:, [table.J_P1, table.J_P2]]
    for p in range(sim.particles.n):
        visited = perm[(ends == p).any(axis=1)]
        assert (np.diff(visited) > 0).all(), p
    return perm


def _run(threads):
    sim = _shuffled_lattice(threads)
    sim.run(1200)
    perm = _check_order(sim)
    sim.run(800)
    p, b, br = sim.particles, sim.bonds, sim.breaks
    assert len(br["step"]) > 100 and np.any(b.intact)  # breaks and re-bonds happened
    return perm, sim._bperm[-1], digest(
        [p.x, p.v, p.theta, p.omega, p.force, p.torque, b.int, b.ref, b.state, sim._cellv,
         np.array(list(sim.energy().values())),
         *[np.asarray(br[k]) for k in sorted(br) if np.asarray(br[k]).dtype.kind in "fiu"]])


@pytest.fixture(scope="module")
def index_order():
    """The run in index order (locality off), one task on one thread."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(RunContext, "_BOND_LOCALITY", False)
        perm, flag, ref = _run(1)
    assert flag == 2 and np.array_equal(perm, np.arange(len(perm)))
    return ref


@pytest.fixture
def locality(monkeypatch):
    monkeypatch.setattr(RunContext, "_BOND_LOCALITY", True)


@pytest.fixture(params=["per_thread", "small"])
def tasks(request, monkeypatch, locality):
    """One task per thread (the default), or tasks of one group each."""
    if request.param == "small":
        monkeypatch.setattr(table, "task_size", lambda nb, threads: table.GROUP)
    return request.param


@pytest.mark.parametrize("threads", THREADS)
def test_cell_order_is_bitwise_the_index_order(threads, tasks, index_order):
    perm, flag, value = _run(threads)
    assert flag == 0  # visited out of index order ...
    assert np.mean(perm != np.arange(len(perm))) > 0.9
    assert value == index_order  # ... with the same bits: trajectory, breaks, energies, cell


def test_cell_order_is_local(locality):
    # in random index order consecutive bonds are anywhere (a median jump of a third of the
    # 100 particles); in the visiting order they are within a row of the 10 x 10 lattice
    # of each other in the internal (cell) order: a bond waits at most for its particles'
    # lower-index bonds, which are a row away
    sim = _shuffled_lattice(1)
    sim.run(1)
    nb = len(sim.bonds)
    first = np.minimum(sim._bij[:, table.J_P1], sim._bij[:, table.J_P2])
    jump_index = np.median(np.abs(np.diff(first)))
    jump_visit = np.median(np.abs(np.diff(first[sim._bperm[:nb]])))
    assert jump_index > 20 and jump_visit <= 10 and jump_visit < jump_index / 4


def test_locality_off_is_the_index_order():
    # the default: the pass is exactly the one before locality (no per-bond dissipation
    # rows, group sums in the tasks)
    sim = _shuffled_lattice(1)
    sim.run(2)
    assert sim._bperm[-1] == 2
    assert np.array_equal(sim._bperm[:-1], np.arange(len(sim.bonds)))
