"""Bitwise determinism of 3D runs: any thread count, split runs, kill and resume from a
checkpoint."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
from sphere_cases import pile, state

from bondem.spheres import Simulation

HERE = Path(__file__).resolve().parent


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 cores")
def test_thread_count_does_not_change_the_trajectory():
    """Each pair writes its own rows, each particle sums them in the list's order, energy
    partials are reduced in block order: 1 and 2 threads give the same bits (the pile has
    5 blocks of 64 owners, so both threads work). One thread runs the serial sweep
    (``spheres.serial``), two the parallel pass: the same trajectory, the same books (the
    walls' dissipation and work included) and the same wall forces."""
    runs = []
    for threads in (1, 2):
        sim = pile(threads=threads, n=(8, 8, 5))
        sim.run(1500)
        runs.append((state(sim), sim.energy(), [w.force.tobytes() for w in sim.walls]))
    assert np.array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1] and runs[0][2] == runs[1][2]
    assert runs[0][1]["dissipated_damping"] > 0.0  # the books are not trivially equal


def test_split_runs_and_checkpoint_resume_are_bitwise(tmp_path):
    one = pile()
    one.run(1200)
    split = pile()
    for k in (500, 1, 299):
        split.run(k)
    path = tmp_path / "ck.npz"
    split.save_checkpoint(path)
    back = Simulation.load_checkpoint(path)
    assert np.array_equal(state(back), state(split))
    back.run(400)
    assert np.array_equal(state(back), state(one))


def test_kill_and_resume_bitwise(tmp_path):
    """A process saves a checkpoint every 300 steps and is killed (SIGKILL) mid-run; a new
    process resumes from the last checkpoint and reaches the state of an uninterrupted
    run bitwise."""
    script = tmp_path / "victim.py"
    ck = tmp_path / "ck.npz"
    script.write_text(f"""
import os, signal, sys
sys.path.insert(0, {str(HERE)!r})
from sphere_cases import pile
sim = pile()
def save(s):
    s.save_checkpoint({str(ck)!r})
    if s.step == 900:
        os.kill(os.getpid(), signal.SIGKILL)
sim.run(1200, callback=save, every=300)
""")
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    r = subprocess.run([sys.executable, str(script)], env=env, capture_output=True,
                       timeout=600)
    assert r.returncode == -9, r.stderr.decode()[-2000:]
    back = Simulation.load_checkpoint(ck)
    assert back.step == 900
    back.run(300)
    ref = pile()
    ref.run(1200, callback=lambda s: None, every=300)
    assert np.array_equal(state(back), state(ref))


def test_verlet_list_is_the_brute_force_one():
    """At a rebuild the list holds exactly the pairs closer than r_i + r_j + skin (cells of
    2 r_max + skin: no pair is missed), each once; the sort into cell order is canonical."""
    from bondem.spheres.neighbors import brute_force_pairs3

    sim = pile(n=(7, 5, 4))
    sim.run(400)
    sim.particles.x[0, 0] += 1e-12  # a changed state: the next call rebuilds
    sim.compute_forces()
    got = {tuple(p) for p in sim.listed_pairs().tolist()}
    assert len(got) == len(sim.listed_pairs())
    assert got == brute_force_pairs3(sim.particles.x, sim.particles.radius, sim.skin)



@pytest.mark.parametrize("threads", [1, 2])
def test_list_overflow_mid_run_keeps_the_trajectory(threads):
    """The rebuild writes the new list over the old one, keeping only the old rows that
    hold history (``spheres.rebuild``). A list one pair too small at a rebuild mid-run (a
    converging cloud lists more pairs at each rebuild; frictional, rolling and twisting
    contacts carry history across it) puts those rows back, grows, retries the step, and
    gives the trajectory of a list that never overflowed, bitwise. Capacity cut to the
    pairs listed (the next rebuild that lists more must overflow): checked by the growth."""
    from sphere_cases import cloud

    ref = cloud(threads=threads, n=(6, 6, 6))
    ref.run(1100)
    sim = cloud(threads=threads, n=(6, 6, 6))
    sim.run(750)  # 515 pairs listed, 17 contacts; ~530 and ~40 at the next rebuild
    npair = sim.n_pairs_listed
    assert len(sim.contacts()["i"]) > 10  # history to carry across the overflow
    from bondem.spheres.run import LIST_ROWS

    for name in LIST_ROWS:
        setattr(sim, name, getattr(sim, name)[:npair].copy())
    sim.run(350)
    assert sim._partner.shape[0] > npair  # it overflowed and grew
    assert sim.n_pairs_listed > npair
    assert np.array_equal(state(sim), state(ref))
    assert sim.energy() == ref.energy()

LAYER_RUN = """
import os, sys
sys.path.insert(0, {here!r})
import numba
from test_spheres_determinism import layer_case
from bondem.spheres.step import run_steps_serial
out = [numba.threading_layer()]
for threads in (2, 1):
    out.append(layer_case(min(threads, numba.config.NUMBA_NUM_THREADS)))
out.append(str(bool(run_steps_serial.signatures)))  # the serial twins ran
print(*out)
sys.stdout.flush()
os._exit(0)
"""


def layer_case(threads: int) -> str:
    """The digest of a settling pile and of a bonded block (breaks, dashpots) on
    ``threads``."""
    import hashlib

    from test_bonds3d_runs import block, fingerprint

    sim = pile(threads=threads, n=(8, 8, 5))
    sim.run(800)
    bonded = block(threads)
    bonded.run(200)
    return hashlib.sha256(state(sim).tobytes() + fingerprint(bonded)).hexdigest()


def test_threading_layers_give_the_same_trajectory():
    """Under OpenMP and numba's workqueue (the layers bondem chooses from, each in a
    process of its own, 2 threads and 1) the pile's trajectory and a bonded block's are
    the single-thread ones of this process; on one thread under workqueue the step
    kernels' serial twins run (no parallel region a step), under OpenMP they do not."""
    want = layer_case(1)
    for layer in ("omp", "workqueue"):
        env = {k: v for k, v in os.environ.items() if "THREADING_LAYER" not in k}
        env["BONDEM_THREADING_LAYER"] = layer
        r = subprocess.run([sys.executable, "-c", LAYER_RUN.format(here=str(HERE))], env=env,
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
        got, two, one, twins = r.stdout.split()[-4:]
        if got != layer:
            pytest.skip(f"layer {layer} does not load here (got {got})")
        assert two == want, (layer, "2 threads")
        assert one == want, (layer, "1 thread")
        assert twins == str(layer != "omp"), (layer, twins)
