"""Files read back are data only (issue 26, points 2 and 6): loading a checkpoint never
imports a module the file names (a wall velocity function resolves against the modules
already imported or a ``functions=`` mapping; classes come from the registry only), and a
packing file carries a SHA-256 of its content: an edited, corrupt or mistyped packing is
named in a warning and compacted again, never used and never a crash."""

from __future__ import annotations

import json
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import bondem
from bondem import BondemInputError
from bondem.generation import Packing
from bondem.io import checkpoint
from bondem.scenarios import lab, preparation, schema

SCENARIOS = Path(__file__).resolve().parents[2] / "examples" / "scenarios"
NOT_IMPORTED = "bondem_never_imported_module"


def ramp(t):
    """A module-level wall velocity function."""
    return (0.0, -0.02 * min(1.0, t / 1e-3))


def box(velocity=ramp):
    """Four disks under a moving lid: a checkpoint with a velocity function, made fast."""
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e5, kt=5e4, friction=0.3),
                            gravity=(0.0, -9.81))
    x = np.array([[1e-3, 1e-3], [3.1e-3, 1e-3], [1e-3, 3.1e-3], [3.1e-3, 3.1e-3]])
    sim.add_particles(x=x, radius=1e-3, density=2500.0)
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
    sim.add_wall(bondem.walls.Line(point=(0, 4.2e-3), normal=(0, -1), velocity=velocity))
    return sim


def rewrite(src: Path, dst: Path, edit) -> Path:
    """A copy of the checkpoint ``src`` with its manifest changed by ``edit(manifest)``."""
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    doc = json.loads(arrays["manifest"].tobytes())
    edit(doc)
    arrays["manifest"] = np.frombuffer(json.dumps(doc).encode(), np.uint8)
    with open(dst, "wb") as f:
        np.savez(f, **arrays)
    return dst


def with_function(ref):
    def edit(doc):
        doc["simulation"]["state"]["walls"][1]["state"]["velocity_of_time"] = {
            "$type": "function", "ref": ref}
    return edit


@pytest.fixture
def saved(tmp_path):
    return checkpoint.save(tmp_path / "ck.npz", box())


