"""Run a scenario into an output folder, checkpointing, and resume it bitwise.

The folder receives ``scenario.json`` (the fully resolved scenario), ``history.csv`` (one
row per ``output.every`` steps), ``breaks.csv`` (every bond failure), ``summary.json``,
the figures, ``vtk/`` (ParaView: ``sample_particles.pvd``, ``sample_bonds.pvd``,
``sample_contacts.pvd``),
``checkpoint.npz`` and ``run.log``. Outputs hold simulation quantities only; wall time,
dates and host go to ``run.log``, so two runs compare bitwise. Every file is written
atomically. The step loop runs in compiled chunks of ``output.every`` steps; between chunks
the boundaries are controlled, the state is checked (``bondem.health``), rows recorded, and
SIGINT/SIGTERM honoured: a final checkpoint is written and ``resume`` finishes the run as if
it had never stopped. After a ``kill -9`` ``resume`` continues from the last checkpoint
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

from .. import __version__, health, measure
from ..io import atomic_write, checkpoint, write_json
from ..io.atomic import remove_stale_temporaries
from ..validation import BondemInputError
from . import lab as L
from . import report
from .schema import Scenario, validate

CHECKPOINT = "checkpoint.npz"
CONSOLIDATION_CHUNKS = 400  # biaxial: give up consolidating after this many periods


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
    event = {"date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "host": platform.node(),
             "bondem": __version__, **event}
    path = out / "run.log"
    old = path.read_bytes() if path.exists() else b""
    atomic_write(path, old + (json.dumps(event) + "\n").encode())


class _Run:
    """The mutable state of a scenario run (all of it goes into checkpoints)."""

    def __init__(self, sc: Scenario, out: Path):
        self.sc, self.out = sc, out
        self.columns: list[str] = []
        self.rows: list[list[float]] = []
        self.peak = {"stress": -math.inf, "strain": 0.0, "step": 0}
        self.pvd: list[list] = []
        self.status = "running"
        self.energy0: dict | None = None  # sim.energy() at the start: health's reference

    # -------------------------------------------------------------- checkpoint state
    def extra(self, lab: dict) -> dict:
        return {"lab": json.dumps(lab), "columns": json.dumps(self.columns),
                "rows": np.array(self.rows, float).reshape(len(self.rows), len(self.columns)),
                "peak": json.dumps(self.peak), "pvd": json.dumps(self.pvd),
                "status": self.status, "energy0": json.dumps(self.energy0)}

    def restore(self, extra: dict) -> dict:
        self.columns = json.loads(extra["columns"])
        self.rows = [list(r) for r in np.asarray(extra["rows"], float)]
        self.peak = json.loads(extra["peak"])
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
    every = sc.output.every
    period = sc.loading.control_every  # control periods of one output chunk
    periods = [period] * (every // period) + ([every % period] if every % period else [])
    est = _estimated_steps(sim, sc, lab)
    bar = _progress(progress, est, sim.step - _loading_start(state))
    try:
        with _signals() as caught:
            while state.status != "finished":
                good = sim.step
                try:
                    for k in periods:  # the boundaries are controlled once per period
                        L.control(sim, sc, lab, k)
                        sim.run(k)
                    health.check(sim, reference=state.energy0)
                except (FloatingPointError, BondemInputError) as e:
                    # the engine's own, or a state the run made invalid (a disk pushed
                    # behind a wall...): a blow-up, with the particles named
                    err = health.diagnose(sim, e)
                    _blown_up(sim, state, lab, err, good)
                    raise err from (None if err is e else e)
                done = False
                if lab["phase"] == "consolidation":
                    if L.consolidated(sim, sc, lab):
                        L.start_loading(sim, sc, lab)
                        state.rows.clear()
                        state.add_row(_columns_row(sim, sc, lab))
                    elif sim.step // every > CONSOLIDATION_CHUNKS:
                        raise BondemInputError(
                            "biaxial: the confining stress was not reached after "
                            f"{CONSOLIDATION_CHUNKS * every} steps; lower "
                            "loading.confining_stress or raise loading.servo_gain")
                else:
                    row = _columns_row(sim, sc, lab)
                    state.add_row(row)
                    done = _update_peak(state, row, sc)
                    if bar is not None:
                        bar.update(every)
                        bar.set_postfix(strain=f"{row['axial_strain']:.2e}",
                                        stress=f"{row['axial_stress']:.3g}",
                                        broken=int(row["broken"]), refresh=False)
                    if sc.output.vtk_every and sim.step % _round(sc.output.vtk_every,
                                                                 every) == 0:
                        _vtk(sim, state)
                stop = caught or (stop_after is not None and sim.step - step0 >= stop_after)
                if done:
                    break
                if stop or (sc.output.checkpoint_every
                            and sim.step % _round(sc.output.checkpoint_every, every) == 0):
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


def _round(period: int, every: int) -> int:
    """A period in steps, rounded up to whole chunks."""
    return max(every, -(-period // every) * every)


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


def _update_peak(state: _Run, row: dict, sc: Scenario) -> bool:
    """Track the peak; True once the test is over (max strain, or the post-peak drop)."""
    s = row["axial_stress"]
    if s > state.peak["stress"]:
        state.peak = {"stress": s, "strain": row["axial_strain"], "step": int(row["step"])}
    drop = sc.loading.stop_drop
    after_peak = (drop > 0 and state.peak["stress"] > 0 and row["broken"] > 0
                  and s < (1.0 - drop) * state.peak["stress"])
    return row["axial_strain"] >= sc.loading.max_strain or after_peak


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
    loading = {}
    if len(state.rows) > 2:
        # ν = -dε_lat/dε_ax with both strains extension-positive; in compression tests the
        # axial strain is recorded shortening-positive, hence the sign of the lateral one
        lat = None
        if sc.test in ("uniaxial", "biaxial"):
            lat = -h["lateral_strain"]
        elif sc.test == "tension":
            lat = h["lateral_strain"]
        try:
            ec = measure.elastic_constants(h["axial_strain"], h["axial_stress"], lat)
        except BondemInputError:  # too few points on the loading branch (a short run)
            ec = {}
        loading = {"young_modulus_Pa": ec.get("young"), "poisson_ratio": ec.get("poisson")}
        # the loading branch once the sample carries load (10 % of the peak) up to the peak
        s = h["axial_stress"]
        pre = (h["axial_strain"] <= state.peak["strain"]) & (s >= 0.1 * state.peak["stress"])
        if pre.any():
            loading["quasi_static"] = {
                "max_unbalanced_force_ratio": float(h["unbalanced_force_ratio"][pre].max()),
                "max_inertial_number": float(h["inertial_number"][pre].max())}
    summary = {
        "status": state.status, "test": sc.test, "message": message,
        "n_particles": lab["n_particles"], "n_bonds": lab["n_bonds"],
        "steps": sim.step, "time_s": sim.time, "dt_s": sim.dt,
        "peak_stress_Pa": state.peak["stress"] if state.rows else None,
        "strain_at_peak": state.peak["strain"],
        "final_strain": float(h["axial_strain"][-1]) if state.rows else 0.0,
        **loading,
        "broken_bonds_by_mode": sim.bonds.counts_by_mode(),
        "broken_fraction": sim.bonds.broken_fraction,
        "sample": {"width_m": lab["width0"], "height_m": lab["height0"],
                   "porosity": lab["porosity"], "coordination_initial": lab["coordination"],
                   "compaction_pressure_Pa": lab["compaction_pressure"],
                   "compaction_steps": lab["compaction_steps"]},
        "settings": sc.model_dump(),
    }
    return write_json(state.out / "summary.json", summary)



def _figures(sim, state: _Run, lab: dict) -> None:
    h = state.history()
    out, test = state.out, state.sc.test
    report.stress_strain(out / "stress_strain.png", test, h)
    report.broken_bonds(out / "broken_bonds.png", h)
    report.sample_picture(out / "sample.png", sim,
                          f"{test}: {lab['n_particles']} disks, {lab['n_bonds']} bonds, "
                          f"{int(h['broken'][-1])} broken")
