"""The preparation of a scenario's sample, run like a run: progress, threads, checkpoints,
checks, and a cache of packings shared by the runs that need the same one.

``prepare(sc, out, ...)`` returns the compacted, unbonded packing of scenario ``sc`` and the
random generator in the state the packing left it (the bonding draws its Weibull strengths
from it next), so a cached or resumed packing gives bitwise the run a fresh one gives:

* the compaction (``generation.compaction``) runs with ``sc.threads``, shows a progress bar of
  its own ("compaction": the pressure against its target) and writes ``preparation.npz`` in
  ``out`` every ``output.checkpoint_every`` compaction steps; a run killed meanwhile
  continues from there (``bondem resume``, or a campaign's next attempt);
* the packing is written to ``out`` as ``packing.csv`` (``x_m, y_m, radius_m``: floats
  written exactly) and ``packing.json`` (box, pressure, porosity, coordination, the
  random generator's state, the key, and ``sha256``: a checksum of the content, see
  ``checksum``), open formats a user can read or feed elsewhere;
* with a ``cache`` folder it is first looked up there under its ``packing_key`` — the hash
  of everything it depends on (``[sample]``, the contact law it is compacted with, the
  seed, walls or periodic cell, and this module's ``FORMAT``), not the test nor the bonds —
  and stored there once made (``bondem run --packings DIR``; campaigns use
  ``DIR/packings``); a cached packing whose checksum does not match its content, or that
  is unreadable, has wrong types, no checksum (an older bondem's) or leads out of the
  folder, is named in a warning and compacted again (``read``);
* the prepared packing is checked before anything is bonded (``check``): porosity in
  (0, 1), largest overlap at most ``MAX_OVERLAP`` of the smaller radius, unbalanced force
  ratio at most ``MAX_UNBALANCED``, each refusal naming its likely cause.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import generation
from ..generation import compaction
from ..io import atomic_write, checkpoint
from ..io.paths import inside, plain_name
from ..validation import BondemInputError
from .contact_match import hertz_twin
from .schema import Scenario

FORMAT = 1  # bump when the compaction changes what a key's packing is
CHECKPOINT = "preparation.npz"
CSV, JSON = "packing.csv", "packing.json"
OUTPUTS = (CHECKPOINT, CSV, JSON)  # what a run's folder gets from here (--force clears them)
# Hertz's and the linear law's small-overlap assumption; beyond a few % the disk areas
# overlap enough to bias the porosity and the bond geometry (the lever arms) by as much
MAX_OVERLAP = 0.05
MAX_UNBALANCED = 1e-2  # the compaction's own convergence bound: a looser packing is not static
CELL_TESTS = ("periodic_biaxial", "simple_shear")


@dataclass
class Prepared:
    """A packing ready for bonding: the packing, the generator to bond with, its key, where
    it came from (``compacted``, ``resumed``, ``cache``) and the wall time it took [s]."""

    packing: generation.Packing
    rng: np.random.Generator
    key: str
    source: str
    wall_s: float = 0.0


def domain(sc: Scenario) -> dict:
    """Where the sample is compacted: between walls or in a periodic cell, and its size [m]
    (the Brazilian disc is carved from a square of side ``width``)."""
    s = sc.sample
    kind = "cell" if sc.test in CELL_TESTS else "walls"
    height = s.width if sc.test == "brazilian" else s.height
    return {"kind": kind, "width": s.width, "height": height}


def compaction_contact(sc: Scenario) -> dict:
    """The ``[contact]`` keys the compaction of ``sc`` depends on, for ``packing_key``. A
    ``match_hertz`` scenario is compacted as its Hertz twin (``contact_match.hertz_twin``):
    the Hertz run's key. For Hertz the linear-only keys (kn, kt: ignored by the law) take
    their defaults, so the twin's key does not depend on them."""
    if sc.sample.compaction_contact is not None:  # the compaction's own law
        contact = sc.sample.compaction_contact.model_dump()
    else:
        if sc.contact.match_hertz:
            sc = hertz_twin(sc)
        contact = sc.contact.model_dump(exclude={"friction", "match_hertz"})
    if contact["law"] == "hertz":
        fields = type(sc.contact).model_fields
        contact.update({k: fields[k].default for k in ("kn", "kt")})
    return contact