def test_a_checkpoint_naming_a_module_does_not_import_it(saved, tmp_path):
    """``this:nothing`` (the Zen of Python prints itself on import) and a class ``this``:
    both refused, naming the reference, and ``this`` never imported (a fresh process)."""
    fn = rewrite(saved, tmp_path / "fn.npz", with_function("this:nothing"))

    def set_class(doc):
        doc["simulation"]["state"]["particles"]["class"] = "this"

    cls = rewrite(saved, tmp_path / "cls.npz", set_class)
    code = (
        "import json, sys\n"
        "from bondem import BondemInputError\n"
        "from bondem.io import checkpoint\n"
        "out = []\n"
        f"for p in ({str(fn)!r}, {str(cls)!r}):\n"
        "    try:\n"
        "        checkpoint.load(p)\n"
        "        out.append('loaded')\n"
        "    except BondemInputError as e:\n"
        "        out.append(str(e))\n"
        "print(json.dumps({'errors': out, 'imported': 'this' in sys.modules}))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, check=True)
    assert "Beautiful is better than ugly" not in proc.stdout + proc.stderr
    res = json.loads(proc.stdout.splitlines()[-1])
    assert res["imported"] is False
    err_fn, err_cls = res["errors"]
    assert "'this:nothing'" in err_fn and "never imports code" in err_fn
    assert "bondem resume --import this" in err_fn and "functions=" in err_fn
    assert "class 'this' is not allowed" in err_cls


def test_a_function_resolves_from_imported_modules_or_the_mapping_only(saved, tmp_path):
    ck = rewrite(saved, tmp_path / "mod.npz", with_function(f"{__name__}:ramp"))
    assert checkpoint.load(ck)[0].walls[1].velocity_of_time is ramp  # imported already
    other = rewrite(saved, tmp_path / "other.npz", with_function(f"{NOT_IMPORTED}:ramp"))
    with pytest.raises(BondemInputError, match=f"'{NOT_IMPORTED}:ramp'.*not imported"):
        checkpoint.load(other)
    assert NOT_IMPORTED not in sys.modules
    for functions in ({f"{NOT_IMPORTED}:ramp": ramp}, {"ramp": ramp}):
        sim, _ = checkpoint.load(other, functions=functions)
        assert sim.walls[1].velocity_of_time is ramp
    for bad in ([ramp], {"a:b:c": ramp}, {"ramp": 3}):
        with pytest.raises(BondemInputError, match="functions"):
            checkpoint.load(other, functions=bad)


def test_a_lookup_runs_no_module_code(saved, tmp_path, monkeypatch):
    """A module's ``__getattr__`` (which lazy modules use to import on access) is not
    called: attributes are read statically."""
    calls = []
    lazy = types.ModuleType("bondem_lazy_test_module")

    def module_getattr(name):
        calls.append(name)
        return ramp

    lazy.__getattr__ = module_getattr
    monkeypatch.setitem(sys.modules, lazy.__name__, lazy)
    ck = rewrite(saved, tmp_path / "lazy.npz", with_function(f"{lazy.__name__}:ramp"))
    with pytest.raises(BondemInputError, match="has no 'ramp'"):
        checkpoint.load(ck)
    assert calls == []


def test_a_run_moved_by_a_mapped_function_resumes_bitwise(tmp_path):
    """The wall's function given by ``functions=`` (its module not importable by that
    name): the resumed run is the uninterrupted one, bitwise."""
    ref, run = box(), box()
    ref.run(400)
    run.run(150)
    ck = checkpoint.save(tmp_path / "ck.npz", run)
    ck = rewrite(ck, tmp_path / "elsewhere.npz", with_function(f"{NOT_IMPORTED}:ramp"))
    resumed, _ = checkpoint.load(ck, functions={f"{NOT_IMPORTED}:ramp": ramp})
    resumed.run(250)
    assert np.array_equal(ref.particles.x, resumed.particles.x)
    assert np.array_equal(ref.walls[1].point, resumed.walls[1].point)
    assert not np.array_equal(ref.walls[1].point, box().walls[1].point)  # the lid moved


# ---------------------------------------------------------------------- packing files
KEY = "0" * 64


def packing_files(folder: Path) -> tuple[Packing, np.random.Generator]:
    rng = np.random.default_rng(3)
    pk = Packing(x=rng.uniform(0, 1e-2, (6, 2)), radius=rng.uniform(1e-4, 2e-4, 6),
                 box=(0.0, 1e-2, 0.0, 1e-2), pressure=1e5, porosity=0.2, coordination=3.5,
                 stages=4, steps=100, info={"max_overlap": 0.01})
    preparation.write(folder, pk, rng, KEY, stem=KEY)
    return pk, rng


def test_a_packing_edited_by_1e_9_in_one_radius_is_refused_naming_the_file(tmp_path):
    pk, rng = packing_files(tmp_path)
    got, g = preparation.read(tmp_path, KEY)
    assert np.array_equal(got.radius, pk.radius)
    assert g.bit_generator.state == rng.bit_generator.state
    csv = tmp_path / f"{KEY}.csv"
    rows = csv.read_text().splitlines()
    x, y, r = rows[3].split(",")
    rows[3] = f"{x},{y},{float(r) + 1e-9!r}"
    csv.write_text("\n".join(rows) + "\n")
    with pytest.warns(UserWarning, match=f"{KEY}.json is unusable.*checksum mismatch"):
        assert preparation.read(tmp_path, KEY) is None
    packing_files(tmp_path)  # the json's own fields are covered too
    meta = tmp_path / f"{KEY}.json"
    doc = json.loads(meta.read_text())
    doc["rng_state"]["state"]["state"] += 1
    meta.write_text(json.dumps(doc))
    with pytest.warns(UserWarning, match="checksum mismatch"):
        assert preparation.read(tmp_path, KEY) is None
    del doc["sha256"]  # a packing of a bondem before checksums: compacted again
    meta.write_text(json.dumps(doc))
    with pytest.warns(UserWarning, match="no checksum"):
        assert preparation.read(tmp_path, KEY) is None


@pytest.mark.parametrize("text", ["[]", '"a string"', "{}", '{"n": "abc"}', "{not json"])
def test_a_corrupt_or_mistyped_packing_json_is_absent_not_a_crash(tmp_path, text):
    packing_files(tmp_path)
    (tmp_path / f"{KEY}.json").write_text(text)
    with pytest.warns(UserWarning, match=f"packing cache: .*{KEY}.json is unusable"):
        assert preparation.read(tmp_path, KEY) is None


def test_a_packing_file_linked_out_of_its_folder_is_refused(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    cache = tmp_path / "cache"
    packing_files(elsewhere)
    cache.mkdir()
    for suffix in (".json", ".csv"):
        (cache / f"{KEY}{suffix}").symlink_to(elsewhere / f"{KEY}{suffix}")
    with pytest.warns(UserWarning, match="outside"):
        assert preparation.read(cache, KEY) is None
    with pytest.raises(BondemInputError, match="packing key"):
        preparation.read(cache, "../elsewhere/" + KEY)


def test_a_corrupt_cached_packing_is_compacted_again_bitwise(tmp_path):
    """``prepare`` with a cache whose packing is ``[]``: no crash, compacted again, the
    cache rewritten with the same packing as a clean compaction."""
    sc = schema.load(SCENARIOS / "uniaxial.toml", [
        "sample.width=0.006", "sample.height=0.012", "output.vtk_every=0"])
    key = preparation.packing_key(sc)
    cache = tmp_path / "cache"
    first = preparation.prepare(sc, lab.compaction_model(sc), cache=cache)
    good = (cache / f"{key}.json").read_bytes()
    assert first.source == "compacted" and b'"sha256"' in good
    (cache / f"{key}.json").write_text("[]")
    with pytest.warns(UserWarning, match=f"{key}.json is unusable"):
        again = preparation.prepare(sc, lab.compaction_model(sc), cache=cache)
    assert again.source == "compacted"
    assert (cache / f"{key}.json").read_bytes() == good
    assert np.array_equal(again.packing.x, first.packing.x)
    assert preparation.prepare(sc, lab.compaction_model(sc), cache=cache).source == "cache"
