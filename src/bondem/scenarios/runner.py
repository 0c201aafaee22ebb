"""Run a scenario into an output folder, checkpointing, and resume it bitwise.

The folder receives ``scenario.json`` (the fully resolved scenario), ``history.csv`` (one
row per ``output.every`` steps), ``breaks.csv`` (every bond failure), ``summary.json``,
the figures, ``vtk/`` (ParaView: ``sample_particles.pvd``, ``sample_bonds.pvd``,
``sample_contacts.pvd``, ``sample_walls.pvd``), ``checkpoint.npz``, ``run.log``,
``columns.json`` (every CSV column's unit, sign and meaning) and, from the sample
preparation (``preparation``: progress bar, checkpoints in ``preparation.npz`` until the run
has its own, checks before bonding, a shared cache with ``packings``), ``packing.csv`` and
``packing.json``. Outputs hold simulation quantities only; wall time, dates and host go to
``run.log``, so two runs compare bitwise. Every file is written atomically, and listed in
the folder's manifest; a run holds the folder's lock (``out_folder``: ``--force``, locks).

Outputs never change the physics. The step loop runs in compiled chunks between events,
each on the steps that are multiples of its own period: the boundary control and the
tracking of the peak, the failure and the end of the test (``loading.control_every``; the
biaxial consolidation check too), the history rows (``output.every``), the VTK frames
(``output.vtk_every``) and the checkpoints (``output.checkpoint_every``). A run split into
several compiled chunks is bitwise the same as one (the engine guarantees it) and what
feeds back (control, servo, the end) happens on the same steps whatever the output
settings, so these change only what is written: the trajectory, the peak, the failure and
the end step are the same. A history row is also written at the last step. After every
chunk the state is checked (``bondem.health``); at row steps SIGINT/SIGTERM are honoured: a
final checkpoint is written and ``resume`` finishes the run as if it had never stopped.
After a ``kill -9`` ``resume`` continues from the last checkpoint
(removing the temporary file of a write the kill cut short), also when the kill came while
the final outputs were written (the final checkpoint says so); summary.json is written
last, so "finished" there means every output is complete. A blow-up (``health``) stops
the run with the history and breaks up to the last good chunk, and keeps the checkpoint.
"""

from __future__ import annotations

import json
import platform
import signal
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .. import health
from .._version import __version__
from ..io import atomic_write, checkpoint
from ..io.atomic import recording, remove_stale_temporaries
from ..validation import BondemInputError
from . import lab as L
from . import monitor, report
from . import out_folder as O
from . import preparation as P
from . import summary as run_summary
from .indentation import figures as indentation_figures
from .results import modulus_fit
from .schema import Scenario, validate

CHECKPOINT = O.CHECKPOINT
OUTPUTS = O.OUTPUTS  # what a run writes in its folder (its manifest lists what it wrote)
CONSOLIDATION_STEPS = 100_000  # biaxial: give up consolidating after this many steps


class RunInterruptedError(RuntimeError):
    """SIGINT/SIGTERM stopped the run after writing a checkpoint."""

    def __init__(self, signum: int, out: Path):
        super().__init__(f"interrupted by signal {signum}: checkpoint written; continue with "
                         f"`bondem resume {out}`")
        self.signum = signum


@contextmanager
def _signals():
    """Turn SIGINT/SIGTERM into a flag read between chunks (main thread only)."""
    caught: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in old:
        signal.signal(s, lambda signum, frame: caught.append(signum))
    try:
        yield caught
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _log(out: Path, **event) -> None:
    """Append one JSON line to run.log (machine facts live here, not in the results)."""
    from ..parallel import log_fields  # numba's threading layer, the threads available

    event = {"date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "host": platform.node(),
             "bondem": __version__, **log_fields(), **event}
    path = out / "run.log"
    old = path.read_bytes() if path.exists() else b""
    atomic_write(path, old + (json.dumps(event) + "\n").encode())


