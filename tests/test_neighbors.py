"""Neighbour list: brute-force agreement, skin independence, overflow handling, history."""

from __future__ import annotations

import numpy as np
import pytest

import bondem
from bondem import run_context
from bondem.neighbors import TILE_MAX, brute_force_pairs, cell_grid, tile_width
from conftest import random_packing


def make(x, r, skin, **kw):
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e5, friction=0.5,
                                                          damping_ratio=0.1), skin=skin, **kw)
    sim.add_particles(x=x, radius=r, density=2500.0)
    return sim


@pytest.mark.parametrize("layout", ["dense", "sparse", "clustered", "line"])
def test_list_matches_brute_force(rng, layout):
    if layout == "dense":
        x, r = random_packing(rng, n=250, box=0.04)
    elif layout == "sparse":  # far fewer particles than cells: the grid is coarsened
        x, r = random_packing(rng, n=40, box=1.0)
    elif layout == "clustered":
        a, ra = random_packing(rng, n=80, box=0.03)
        b, rb = random_packing(rng, n=80, box=0.03)
        x, r = np.vstack([a, b + 0.5]), np.concatenate([ra, rb])
    else:
        x = np.column_stack([np.arange(50) * 2.1e-3, np.zeros(50)])
        r = np.full(50, 1e-3)
    skin = 3e-4
    sim = make(x, r, skin)
    sim.compute_forces()
    got = {tuple(p) for p in sim.listed_pairs().tolist()}
    want = set(brute_force_pairs(x, r, skin))
    assert got == want
    assert len(got) == len(sim.listed_pairs())  # each pair once


@pytest.mark.parametrize("length, want_width", [(0.45, 3), (1.4, TILE_MAX)])
def test_tiled_list_matches_brute_force(rng, length, want_width):
    # a long thin box: a grid wide enough for tiles of several cell columns, the last one
    # narrower (its own width), so every branch of the tile stencil is crossed
    n = int(length * 4000)
    x = np.column_stack([rng.uniform(0.0, length, n), rng.uniform(0.0, 0.012, n)])
    r = rng.uniform(0.8e-3, 1.0e-3, n)
    skin = 3e-4
    _, _, _, nx, ny = cell_grid(x, r, skin)
    assert tile_width(nx) == want_width and nx % want_width != 0 and ny > 3
    sim = make(x, r, skin)
    sim.compute_forces()
    got = {tuple(p) for p in sim.listed_pairs().tolist()}
    assert got == set(brute_force_pairs(x, r, skin))
    assert len(got) == len(sim.listed_pairs())


def test_list_after_motion_matches_brute_force(rng):
    x, r = random_packing(rng, n=200, box=0.04)
    sim = make(x, r, 2e-4, gravity=(0.0, -9.81))
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
    sim.run(3000)
    assert sim.n_rebuilds > 3
    # every pair in contact now must be in the list (the skin criterion guarantees it)
    p = sim.particles
    touching = set(brute_force_pairs(p.x, p.radius, 0.0))
    listed = {tuple(q) for q in sim.listed_pairs().tolist()}
    assert touching and touching <= listed


def test_results_independent_of_skin(rng):
    x, r = random_packing(rng, n=200, box=0.04)
    finals = []
    for skin in (2e-5, 2e-4, 1e-3):
        sim = make(x, r, skin, gravity=(0.0, -9.81), dt=2e-5)
        sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
        sim.run(2000)
        finals.append(sim.particles.x.copy())
    # different skins only change the summation order of contact forces (round-off ~1e-16
    # relative), amplified by the collisions over 2000 steps; physics differences would be
    # of the order of the overlaps (~1e-6 m)
    for f in finals[1:]:
        assert np.abs(f - finals[0]).max() < 1e-10


def test_overflow_grows_list_and_changes_nothing(rng, monkeypatch):
    x, r = random_packing(rng, n=200, box=0.04)

    def run():
        sim = make(x, r, 2e-4, gravity=(0.0, -9.81), dt=2e-5)
        sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
        cap0 = None
        for _ in range(5):
            sim.run(600)
            cap0 = cap0 or sim._partner.shape[0]
        return sim, cap0

    ref, _ = run()
    monkeypatch.setattr(run_context, "PAIRS_PER_PARTICLE", 0.05)  # 64 slots at first
    small, cap0 = run()
    assert cap0 < small.n_pairs_listed <= small._partner.shape[0]  # it overflowed and grew
    assert np.array_equal(small.particles.x, ref.particles.x)  # bitwise: nothing dropped


