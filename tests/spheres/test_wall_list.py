"""The walls' Verlet list (``spheres.wall_list``): every sphere touching a wall is listed
with it while a driven body sweeps across a layer of spheres (the list refreshed alone,
without a pair rebuild, as the body travels), an overflow of the list mid-run, and a
checkpoint written before the list (a dense sphere × wall history) loaded and continued
bitwise."""

from __future__ import annotations

import json

import numpy as np
from sphere_cases import R, lattice, model, state

from bondem.spheres import DrivenSphere, PlaneWall, Simulation
from bondem.spheres.forces import wall_overlaps
from bondem.spheres.wall_list import wall_row

SPEED = 1.0  # the sweeping body [m/s]: a skin (0.23 mm) in ~50 steps of 4.8 µs


def sweep(threads=1) -> Simulation:
    """A 6 × 6 layer of spheres (no gravity) on a floor 0.1 R below the lowest, and a
    driven sphere of radius 2 R sweeping along x at SPEED, 0.15 R into the layer's tops:
    it touches the spheres of its row in turn and pushes them into the floor."""
    x, r = lattice(6, 6, 1, seed=3)
    sim = Simulation(model(), threads=threads)
    sim.add_particles(x, r, density=2500.0)
    sim.add_wall(PlaneWall((0, 0, (x[:, 2] - r).min() - 0.1 * R), (0, 0, 1)))
    y = x[:, 1].min() + 2 * 2.3 * R  # the third row
    z = x[:, 2].mean() + R + 2 * R - 0.15 * R
    sim.add_wall(DrivenSphere((-3 * R, y, z), 2 * R, velocity=(SPEED, 0.0, 0.0)))
    return sim


def test_every_touching_sphere_is_listed_as_the_body_moves():
    """After every 5 steps every (sphere, wall) that overlaps has its entry. The list was
    refreshed alone many times (the body's travel reset with no pair rebuild: a skin of
    travel is ~45 steps, so ~50 refreshes in the 2500 steps, less those at a pair
    rebuild), some of them changing the entries, and the body did push spheres (its
    force): the check is not vacuous."""
    sim = sweep()
    sim.run(5)  # (the walls' arrays are sized at a run's entry)
    refreshed = changed = touched = 0
    before = None
    for _ in range(500):  # 2500 steps: the body crosses the layer
        rebuilds, travel = sim.n_rebuilds, sim._wtravel[2]
        sim.run(5)
        ov = wall_overlaps(sim.particles.x, sim.particles.radius, sim._wall_p, sim._wall_geo)
        for i, w in zip(*np.nonzero(ov > 0.0), strict=True):
            assert wall_row(sim._wstart, sim._wlist, sim._pos_of_id[i], w) >= 0, (i, w)
        entries = np.concatenate([sim._wstart, sim._wlist[: sim._wstart[-1]]])
        alone = sim.n_rebuilds == rebuilds
        refreshed += alone and sim._wtravel[2] < travel
        changed += alone and before is not None and not np.array_equal(entries, before)
        before = entries
        touched += bool(np.any(sim.walls[1].force != 0.0))
    assert refreshed >= 20 and changed >= 3 and touched >= 50


def test_an_overflow_of_the_wall_list_mid_run_keeps_the_trajectory():
    """The list cut to the entries it holds: the next refresh that lists more overflows,
    the step is retried with the walls' list alone (MID_STEP_WALLS: no pair rebuild, which
    would reorder the spheres), and the run is bitwise the uncut one, with the same pair
    rebuilds."""
    ref = sweep()
    ref.run(1200)
    sim = sweep()
    sim.run(400)
    m = int(sim._wstart[-1])
    sim._wlist = sim._wlist[:m].copy()
    sim._wall_hist = sim._wall_hist[:m].copy()
    sim.run(800)
    assert sim._wlist.shape[0] > m  # it overflowed and grew
    assert np.array_equal(state(sim), state(ref)) and sim.n_rebuilds == ref.n_rebuilds
    assert np.array_equal(sim.walls[1].force, ref.walls[1].force)


def test_a_checkpoint_with_the_dense_wall_history_continues_bitwise(tmp_path):
    """A checkpoint as bondem wrote it before the walls' list (the history of every sphere
    with every wall, row a nw + w; no ``_wstart``, ``_wlist``, ``_wtravel``) loads as a
    list of every wall for every sphere, valid whatever the positions, and continues
    bitwise."""
    ref = sweep()
    ref.run(1300)
    sim = sweep()
    sim.run(1000)  # the body among the spheres (from ~750 steps)
    path = tmp_path / "new.npz"
    sim.save_checkpoint(path)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    doc = json.loads(arrays["manifest"].tobytes())
    st = doc["simulation"]["state"]
    n, nw = sim.particles.n, len(sim.walls)
    dense = np.zeros((n * nw, sim._nhist))
    for a in range(n):
        for k in range(sim._wstart[a], sim._wstart[a + 1]):
            dense[a * nw + sim._wlist[k]] = sim._wall_hist[k]
    assert np.abs(dense).max() > 0.0  # history to carry
    arrays[st["_wall_hist"]["key"]] = dense
    st["_wall_hist"]["shape"] = list(dense.shape)
    for name in ("_wstart", "_wlist", "_wtravel"):
        del arrays[st.pop(name)["key"]]
    arrays["manifest"] = np.frombuffer(json.dumps(doc).encode(), np.uint8)
    old = tmp_path / "old.npz"
    with open(old, "wb") as f:
        np.savez(f, **arrays)
    back = Simulation.load_checkpoint(old)
    assert back._wlist.shape[0] == n * nw
    back.run(300)
    assert np.array_equal(state(back), state(ref))