class _Run:
    """The mutable state of a scenario run (all of it goes into checkpoints)."""

    def __init__(self, sc: Scenario, out: Path):
        self.sc, self.out = sc, out
        self.columns: list[str] = []
        self.rows: list[list[float]] = []
        self.mon = monitor.new()  # peak, failure: tracked every control period
        self.pvd: list[list] = []
        self.status = "running"
        self.energy0: dict | None = None  # sim.energy() at the start: health's reference

    @property
    def peak(self) -> dict:
        return self.mon["peak"]

    # -------------------------------------------------------------- checkpoint state
    def extra(self, lab: dict) -> dict:
        return {"lab": json.dumps(lab), "columns": json.dumps(self.columns),
                "rows": np.array(self.rows, float).reshape(len(self.rows), len(self.columns)),
                "monitor": json.dumps(self.mon), "pvd": json.dumps(self.pvd),
                "status": self.status, "energy0": json.dumps(self.energy0)}

    def restore(self, extra: dict) -> dict:
        self.columns = json.loads(extra["columns"])
        self.rows = [list(r) for r in np.asarray(extra["rows"], float)]
        self.mon = json.loads(extra["monitor"]) if "monitor" in extra else \
            monitor.from_rows(json.loads(extra["peak"]))
        self.pvd = O.frames(json.loads(extra["pvd"]), f"{self.out / CHECKPOINT}: "
                            "extra['pvd']")  # names only: thinning deletes them
        # "finished": killed while writing the final outputs; the run writes them again
        self.status = "finished" if extra.get("status") == "finished" else "running"
        self.energy0 = json.loads(extra.get("energy0", "null"))
        return json.loads(extra["lab"])

    # -------------------------------------------------------------- records
    def add_row(self, row: dict) -> None:
        if not self.columns:
            self.columns = list(row)
        if list(row) != self.columns:  # a mode column appears: keep one layout
            row = {c: row.get(c, 0.0) for c in self.columns}
        self.rows.append([float(row[c]) for c in self.columns])

    def history(self) -> dict[str, np.ndarray]:
        a = np.array(self.rows, float).reshape(len(self.rows), len(self.columns))
        return {c: a[:, k] for k, c in enumerate(self.columns)}

    def write_tables(self, sim, until: int | None = None) -> None:
        """history.csv, breaks.csv (up to step ``until`` if given), columns.json."""
        from .columns import write_tables

        write_tables(self.out, self.sc.test, self.columns, self.rows, sim.breaks, until)


def _columns_row(sim, sc: Scenario, lab: dict) -> dict:
    row = L.record(sim, sc, lab)
    for mode in ("tension", "compression", "shear", "moment", "mixed"):
        row.setdefault(f"broken_{mode}", 0.0)
    return row


def run(sc: Scenario, out: str | Path, progress: bool = True, resume: bool = False,
        stop_after: int | None = None, packings: str | Path | None = None,
        functions: dict | None = None) -> dict:
    """Run scenario ``sc`` into folder ``out`` (or continue it with ``resume``); returns the
    summary. ``stop_after`` [steps] stops as an interrupted run would (for tests and batch
    systems with time limits); ``packings``: a folder of prepared packings to take the
    sample from, or to store it in (``preparation``); ``functions``: wall velocity
    functions for the checkpoint (``checkpoint.load``). The run holds the folder's lock and
    lists what it writes in its manifest (``out_folder``). Raises ``health.BlowUpError``
    (after writing what is good), ``RunInterruptedError``, or ``BondemInputError`` (another
    process runs in ``out``...)."""
    with O.run_lock(out), recording(out):
        return _run(sc, Path(out), progress, resume, stop_after, packings, functions)