def packing_key(sc: Scenario) -> str:
    """The hash of everything the packing of ``sc`` depends on (hex, 64 characters). The
    compaction's law enters as ``compaction_contact`` gives it: the same law given in
    ``[sample.compaction_contact]`` or taken from ``[contact]`` is the same packing."""
    contact = compaction_contact(sc)
    sample = sc.sample.model_dump(exclude={"compaction_contact"})
    doc = {"format": FORMAT, "domain": domain(sc), "sample": sample,
           "contact": contact, "seed": sc.seed}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def start(sc: Scenario, contact) -> tuple[object, np.random.Generator]:
    """A new compaction process for ``sc`` with the disks placed, and its generator."""
    rng = np.random.default_rng(sc.seed)
    s, d = sc.sample, domain(sc)
    r = generation.radii(generation._disk_count(d["width"], d["height"], s.distribution,
                                                s.size_kwargs()),
                         s.distribution, rng, **s.size_kwargs())
    common = {"friction": s.compaction_friction, "thickness": s.thickness,
              "threads": sc.threads}
    if d["kind"] == "cell":
        proc = generation.cell_compaction(r, d["width"] / d["height"], contact, s.density,
                                          s.compaction_pressure, rng, **common)
    else:
        proc = generation.wall_compaction(r, (0.0, d["width"], 0.0, d["height"]), contact,
                                          s.density, s.compaction_pressure, rng,
                                          porosity=s.compaction_porosity, **common)
    return proc, rng


def _generator(state: dict) -> np.random.Generator:
    rng = np.random.default_rng()
    rng.bit_generator.state = state
    return rng


