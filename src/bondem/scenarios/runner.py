"""Run a scenario into an output folder, checkpointing, and resume it bitwise.

The folder receives ``scenario.json`` (the fully resolved scenario), ``history.csv`` (one
row per ``output.every`` steps), ``breaks.csv`` (every bond failure), ``summary.json``,
the figures, ``vtk/`` (ParaView: ``sample_particles.pvd``, ``sample_bonds.pvd``,
``sample_contacts.pvd``),
``checkpoint.npz`` and ``run.log``. Outputs hold simulation quantities only; wall time,
dates and host go to ``run.log``, so two runs compare bitwise. Every file is written
atomically.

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
import math
import platform
import signal
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .. import health, measure
from .._version import __version__
from ..io import atomic_write, checkpoint, write_json
from ..io.atomic import remove_stale_temporaries
from ..validation import BondemInputError
from . import failure as F
from . import lab as L
from . import monitor, report
from .results import CONVENTIONS, test_results
from .schema import Scenario, validate

CHECKPOINT = "checkpoint.npz"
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
        self.pvd = json.loads(extra["pvd"])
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
        """history.csv and breaks.csv (the breaks up to step ``until`` if given)."""
        report.write_csv(self.out / "history.csv", self.columns, self.rows)
        b = sim.breaks
        if until is not None:
            keep = b["step"] <= until
            b = {k: v[keep] for k, v in b.items()}
        cols = ["step", "time", "bond", "i", "j", "x", "y", "mode", "fn", "ft", "moment",
                "kappa_n", "kappa_t", "kappa_m"]
        report.write_csv(self.out / "breaks.csv", cols,
                         zip(*(b[c].tolist() for c in cols), strict=True))


def _columns_row(sim, sc: Scenario, lab: dict) -> dict:
    row = L.record(sim, sc, lab)
    for mode in ("tension", "compression", "shear", "moment", "mixed"):
        row.setdefault(f"broken_{mode}", 0.0)
    return row


def run(sc: Scenario, out: str | Path, progress: bool = True, resume: bool = False,
        stop_after: int | None = None) -> dict:
    """Run scenario ``sc`` into folder ``out`` (or continue it with ``resume``); returns the
    summary. ``stop_after`` [steps] stops as an interrupted run would (for tests and batch
    systems with time limits). Raises ``health.BlowUpError`` (after writing what is good) or
    ``RunInterruptedError``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    state = _Run(sc, out)
    t_wall = time.perf_counter()
    if resume:
        if not (out / CHECKPOINT).exists():
            raise BondemInputError(f"{out}: no {CHECKPOINT} (the run was stopped before its "
                                   "first checkpoint): start it again with `bondem run`")
        remove_stale_temporaries(out)  # left by a kill -9 during an atomic write
        remove_stale_temporaries(out / "vtk")
        sim, extra = checkpoint.load(out / CHECKPOINT)
        lab = state.restore(extra)
        _log(out, event="resume", step=sim.step)
    else:
        atomic_write(out / "scenario.json", json.dumps(sc.model_dump(), indent=1).encode())
        _log(out, event="start")
        sim, lab = L.build(sc)
        if lab["phase"] == "loading":
            L.start_loading(sim, sc, lab)
        sim.compute_forces()
        state.energy0 = _energy_reference(sim)
        state.add_row(_columns_row(sim, sc, lab))
        _save_checkpoint(sim, state, lab)
    step0 = sim.step
    every, ctrl = sc.output.every, sc.loading.control_every
    vtk_every, ck_every = sc.output.vtk_every, sc.output.checkpoint_every
    est = _estimated_steps(sim, sc, lab)
    bar = _progress(progress, est, sim.step - _loading_start(state))
    shown = sim.step
    try:
        with _signals() as caught:
            while state.status != "finished":
                if sim.step % ctrl == 0:  # the boundaries, once per control period
                    L.control(sim, sc, lab, ctrl)
                loading = lab["phase"] == "loading"
                periods = [ctrl, every] + ([vtk_every] if vtk_every and loading else []) \
                    + ([ck_every] if ck_every else [])
                target = min((sim.step // k + 1) * k for k in periods)  # the next event
                good = sim.step
                try:
                    sim.run(target - sim.step)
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
                if lab["phase"] == "loading" and not started:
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
                        _vtk(sim, state)
                if done:
                    break
                stop = step % every == 0 and bool(
                    caught or (stop_after is not None and step - step0 >= stop_after))
                if stop or (ck_every and step % ck_every == 0):
                    state.write_tables(sim)
                    _save_checkpoint(sim, state, lab)
                if stop:
                    state.status = "interrupted"
                    _summary(sim, state, lab)
                    _log(out, event="interrupted", step=sim.step,
                         wall_s=time.perf_counter() - t_wall)
                    raise RunInterruptedError(caught[0] if caught else 0, out)
    finally:
        if bar is not None:
            bar.close()
    state.status = "finished"
    if sc.output.vtk_every and (not state.pvd or state.pvd[-1][0] != sim.step):
        _vtk(sim, state)
    state.write_tables(sim)
    _save_checkpoint(sim, state, lab)  # marked finished: a resume writes what follows again
    if sc.output.plots:
        _figures(sim, state, lab)
    summary = _summary(sim, state, lab)  # last: a finished summary means every file is there
    wall = time.perf_counter() - t_wall
    _log(out, event="finished", step=sim.step, wall_s=wall,
         particle_steps_per_s=sim.particles.n * (sim.step - step0) / max(wall, 1e-9))
    return summary


# what a run writes in its folder (``--force`` clears these, and only these)
OUTPUTS = ("scenario.json", "history.csv", "breaks.csv", "summary.json", "run.log",
           CHECKPOINT, "stress_strain.png", "broken_bonds.png", "sample.png", "vtk")


def prepare_out(out: str | Path, force: bool = False) -> None:
    """Check the output folder of a new run: refuse a file in the way, a folder that cannot
    be created or written, and a non-empty folder unless ``force``, which removes an earlier
    run's outputs (``OUTPUTS`` and the temporaries of interrupted writes; anything else is
    left where it is). Raises ``BondemInputError``."""
    import shutil

    from ..io.atomic import stale_temporaries

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise BondemInputError(f"--out {out}: a file is in the way; give a folder")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise BondemInputError(
                f"--out {out}: the folder is not empty (an earlier run?); give a new or "
                "empty folder, `bondem resume` to continue that run, or --force to clear "
                "its outputs")
        for p in stale_temporaries(out):
            p.unlink(missing_ok=True)
        for name in OUTPUTS:
            p = out / name
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            elif p.exists() or p.is_symlink():
                p.unlink()
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".bondem-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise BondemInputError(f"--out {out}: cannot create or write the folder "
                               f"({e.strerror or e})") from None


def resume(out: str | Path, progress: bool = True, stop_after: int | None = None) -> dict:
    """Continue the run in folder ``out`` from its checkpoint."""
    out = Path(out)
    path = out / "scenario.json"
    if not path.exists():
        raise BondemInputError(f"{out}: not a bondem run folder (no scenario.json)")
    sc = validate(json.loads(path.read_text()), str(path))
    summary = out / "summary.json"
    if summary.exists() and json.loads(summary.read_text()).get("status") == "finished":
        raise BondemInputError(f"{out}: this run has finished; nothing to resume")
    return run(sc, out, progress=progress, resume=True, stop_after=stop_after)


def _loading_start(state: _Run) -> int:
    return int(state.rows[0][0]) if state.rows else 0


def _estimated_steps(sim, sc: Scenario, lab: dict) -> int:
    t = (sc.loading.max_strain + 0.5 * sc.loading.ramp_strain) / sc.loading.strain_rate
    return int(t / sim.dt) + 1


def _progress(enabled: bool, total: int, initial: int):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", unit_scale=True, file=sys.stderr,
                dynamic_ncols=True, desc="bondem")