def _run(sc: Scenario, out: Path, progress: bool, resume: bool, stop_after: int | None,
         packings: str | Path | None, functions: dict | None) -> dict:
    state = _Run(sc, out)
    t_wall = time.perf_counter()
    phases: dict[str, float] = {}  # wall time of each phase of this process [s]
    vtk_folder = O.vtk_folder(out)  # a real folder inside out, or refused
    loaded = resume and (out / CHECKPOINT).exists()
    if resume:
        if not loaded and not (out / P.CHECKPOINT).exists():
            raise BondemInputError(f"{out}: no {CHECKPOINT} nor {P.CHECKPOINT} (the run was "
                                   "stopped before its first checkpoint): start it again "
                                   "with `bondem run`")
        if loaded:
            sim, extra = checkpoint.load(out / CHECKPOINT, functions=functions)
            lab = state.restore(extra)  # checked before anything is touched
        remove_stale_temporaries(out)  # left by a kill -9 during an atomic write
        remove_stale_temporaries(vtk_folder)
    if loaded:
        _log(out, event="resume", step=sim.step)
    else:
        if not resume:
            atomic_write(out / "scenario.json",
                         json.dumps(sc.model_dump(), indent=1).encode())
        _log(out, event="resume" if resume else "start", phase="preparation")
        with _signals() as caught:
            prep = P.prepare(sc, L.compaction_model(sc), out, progress=progress,
                             cache=None if packings is None else Path(packings),
                             should_stop=lambda: bool(caught))
        if prep is None:
            _log(out, event="interrupted", phase="preparation",
                 wall_s=time.perf_counter() - t_wall)
            raise RunInterruptedError(caught[0], out)
        phases["preparation_s"] = prep.wall_s
        _log(out, event="prepared", source=prep.source, wall_s=prep.wall_s,
             n_particles=prep.packing.n, compaction_steps=prep.packing.steps,
             packing_key=prep.key)
        t_build = time.perf_counter()
        sim, lab = L.build(sc, prep)
        phases["bonding_s"] = time.perf_counter() - t_build
        if "contact_match" in lab:  # contact.match_hertz: the matched k_n, k_t, overlap
            _log(out, event="contact_match", **lab["contact_match"])
        if lab["phase"] == "loading":
            L.start_loading(sim, sc, lab)
        sim.compute_forces()
        state.energy0 = _energy_reference(sim)
        state.add_row(_columns_row(sim, sc, lab))
        if sc.output.vtk_every:  # the frame at t = 0 (positions: the displacements' origin)
            _vtk(sim, state, _vtk_period(sc, state, _estimated_steps(sim, sc, lab)))
        _save_checkpoint(sim, state, lab)
        P.finished(out)
    step0 = sim.step
    every, ctrl = sc.output.every, sc.loading.control_every
    ck_every = sc.output.checkpoint_every
    est = _estimated_steps(sim, sc, lab)
    bar = _progress(progress, est, sim.step - _loading_start(state))
    shown = sim.step
    t_loop, first = time.perf_counter(), None
    try:
        with _signals() as caught:
            while state.status != "finished":
                if sim.step % ctrl == 0:  # the boundaries, once per control period
                    L.control(sim, sc, lab, ctrl)
                loading = lab["phase"] != "consolidation"  # (indentation: and unloading)
                vtk_every = _vtk_period(sc, state, est)
                periods = [ctrl, every] + ([vtk_every] if vtk_every and loading else []) \
                    + ([ck_every] if ck_every else [])
                target = min((sim.step // k + 1) * k for k in periods)  # the next event
                good = sim.step
                try:
                    sim.run(target - sim.step)
                    if first is None:  # this chunk compiled the kernels or loaded them
                        first = (sim.step, time.perf_counter())
                    health.check(sim, reference=state.energy0)
                except (FloatingPointError, BondemInputError) as e:
                    # the engine's own, or a state the run made invalid (a disk pushed
                    # behind a wall...): a blow-up, with the particles named
                    err = health.diagnose(sim, e)
                    _blown_up(sim, state, lab, err, good)
                    raise err from (None if err is e else e)
                step = sim.step
                done = started = False
                if step % ctrl == 0:
                    if lab["phase"] == "consolidation":
                        if L.consolidated(sim, sc, lab):
                            L.start_loading(sim, sc, lab)
                            state.rows.clear()
                            state.add_row(_columns_row(sim, sc, lab))
                            started = True
                        elif step >= CONSOLIDATION_STEPS:
                            raise BondemInputError(
                                "biaxial: the confining stress was not reached after "
                                f"{CONSOLIDATION_STEPS} steps; lower "
                                "loading.confining_stress or raise loading.servo_gain")
                    else:
                        m = L.axial(sim, sc, lab)
                        m.update(L.quasi_static(sim, sc, lab, m["axial_stress"]))
                        done = monitor.update(state.mon, m, sc, step)
                if lab["phase"] != "consolidation" and not started:
                    if step % every == 0 or done:  # a row at the last step too
                        row = _columns_row(sim, sc, lab)
                        state.add_row(row)
                        if bar is not None:
                            bar.update(step - shown)
                            shown = step
                            bar.set_postfix(strain=f"{row['axial_strain']:.2e}",
                                            stress=f"{row['axial_stress']:.3g}",
                                            broken=int(row["broken"]), refresh=False)
                    if vtk_every and step % vtk_every == 0:
                        _vtk(sim, state, vtk_every, thin=sc.output.vtk_every == "auto")
                if done:
                    break
                stop = step % every == 0 and bool(
                    caught or (stop_after is not None and step - step0 >= stop_after))
                if stop or (ck_every and step % ck_every == 0):
                    state.write_tables(sim)
                    _save_checkpoint(sim, state, lab)
                if stop:
                    state.status = "interrupted"
                    run_summary.write(sim, state, lab)
                    _log(out, event="interrupted", step=sim.step,
                         wall_s=time.perf_counter() - t_wall)
                    raise RunInterruptedError(caught[0] if caught else 0, out)
    finally:
        if bar is not None:
            bar.close()
    state.status = "finished"
    t_end = time.perf_counter()
    if sc.output.vtk_every and (not state.pvd or state.pvd[-1][0] != sim.step):
        _vtk(sim, state, _vtk_period(sc, state, est))
    state.write_tables(sim)
    _save_checkpoint(sim, state, lab)  # marked finished: a resume writes what follows again
    if sc.output.plots:
        _figures(sim, state, lab)
    summary = run_summary.write(sim, state, lab)  # last: finished means every file is there
    wall = time.perf_counter() - t_wall
    first = first or (sim.step, t_end)
    phases.update(loading_s=t_end - t_loop, first_chunk_s=first[1] - t_loop,
                  outputs_s=time.perf_counter() - t_end)
    # the steps after the first chunk over their own wall time: no compaction, no compilation
    _log(out, event="finished", step=sim.step, wall_s=wall, **phases,
         loading_steps=sim.step - step0,
         particle_steps_per_s=sim.particles.n * (sim.step - first[0])
         / max(t_end - first[1], 1e-9))
    return summary


def resume(out: str | Path, progress: bool = True, stop_after: int | None = None,
           functions: dict | None = None) -> dict:
    """Continue the run in folder ``out`` from its checkpoint (under the folder's lock).
    ``functions``: ``{"module:qualname": function}`` for the wall velocity functions the
    checkpoint names (``checkpoint.load``: loading imports nothing)."""
    out = Path(out)
    path = out / "scenario.json"
    if not path.exists():
        raise BondemInputError(f"{out}: not a bondem run folder (no scenario.json)")
    with O.run_lock(out):
        sc = validate(json.loads(path.read_text()), str(path))
        done = _read_json(out / "summary.json")
        if isinstance(done, dict) and done.get("status") == "finished":
            raise BondemInputError(f"{out}: this run has finished; nothing to resume")
        return run(sc, out, progress=progress, resume=True, stop_after=stop_after,
                   functions=functions)


def _read_json(path: Path):
    """The JSON document at ``path``, or None (absent, unreadable, not JSON)."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _loading_start(state: _Run) -> int:
    return int(state.rows[0][0]) if state.rows else 0


def _estimated_steps(sim, sc: Scenario, lab: dict) -> int:
    strain = sc.loading.max_strain if sc.test != "indentation" else \
        2.0 * lab["max_depth"] / lab["height0"] + 0.5 * sc.loading.ramp_strain  # down, up
    t = (strain + 0.5 * sc.loading.ramp_strain) / sc.loading.strain_rate
    return int(t / sim.dt) + 1


def _progress(enabled: bool, total: int, initial: int):
    if not enabled:
        return None
    from tqdm import tqdm

    # the total is max_strain's: the test ends earlier when the sample fails, so the bar
    # says "up to" before the time left
    return tqdm(total=total, initial=initial, unit="step", unit_scale=True, file=sys.stderr,
                dynamic_ncols=True, desc="loading",
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} "
                           "[{elapsed}, up to {remaining} left, {rate_fmt}{postfix}]")


def _save_checkpoint(sim, state: _Run, lab: dict) -> None:
    checkpoint.save(state.out / CHECKPOINT, sim, extra=state.extra(lab))


VTK_FRAMES = 20  # output.vtk_every = "auto": between this many and twice as many frames


def _vtk_period(sc: Scenario, state: _Run, est: int) -> int:
    """The VTK frame period [steps] now: ``output.vtk_every`` if a number; "auto": the one
    the last frame recorded (thinning doubles it), first est / (16 VTK_FRAMES), ``est`` the
    estimated length of the test, so that a test that ends after est / 16 steps still has
    VTK_FRAMES frames."""
    if sc.output.vtk_every != "auto":
        return sc.output.vtk_every
    if state.pvd and len(state.pvd[-1]) > 3:
        return int(state.pvd[-1][3])
    return max(1, est // (16 * VTK_FRAMES))


def _vtk(sim, state: _Run, period: int, thin: bool = False) -> None:
    """Write a frame (named by a frame counter) and the .pvd files. ``state.pvd`` lists the
    frames: [step, time, file names, period]; the first one, at t = 0, also writes
    ``vtk/initial_positions.npy`` (positions by id: the origin of ``displacement``).
    ``thin``: once more than 2 VTK_FRAMES frames follow the first, the frames on odd
    multiples of the period are deleted and the period doubles: any test ends with
    VTK_FRAMES to 2 VTK_FRAMES + 2 frames, on the same steps whatever the interruptions."""
    import io

    from ..io import vtk

    folder = O.vtk_folder(state.out)
    folder.mkdir(exist_ok=True)
    ref_path = folder / "initial_positions.npy"
    if not state.pvd:
        x0 = np.empty_like(sim.particles.x)
        x0[sim.particles.id] = sim.particles.x
        buf = io.BytesIO()
        np.save(buf, x0)
        atomic_write(ref_path, buf.getvalue())
    reference = np.load(ref_path) if ref_path.exists() else None
    index = int(vtk._FRAME.match(state.pvd[-1][2][0])["index"]) + 1 if state.pvd else 0
    files = vtk.write_frame(sim, folder, index, reference=reference)
    state.pvd.append([sim.step, sim.time, [str(Path(f).name) for f in files], period])
    if thin and len(state.pvd) > 2 * VTK_FRAMES + 1:
        keep = [state.pvd[0]] + [e for e in state.pvd[1:] if e[0] % (2 * period) == 0]
        for e in state.pvd:
            if all(e is not k for k in keep):
                for name in e[2]:
                    (folder / name).unlink(missing_ok=True)
        state.pvd[:] = keep
        state.pvd[-1] = [*state.pvd[-1][:3], 2 * period]
    series = vtk.PvdSeries(folder, "sample")  # sample_particles.pvd, _bonds, _contacts...
    for _, t, names, *_ in state.pvd:
        series.add(t, [folder / n for n in names], write=False)
    series.write()


def _energy_reference(sim) -> dict:
    e = sim.energy()
    return {k: e[k] for k in ("balance", "work", "kinetic", "elastic", "dissipated")}


def _blown_up(sim, state: _Run, lab: dict, err: Exception, good: int) -> None:
    """Keep what is good: the history and breaks up to the last good step ``good`` and the
    last checkpoint (not overwritten)."""
    state.status = "blown_up"
    try:
        state.write_tables(sim, until=good)
    except Exception:  # noqa: BLE001 - the blow-up message matters more than the tables
        pass
    run_summary.write(sim, state, lab, message=str(err))
    _log(state.out, event="blown_up", step=sim.step, message=str(err))


def _figures(sim, state: _Run, lab: dict) -> None:
    h = state.history()
    out, test = state.out, state.sc.test
    if test == "indentation":
        return indentation_figures.figures(out, sim, h, lab)
    report.stress_strain(out / "stress_strain.png", test, h, failure=state.mon.get("failure"),
                         fit=modulus_fit(test, state.mon), lab=lab, thickness=sim.thickness)
    report.broken_bonds(out / "broken_bonds.png", h, test, lab=lab, thickness=sim.thickness)
    report.sample_picture(out / "sample.png", sim,
                          f"{test}: {lab['n_particles']} disks, {lab['n_bonds']} bonds, "
                          f"{int(h['broken'][-1])} broken")