def test_tangential_history_survives_rebuilds():
    # a disk held by static friction on an incline: the tangential spring must keep its
    # force through rebuilds that happen while it sits there (tiny skin + a shaking wall)
    model = bondem.contact.Linear(kn=1e6, friction=0.5, damping_ratio=0.7)
    a = np.radians(15.0)  # tan 15° = 0.27 < 0.5 and prescribed no rotation: stuck
    normal = np.array([-np.sin(a), np.cos(a)])
    sim = bondem.Simulation(contact=model, gravity=(0.0, -9.81), skin=1e-9, safety=0.05)
    m = 2500.0 * np.pi * 1e-6
    static_overlap = m * 9.81 * np.cos(a) / 1e6
    sim.add_particles(x=[normal * (1e-3 - static_overlap)], radius=1e-3, density=2500.0)
    sim.add_particles(x=[[0.05, 0.05], [0.05 + 2.0005e-3, 0.05]], radius=1e-3,
                      density=2500.0, v=[[0.01, 0], [-0.01, 0]])  # a colliding pair
    sim.prescribe([0], omega=0.0)
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=normal))
    sim.run(20000)
    assert sim.n_rebuilds > 100
    slide = sim.particles.x[0] @ np.array([np.cos(a), np.sin(a)])
    # the spring's static elongation f_t / k_t = m g sin a / (k_n / 2) ~ 4e-8 m; the disk
    # would slide ~5 cm if the spring were reset at rebuilds
    assert abs(slide) < 2 * m * 9.81 * np.sin(a) / 5e5
    # slip dissipation below what sliding 0.1 µm would cost (the settling transient only)
    assert sim.energy()["dissipated_friction"] < m * 9.81 * np.sin(a) * 1e-7


@pytest.mark.parametrize("mover", ["wall", "disks"])
@pytest.mark.parametrize("skin", [None, 3e-3])
def test_wall_meets_every_far_disk_at_its_exact_step(skin, mover):
    # Walls skip the chunks of particles that cannot reach them before the next rebuild
    # (engine.chunk_bounds). A wall moving up towards resting disks, or disks flying down
    # onto a wall, must still touch each disk at the first step where its overlap
    # r - (y - y_wall) becomes positive, whatever its distance at the last rebuild (with a
    # 3 mm skin the list is not rebuilt before the first disks land). The disks are
    # staggered in height, 0.5 mm apart sideways and the wall is frictionless, so nothing
    # but the wall ever touches a disk.
    n, r, dt, u = 300, 1e-3, 1e-5, 1.0
    x = np.column_stack([np.arange(n) * 2.5e-3, 1.5e-3 + 0.8e-5 * ((np.arange(n) * 37) % n)])
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e5, damping_ratio=0.1), dt=dt,
                            skin=skin)
    v0 = np.zeros((n, 2))
    if mover == "disks":
        v0[:, 1] = -u
    sim.add_particles(x=x, radius=np.full(n, r), density=2500.0, v=v0)
    wall_u = u if mover == "wall" else 0.0
    sim.add_wall(bondem.walls.Line(point=(0.0, 0.0), normal=(0.0, 1.0), velocity=(0.0, wall_u)))
    first = np.full(n, -1)

    def seen(s):
        hit = (s.particles.v[:, 1] != v0[:, 1]) & (first < 0)
        first[hit] = s.step

    steps = 320
    sim.run(steps, callback=seen, every=1)
    # positions at step k as the engine accumulates them (k additions of dt times velocity)
    wall_y = np.cumsum(np.full(steps, dt * wall_u))
    expected = []
    for yk in x[:, 1]:
        y = np.cumsum(np.concatenate([[yk], np.full(steps, dt * v0[0, 1])]))[1:]
        expected.append(1 + np.flatnonzero(r - (y - wall_y) > 0.0)[0])
    assert (first > 0).all()
    assert np.array_equal(first, expected)
