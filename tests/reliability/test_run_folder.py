"""A run folder: ``--force`` clears exactly what bondem wrote, one process at a time, and
names read back from a checkpoint stay inside the folder (issue 26, points 2, 5, 7).

* ``--force``: the run lists what it writes in ``.bondem-manifest.json``; a user's dot
  files (``.config.settings.json``, ``.notes.20240101.md``: they looked like temporaries of
  atomic writes) and ``vtk/my_model.vtu`` (even one named like a frame) survive, named in
  the warning, while every file of the earlier run goes; a folder of an older bondem (no
  manifest) loses only bondem's names; a crafted manifest naming ``../`` is refused.
* The lock: while another process holds ``.bondem-run.lock`` (a plain ``fcntl.flock`` in a
  subprocess: what a running ``bondem run`` holds), ``bondem run --force`` and ``bondem
  resume`` are refused with rc 2 naming the folder, and nothing in it is cleared; once that
  process is killed (``kill -9``) the kernel has dropped the lock and the run goes ahead.
* A crafted checkpoint whose frame list (``extra["pvd"]``) names ``../../victim/...`` and
  absolute paths, which the thinning of ``output.vtk_every = "auto"`` would unlink, is
  refused on resume (rc 2) before anything is touched; a ``vtk/`` that is a symbolic link
  out of the folder is refused by ``resume`` and by ``--force``; a ``.pvd`` listing a file
  outside its folder is refused when read back.
* ``bondem resume --import MODULE``: a wall velocity function ``module:qualname`` resolves
  only when its module was imported (loading imports nothing).

One small run (115 disks, stopped after 500 steps) is made once and copied for each test.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from bondem.cli import main as cli
from bondem.io import checkpoint
from bondem.io.atomic import MANIFEST, read_manifest, stale_temporaries
from bondem.io.vtk import PvdSeries
from bondem.scenarios import out_folder, runner, schema

ROOT = Path(__file__).resolve().parents[2]
UNIAXIAL = ROOT / "examples" / "scenarios" / "uniaxial.toml"
SETS = ["sample.width=0.012", "sample.height=0.024", "output.every=250",
        "output.vtk_every='auto'", "output.checkpoint_every=250",
        "loading.max_strain=0.0015", "output.plots=false", "threads=1"]
ARGS = [a for s in SETS for a in ("--set", s)] + ["--no-progress"]
USER = {".config.settings.json": "{}", ".notes.20240101.md": "mine",
        "vtk/my_model.vtu": "<mine/>", "vtk/particles_999999.vtu": "<mine too/>",
        "notes/today.txt": "mine"}


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("packings")


@pytest.fixture(scope="module")
def made(tmp_path_factory, cache) -> Path:
    """A run stopped after 500 steps: a checkpoint, tables, VTK frames, a manifest."""
    out = tmp_path_factory.mktemp("made") / "run"
    with pytest.raises(runner.RunInterruptedError):
        runner.run(schema.load(UNIAXIAL, SETS), out, progress=False, stop_after=500,
                   packings=cache)
    return out


@pytest.fixture
def run_dir(made, tmp_path) -> Path:
    out = tmp_path / "run"
    shutil.copytree(made, out)
    return out


def tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (relative name -> bytes), links not followed."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*")
            if p.is_file() and not p.is_symlink()}


def add_user_files(out: Path) -> None:
    for name, text in USER.items():
        (out / name).parent.mkdir(exist_ok=True)
        (out / name).write_text(text)


# ------------------------------------------------------------------ --force
def test_the_manifest_lists_every_file_the_run_wrote(made):
    names = read_manifest(made)
    on_disk = set(tree(made)) - {MANIFEST, out_folder.LOCK}
    assert names == sorted(names) and on_disk <= set(names)
    assert {"scenario.json", "checkpoint.npz", "summary.json", "run.log", "history.csv",
            "packing.json", "vtk/sample_particles.pvd", "vtk/particles_000000.vtu",
            "vtk/initial_positions.npy"} <= set(names)


def test_force_clears_what_bondem_wrote_and_keeps_the_users_files(run_dir, cache, capsys):
    out = run_dir
    add_user_files(out)
    earlier = set(tree(out)) - set(USER) - {MANIFEST, out_folder.LOCK}
    assert len(earlier) > 10  # scenario, tables, checkpoints, frames...
    # the command line clears the earlier run (its manifest) and keeps the user's files
    assert cli(["run", str(UNIAXIAL), "--out", str(out), "--force", "--stop-after", "250",
                "--packings", str(cache), *ARGS]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "did not write" in err and "older bondem" not in err
    assert all(name in err for name in USER), err
    assert all((out / n).read_text() == t for n, t in USER.items())
    assert (out / "checkpoint.npz").exists() and (out / "vtk/particles_000000.vtu").exists()
    # what --force does before the run, alone: nothing but the user's files is left
    assert sorted(out_folder.prepare_out(out, force=True)) == sorted(USER)
    assert set(tree(out)) == set(USER) | {MANIFEST, out_folder.LOCK}
    assert read_manifest(out) == []
    err = capsys.readouterr().err
    assert all(name in err for name in USER)
    assert all((out / n).read_text() == t for n, t in USER.items())


def test_force_on_a_folder_without_manifest_removes_only_bondems_names(tmp_path, capsys):
    out = tmp_path / "old"
    (out / "vtk").mkdir(parents=True)
    ours = ["history.csv", "summary.json", "vtk/particles_000003.vtu",
            "vtk/sample_bonds.pvd", "vtk/initial_positions.npy",
            ".history.csv.~bondem-abcd1234.tmp", "vtk/.particles_000004.vtu.~bondem-x1y2z3w4.vtu"]
    for name in ours + [n for n in USER if n != "vtk/particles_999999.vtu"]:
        (out / name).parent.mkdir(exist_ok=True)
        (out / name).write_text("x")
    kept = out_folder.prepare_out(out, force=True)
    assert sorted(kept) == sorted(n for n in USER if n != "vtk/particles_999999.vtu")
    assert not any((out / n).exists() for n in ours)
    assert "no .bondem-manifest.json" in capsys.readouterr().err


def test_force_refuses_a_manifest_that_names_files_outside(run_dir, tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    names = read_manifest(run_dir)
    for bad in ("../victim.txt", str(victim), "vtk/../../victim.txt"):
        (run_dir / MANIFEST).write_text(json.dumps({"files": names + [bad]}))
        before = tree(run_dir)
        with pytest.raises(out_folder.BondemInputError, match="not a plain file name"):
            out_folder.prepare_out(run_dir, force=True)
        assert victim.read_text() == "keep" and tree(run_dir) == before


def test_temporaries_carry_bondems_marker_and_user_dot_files_do_not_match(tmp_path):
    from bondem.io import atomic_file

    for name in (".config.settings.json", ".notes.20240101.md", ".x.abcd1234.tmp"):
        (tmp_path / name).write_text("mine")
    with pytest.raises(KeyboardInterrupt), atomic_file(tmp_path / "a.csv") as f:
        f.write(b"half")
        (temp,) = stale_temporaries(tmp_path)  # the write in progress, and only it
        assert temp.name.startswith(".a.csv.~bondem-") and temp.suffix == ".tmp"
        raise KeyboardInterrupt
    assert stale_temporaries(tmp_path) == []


# ------------------------------------------------------------------ one process per folder
def hold_lock(folder: Path) -> subprocess.Popen:
    """Another process holding the run lock (as a running ``bondem run`` does)."""
    code = ("import fcntl, os, sys; fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT); "
            "fcntl.flock(fd, fcntl.LOCK_EX); print('held', flush=True); sys.stdin.read()")
    proc = subprocess.Popen([sys.executable, "-c", code, str(folder / out_folder.LOCK)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_process_on_a_run_folder_is_refused(run_dir, cache, capsys):
    out = run_dir
    before = tree(out)
    holder = hold_lock(out)
    try:
        for argv in (["run", str(UNIAXIAL), "--out", str(out), "--force", *ARGS],
                     ["resume", str(out), "--no-progress"]):
            assert cli(argv) == 2
            err = capsys.readouterr().err
            assert "another bondem process is running" in err and str(out) in err
            assert "Traceback" not in err
            assert tree(out) == before  # --force cleared nothing, resume wrote nothing
        with pytest.raises(out_folder.BondemInputError, match="another bondem process"):
            runner.run(schema.load(UNIAXIAL, SETS), out, progress=False, resume=True)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    # the kernel dropped the dead process's lock: no stale lock to clean up
    assert cli(["resume", str(out), "--stop-after", "250", "--no-progress"]) == 0
    assert checkpoint.load(out / "checkpoint.npz")[0].step == 750


# ------------------------------------------------------------------ names from files
def test_a_crafted_checkpoint_cannot_delete_outside_the_folder(run_dir, tmp_path, capsys):
    victims = tmp_path / "victim"
    victims.mkdir()
    for k in range(3):
        (victims / f"x{k}.vtu").write_text("keep")
    sim, extra = checkpoint.load(run_dir / "checkpoint.npz")
    pvd = json.loads(extra["pvd"])
    last = pvd[-1]
    for bad in (["../../victim/x0.vtu"], [str(victims / "x1.vtu")],
                ["particles_000001.vtu", "../victim/x2.vtu"], ["run.log"]):
        # many frames on odd steps: the next frame's thinning would unlink them all
        crafted = pvd[:1] + [[1 + 2 * k, 1e-9 * k, bad, last[3]] for k in range(45)] + [last]
        checkpoint.save(run_dir / "checkpoint.npz", sim, extra={**extra,
                                                                 "pvd": json.dumps(crafted)})
        stale = run_dir / ".history.csv.~bondem-abcd1234.tmp"  # a resume would remove it
        stale.write_text("x")
        before = tree(run_dir)
        assert cli(["resume", str(run_dir), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert "extra['pvd']" in err and "Traceback" not in err
        assert tree(run_dir) == before  # refused before anything was touched
        assert all((victims / f"x{k}.vtu").read_text() == "keep" for k in range(3))


def test_a_vtk_folder_linked_out_of_the_run_folder_is_refused(run_dir, tmp_path, capsys):
    elsewhere = tmp_path / "elsewhere"
    shutil.move(run_dir / "vtk", elsewhere)
    (elsewhere / ".sample_particles.pvd.~bondem-abcd1234.tmp").write_text("x")
    os.symlink(elsewhere, run_dir / "vtk")
    outside = tree(elsewhere)
    assert cli(["resume", str(run_dir), "--no-progress"]) == 2
    assert "symbolic link" in capsys.readouterr().err
    inside = tree(run_dir)
    assert cli(["run", str(UNIAXIAL), "--out", str(run_dir), "--force", *ARGS]) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert tree(elsewhere) == outside and tree(run_dir) == inside
    assert stale_temporaries(elsewhere)  # not removed through the link


def test_a_pvd_file_listing_a_file_outside_its_folder_is_refused(tmp_path):
    (tmp_path / "vtk").mkdir()
    for bad in ("../x.vtu", "/etc/passwd"):
        (tmp_path / "vtk" / "s_particles.pvd").write_text(
            f'<VTKFile><Collection><DataSet timestep="0" file="{bad}"/></Collection>'
            "</VTKFile>")
        with pytest.raises(out_folder.BondemInputError, match="DataSet 0 file"):
            PvdSeries.read(tmp_path / "vtk", "s")
    os.symlink(tmp_path, tmp_path / "vtk" / "up")
    (tmp_path / "vtk" / "s_particles.pvd").write_text(
        '<VTKFile><Collection><DataSet timestep="0" file="up/../x.vtu"/></Collection>'
        "</VTKFile>")
    with pytest.raises(out_folder.BondemInputError):
        PvdSeries.read(tmp_path / "vtk", "s")


def test_resume_imports_only_the_modules_it_is_told_to(run_dir, tmp_path, monkeypatch,
                                                       capsys):
    name = "bondem_test_walls_26"
    (tmp_path / f"{name}.py").write_text("def still(t):\n    return (0.0, 0.0)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib

    module = importlib.import_module(name)
    sim, extra = checkpoint.load(run_dir / "checkpoint.npz")
    side = len(sim.walls) - 1
    sim.walls[side].set_velocity(module.still)
    checkpoint.save(run_dir / "checkpoint.npz", sim, extra=extra)
    del sys.modules[name]
    assert cli(["resume", str(run_dir), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"{name}:still" in err and f"--import {name}" in err
    assert name not in sys.modules  # loading imported nothing
    assert cli(["resume", str(run_dir), "--import", "bondem_no_such_module_26"]) == 2
    assert "--import bondem_no_such_module_26" in capsys.readouterr().err
    assert cli(["resume", str(run_dir), "--import", name, "--stop-after", "250",
                "--no-progress"]) == 0
    assert checkpoint.load(run_dir / "checkpoint.npz")[0].step == 750  # (the platen's
    # control then set its own velocity)
    sys.modules.pop(name, None)