def prepare(sc: Scenario, contact, out: Path | None = None, progress: bool = False,
            cache: Path | None = None,
            should_stop: Callable[[], bool] | None = None) -> Prepared | None:
    """The packing of ``sc`` compacted with ``contact`` (the module's text). Returns None
    when ``should_stop()`` turned true (a checkpoint was written first)."""
    t0 = time.perf_counter()
    key = packing_key(sc)
    if cache is not None:
        hit = read(Path(cache), key)
        if hit is not None:
            packing, rng = hit
            check(packing, sc)
            if out is not None:
                write(out, packing, rng, key, stem="packing")
            return Prepared(packing, rng, key, "cache", time.perf_counter() - t0)
    proc, rng, source = None, None, "compacted"
    ck = None if out is None else Path(out) / CHECKPOINT
    if ck is not None and ck.exists():
        sim, extra = checkpoint.load(ck)
        if extra.get("key") == key:
            proc = compaction.restore(sim, dict(json.loads(extra["compaction"]),
                                                r=extra["radii"]))
            rng, source = _generator(json.loads(extra["rng"])), "resumed"
    if proc is None:
        proc, rng = start(sc, contact)
    rng_state = rng.bit_generator.state  # after the placement: the bonding draws next
    every = sc.output.checkpoint_every
    bar = _bar(progress, proc)
    last = proc.sim.step
    try:
        while not proc.advance():
            _check_overlap(proc, sc)
            if bar is not None:
                st = proc.status()
                bar.update(st["stage"] - bar.n)
                bar.set_postfix_str(_pressures(st), refresh=False)
            stop = should_stop is not None and should_stop()
            if ck is not None and (stop or (every and proc.sim.step // every > last // every)):
                _save(ck, proc, key, rng_state)
                last = proc.sim.step
            if stop:
                return None
    finally:
        if bar is not None:
            bar.close()
    packing = proc.packing()
    check(packing, sc)
    rng = _generator(rng_state)
    if out is not None:
        write(out, packing, rng, key, stem="packing")
    if cache is not None:
        write(Path(cache), packing, rng, key, stem=key)
    return Prepared(packing, rng, key, source, time.perf_counter() - t0)


def _save(path: Path, proc, key: str, rng_state: dict) -> None:
    """The compaction's simulation, its variables and the generator's state (JSON: exact
    floats, 128-bit integers)."""
    st = proc.state()
    path.parent.mkdir(parents=True, exist_ok=True)
    checkpoint.save(path, proc.sim, extra={
        "key": key, "rng": json.dumps(rng_state), "radii": st["r"],
        "compaction": json.dumps({k: st[k] for k in ("kind", "p", "v")})})


def finished(out: Path) -> None:
    """The run has its own checkpoint: the preparation's is no longer needed."""
    (Path(out) / CHECKPOINT).unlink(missing_ok=True)


def _pressures(st: dict) -> str:
    if math.isnan(st["target"]):
        return f"p={st['pressure']:.3g} Pa"
    return f"p={st['pressure']:.3g}/{st['target']:.3g} Pa"


def _bar(enabled: bool, proc):
    if not enabled:
        return None
    from tqdm import tqdm

    # no total: the compaction ends when the pressure and the balance are reached
    return tqdm(unit=proc.unit, unit_scale=proc.unit == "step", file=sys.stderr,
                dynamic_ncols=True, desc="compaction", initial=proc.status()["stage"])


# ---------------------------------------------------------------------- checks
def _cause(sc: Scenario) -> str:
    c, s = sc.contact, sc.sample
    stiff = f"contact.young = {c.young:g} Pa" if c.law == "hertz" or c.match_hertz \
        else f"contact.kn = {c.kn:g} N/m"
    return (f"the contact stiffness ({stiff}, sample.thickness = {s.thickness:g} m) is too low "
            f"for sample.compaction_pressure = {s.compaction_pressure:g} Pa: raise the "
            "stiffness or lower the pressure")


def _check_overlap(proc, sc: Scenario) -> None:
    """Stop a compaction as soon as its overlaps pass the limit (only rising from there)."""
    st = proc.status()
    if st["stage"] % 10 == 0 and compaction._max_overlap(proc.sim) > 2 * MAX_OVERLAP:
        raise BondemInputError(f"sample preparation: overlaps beyond {2 * MAX_OVERLAP:.0%} of "
                               f"the radii at {st['pressure']:.3g} Pa during compaction: "
                               + _cause(sc))


# the keys of a contact law that set an unbonded packing's overlaps at a given pressure (its
# static state: the tangential and rolling springs and the dashpots start from rest when the
# test starts, whatever their keys)
STIFFNESS_KEYS = ("law", "kn", "young", "poisson", "unloading_kn", "adhesion_kn",
                  "plastic_limit")


def needs_reequilibration(sc: Scenario) -> bool:
    """True when ``sc`` compacts with its own ``[sample.compaction_contact]`` whose
    stiffness (``STIFFNESS_KEYS``) differs from the test's ``[contact]``."""
    if sc.sample.compaction_contact is None:
        return False
    own = compaction_contact(sc)
    test = compaction_contact(sc.model_copy(update={
        "sample": sc.sample.model_copy(update={"compaction_contact": None})}))
    return any(own[k] != test[k] for k in STIFFNESS_KEYS)


def reequilibrate(sc: Scenario, packing: generation.Packing, contact) -> generation.Packing:
    """``packing`` brought to equilibrium under the test's law ``contact`` at the
    compaction's target (``sample.compaction_pressure``, or ``compaction_porosity``): the
    compaction process started from the packing as it is (radius scale 1), with the
    compaction's friction, so that a stiffer or softer test law starts its test from rest
    at the pressure the sample was made at, not at the overlaps of another stiffness."""
    s, kind = sc.sample, domain(sc)["kind"]
    common = {"friction": s.compaction_friction, "thickness": s.thickness,
              "threads": sc.threads}
    if kind == "cell":
        proc = compaction.CellCompaction(packing.x, packing.radius, packing.box[1],
                                         packing.box[3], contact, s.density,
                                         s.compaction_pressure, **common)
    else:
        proc = compaction.WallCompaction(packing.x, 1.0, packing.radius, packing.box,
                                         contact, s.density, s.compaction_pressure,
                                         porosity=s.compaction_porosity, **common)
    return proc.run_to_end()


def check(packing: generation.Packing, sc: Scenario) -> None:
    """Refuse a prepared packing that is not a sample (the module's text)."""
    info = packing.info
    where = f"sample preparation ({packing.n} disks at {packing.pressure:.4g} Pa)"
    overlap = info.get("max_overlap", 0.0)
    if not 0.0 < packing.porosity < 1.0:
        raise BondemInputError(f"{where}: porosity {packing.porosity:.3f} is not in (0, 1): the "
                               f"disks overlap by up to {overlap:.0%} of their radii; "
                               + _cause(sc))
    if overlap > MAX_OVERLAP:
        raise BondemInputError(f"{where}: the largest overlap is {overlap:.1%} of the smaller "
                               f"radius (at most {MAX_OVERLAP:.0%}): " + _cause(sc))
    ufr = info.get("unbalanced_force_ratio", 0.0)
    if not ufr <= MAX_UNBALANCED:
        raise BondemInputError(f"{where}: unbalanced force ratio {ufr:.3g} (at most "
                               f"{MAX_UNBALANCED:g}): the packing is not in equilibrium; "
                               "raise sample.compaction_friction or lower the pressure")


# ---------------------------------------------------------------------- files
def write(folder: Path, packing: generation.Packing, rng: np.random.Generator, key: str,
          stem: str) -> None:
    """``stem``.csv (centres and radii [m], exact) then ``stem``.json (the rest; written
    last: a packing without its json is not one)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = "".join(f"{x!r},{y!r},{r!r}\n" for (x, y), r in
                   zip(packing.x.tolist(), packing.radius.tolist(), strict=True))
    atomic_write(folder / f"{stem}.csv", ("x_m,y_m,radius_m\n" + rows).encode())
    doc = {"format": FORMAT, "key": key, "n": packing.n, "box_m": list(packing.box),
           "pressure_Pa": packing.pressure, "porosity": packing.porosity,
           "coordination": packing.coordination, "stages": packing.stages,
           "steps": packing.steps, "info": packing.info,
           "rng_state": rng.bit_generator.state,
           "columns": {"x_m": "centre x [m]", "y_m": "centre y [m]", "radius_m": "radius [m]"}}
    doc = json.loads(json.dumps(doc))  # as read back (tuples as lists), for the checksum
    doc["sha256"] = checksum(packing.x, packing.radius, doc)
    atomic_write(folder / f"{stem}.json", json.dumps(doc, indent=1).encode())


def checksum(x: np.ndarray, radius: np.ndarray, doc: dict) -> str:
    """SHA-256 (hex) of a packing file's content: the centres then the radii as little-endian
    float64 in row order, then the JSON document's other fields as canonical JSON (sorted
    keys, no spaces). Apart from the key (which hashes the inputs): a content checksum."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(x, "<f8").tobytes())
    h.update(np.ascontiguousarray(radius, "<f8").tobytes())
    rest = {k: v for k, v in doc.items() if k != "sha256"}
    h.update(json.dumps(rest, sort_keys=True, separators=(",", ":")).encode())
    return h.hexdigest()


def _number(doc: dict, k: str, kind: type | tuple = (int, float)):
    v = doc[k]
    if not isinstance(v, kind) or isinstance(v, bool):
        raise TypeError(f"{k} = {v!r}")
    return v


def _from_file(doc, a: np.ndarray, key: str
               ) -> tuple[generation.Packing, np.random.Generator]:
    """The packing of a file's ``doc`` and ``a`` (its CSV rows); ``ValueError`` (or
    ``TypeError``, ``KeyError``) saying what is wrong when they are not one bondem wrote."""
    if not isinstance(doc, dict):
        raise TypeError(f"the JSON document is a {type(doc).__name__}, not an object")
    if doc.get("key") != key or doc.get("format") != FORMAT:
        raise ValueError(f"key {doc.get('key')!r}, format {doc.get('format')!r} (expected "
                         f"{key!r}, {FORMAT})")
    n = _number(doc, "n", int)
    if a.shape != (n, 3):
        raise ValueError(f"{a.shape[0]} rows of {a.shape[1]} columns, n = {n}")
    box = doc["box_m"]
    if not (isinstance(box, list) and len(box) == 4
            and all(isinstance(b, int | float) and not isinstance(b, bool) for b in box)):
        raise TypeError(f"box_m = {box!r}")
    if not isinstance(doc["info"], dict) or not isinstance(doc["rng_state"], dict):
        raise TypeError("info and rng_state must be objects")
    if "sha256" not in doc:
        raise ValueError("no checksum (sha256): written by an older bondem")
    x, radius = np.ascontiguousarray(a[:, :2]), np.ascontiguousarray(a[:, 2])
    if doc["sha256"] != checksum(x, radius, doc):
        raise ValueError("checksum mismatch (sha256): its content changed after bondem "
                         "wrote it")
    packing = generation.Packing(
        x=x, radius=radius, box=tuple(float(b) for b in box),
        pressure=_number(doc, "pressure_Pa"), porosity=_number(doc, "porosity"),
        coordination=_number(doc, "coordination"), stages=_number(doc, "stages", int),
        steps=_number(doc, "steps", int), info=doc["info"])
    return packing, _generator(doc["rng_state"])


def read(folder: Path, key: str) -> tuple[generation.Packing, np.random.Generator] | None:
    """The packing stored under ``key`` in ``folder``; None when it is not there, or when
    its files are unusable: unreadable, wrong types, a checksum that does not match its
    content (``checksum``), no checksum (written by a bondem before checksums), or a file
    that leads outside ``folder`` (a symbolic link). An unusable packing is named in a
    warning and treated as absent: it is compacted again (bitwise the same packing) and
    rewritten."""
    folder = Path(folder)
    plain_name(key, "packing key")
    meta, rows = folder / f"{key}.json", folder / f"{key}.csv"
    if not meta.exists() and not meta.is_symlink():
        return None
    try:
        for f in (meta, rows):
            inside(folder, f.name, "packing cache")
        doc = json.loads(meta.read_text())
        a = np.loadtxt(rows, delimiter=",", skiprows=1, ndmin=2)
        return _from_file(doc, a, key)
    except (BondemInputError, OSError, ValueError, TypeError, KeyError, IndexError) as e:
        warnings.warn(f"packing cache: {meta} is unusable ({type(e).__name__}: {e}); "
                      "treated as absent: the packing is compacted again", stacklevel=2)
        return None