def _save_checkpoint(sim, state: _Run, lab: dict) -> None:
    checkpoint.save(state.out / CHECKPOINT, sim, extra=state.extra(lab))


def _vtk(sim, state: _Run) -> None:
    from ..io import vtk

    folder = state.out / "vtk"
    folder.mkdir(exist_ok=True)
    files = vtk.write_frame(sim, folder, len(state.pvd))
    state.pvd.append([sim.step, sim.time, [str(Path(f).name) for f in files]])
    series = vtk.PvdSeries(folder, "sample")  # sample_particles.pvd, _bonds, _contacts
    for _, t, names in state.pvd:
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
    _summary(sim, state, lab, message=str(err))
    _log(state.out, event="blown_up", step=sim.step, message=str(err))


def _summary(sim, state: _Run, lab: dict, message: str | None = None) -> dict:
    sc = state.sc
    h = state.history()
    mon = state.mon
    peak = mon["peak"]
    tracked = math.isfinite(peak["stress"])
    loading: dict = {}
    failure = F.describe(sc, lab, mon, sim.breaks, state.status == "finished")
    c = monitor.series(mon)  # one row per control period: independent of output.every
    if len(c["step"]) > 2:
        if sc.test != "brazilian":  # the diametral test has no uniform strain: no modulus
            # ν = -dε_lat/dε_ax with both strains extension-positive; in compression tests
            # the axial strain is recorded shortening-positive, hence the sign of the
            # lateral one
            lat = -c["lateral_strain"] if sc.test in ("uniaxial", "biaxial",
                                                      "periodic_biaxial") \
                else c["lateral_strain"]
            try:
                ec = measure.elastic_constants(c["axial_strain"], c["axial_stress"], lat)
            except BondemInputError:  # too few points on the loading branch (a short run)
                ec = {}
            if sc.test == "simple_shear":  # the slope of τ(γ): the shear modulus
                loading = {"shear_modulus_Pa": ec.get("young")}
            else:
                loading = {"young_modulus_Pa": ec.get("young"),
                           "poisson_ratio": ec.get("poisson")}
        # the loading branch once the sample carries load (10 % of the peak) up to the peak
        s = c["axial_stress"]
        pre = (c["step"] <= peak["step"]) & (s >= 0.1 * peak["stress"])
        if pre.any():
            loading["quasi_static"] = {
                "max_unbalanced_force_ratio": float(np.nanmax(
                    c["unbalanced_force_ratio"][pre])) if np.isfinite(
                        c["unbalanced_force_ratio"][pre]).any() else None,
                "max_inertial_number": float(c["inertial_number"][pre].max())}
    summary = {
        "status": state.status, "test": sc.test, "message": message,
        "n_particles": lab["n_particles"], "n_bonds": lab["n_bonds"],
        "steps": sim.step, "time_s": sim.time, "dt_s": sim.dt,
        "peak_stress_Pa": peak["stress"] if tracked else None,
        "strain_at_peak": peak["strain"],
        "final_strain": float(h["axial_strain"][-1]) if state.rows else 0.0,
        **test_results(sc, mon, failure),
        **loading,
        "failure": failure,
        "broken_bonds_by_mode": sim.bonds.counts_by_mode(),
        "broken_fraction": sim.bonds.broken_fraction,
        "sample": {"width_m": lab["width0"], "height_m": lab["height0"],
                   "mean_diameter_m": lab["mean_diameter"],
                   "porosity": lab["porosity"], "coordination_initial": lab["coordination"],
                   "compaction_pressure_Pa": lab["compaction_pressure"],
                   "compaction_steps": lab["compaction_steps"]},
        "conventions": CONVENTIONS[sc.test],
        "settings": sc.model_dump(),
    }
    return write_json(state.out / "summary.json", summary)


def _figures(sim, state: _Run, lab: dict) -> None:
    h = state.history()
    out, test = state.out, state.sc.test
    report.stress_strain(out / "stress_strain.png", test, h, failure=state.mon.get("failure"))
    report.broken_bonds(out / "broken_bonds.png", h)
    report.sample_picture(out / "sample.png", sim,
                          f"{test}: {lab['n_particles']} disks, {lab['n_bonds']} bonds, "
                          f"{int(h['broken'][-1])} broken")
