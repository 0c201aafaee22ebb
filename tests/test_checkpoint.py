"""Checkpoints: a run resumed from a checkpoint continues bitwise as if never stopped; the
file is a documented .npz + JSON manifest (no pickle), written atomically."""

from __future__ import annotations

import functools
import json
import math
import struct
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import bondem
from bondem import BondemInputError
from bondem.io import checkpoint
from conftest import random_packing


def luding_box(rng, top_velocity=(0.0, -0.05)):
    x, r = random_packing(rng, n=150, box=0.03)
    model = bondem.contact.Luding(k1=2e4, k2=1e5, kc=1e4, friction=0.4, damping_ratio=0.2,
                                  rolling_stiffness=1e-5, rolling_friction=0.05)
    sim = bondem.Simulation(contact=model, gravity=(0.0, -9.81), local_damping=0.1)
    sim.add_particles(x=x, radius=r, density=1500.0)
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(0, 1)))
    sim.add_wall(bondem.walls.Line(point=(0, 0), normal=(1, 0)))
    sim.add_wall(bondem.walls.Line(point=(0.03, 0), normal=(-1, 0)))
    sim.add_wall(bondem.walls.Line(point=(0, 0.03), normal=(0, -1), velocity=top_velocity))
    return sim


def top_platen(t):
    """A module-level wall velocity function: a checkpoint stores it as module:qualname."""
    return (0.0, -0.05 * min(1.0, t / 0.02))


def snapshot(sim):
    p = sim.particles
    e = sim.energy()
    return np.concatenate([p.x.ravel(), p.v.ravel(), p.theta, p.omega, p.force.ravel(),
                           sim.bonds.state.ravel(), [e["balance"], sim.time],
                           *(w.force for w in sim.walls)])


def test_resume_is_bitwise_identical_with_luding_memory(rng, tmp_path):
    ref = luding_box(rng)
    rng2 = np.random.default_rng(12345)
    run = luding_box(rng2)
    ref.run(6000)
    run.run(2500)
    run.save_checkpoint(tmp_path / "ck.npz")
    del run
    resumed = bondem.Simulation.load_checkpoint(tmp_path / "ck.npz")
    assert resumed.contacts()["dmax"].max() > 0  # the plastic memory was saved
    n_rebuilds = resumed.n_rebuilds
    resumed.run(3500)
    assert resumed.n_rebuilds > n_rebuilds
    assert np.array_equal(snapshot(ref), snapshot(resumed))
    assert ref.n_rebuilds == resumed.n_rebuilds  # same list reuse decisions
    assert ref.energy() == resumed.energy()


def test_resume_is_bitwise_identical_with_bonds(tmp_path):
    sys.path.insert(0, str(Path(__file__).parent / "bonds"))
    from test_sample import glued_sample

    ref, run = glued_sample(), glued_sample()
    ref.run(3000)
    run.run(1700)
    run.save_checkpoint(tmp_path / "ck.npz")
    resumed = bondem.Simulation.load_checkpoint(tmp_path / "ck.npz")
    # shared references stay shared: the walls' material is the entry of sim.materials
    assert resumed.walls[1].material is resumed.materials[1]
    assert resumed.walls[0].material is resumed.walls[1].material
    assert run._step_time and resumed._step_time == run._step_time  # break times, exact
    resumed.run(1300)
    assert np.sum(~ref.bonds.intact) > 0
    assert np.array_equal(snapshot(ref), snapshot(resumed))
    for k in ("int", "ref", "par", "state"):
        assert np.array_equal(getattr(ref.bonds, k), getattr(resumed.bonds, k))
    for k, v in ref.breaks.items():  # break times too: from the fixed time origin
        np.testing.assert_array_equal(v, resumed.breaks[k], err_msg=k)


def test_wall_with_module_level_velocity_function_round_trips(tmp_path):
    ref = luding_box(np.random.default_rng(7), top_velocity=top_platen)
    run = luding_box(np.random.default_rng(7), top_velocity=top_platen)
    ref.run(1500)
    run.run(600)
    checkpoint.save(tmp_path / "ck.npz", run)
    with np.load(tmp_path / "ck.npz") as z:
        text = z["manifest"].tobytes().decode()
    assert f'"{__name__}:top_platen"' in text
    resumed, extra = checkpoint.load(tmp_path / "ck.npz")
    assert extra == {}
    assert resumed.walls[3].velocity_of_time is top_platen
    resumed.run(900)
    assert np.array_equal(snapshot(ref), snapshot(resumed))


def test_lambda_closure_partial_refused_naming_the_wall(tmp_path, rng):
    sim = luding_box(rng)
    sim.run(10)

    def closure(t):
        return (0.0, -0.05)

    for f, what in ((lambda t: (0.0, -0.05), "lambda"), (closure, "closure"),
                    (functools.partial(top_platen), "partial")):
        sim.walls[3].set_velocity(f)
        with pytest.raises(BondemInputError, match=r"sim\.walls\[3\].*module-level") as e:
            sim.save_checkpoint(tmp_path / "bad.npz")
        assert what in str(e.value)
    assert list(tmp_path.iterdir()) == []  # nothing written, no temporary file left


def test_checkpoint_is_written_atomically(tmp_path, rng):
    sim = luding_box(rng)
    sim.run(10)
    target = tmp_path / "ck.npz"
    sim.save_checkpoint(target)
    sim.save_checkpoint(target)  # overwrite: never a partial file in between
    assert [p.name for p in tmp_path.iterdir()] == ["ck.npz"]
    plain = tmp_path / "ck"  # no ".npz" appended to a name without it
    assert checkpoint.save(plain, sim) == plain
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ck", "ck.npz"]
    assert checkpoint.load(plain)[0].step == sim.step


def test_killed_write_leaves_the_previous_checkpoint_intact(tmp_path, rng, monkeypatch):
    sim = luding_box(rng)
    sim.run(10)
    target = tmp_path / "ck.npz"
    checkpoint.save(target, sim, extra={"stage": 1})
    before = target.read_bytes()
    sim.run(10)

    real = np.savez
    calls = []

    class Killed(BaseException):  # like KeyboardInterrupt / SystemExit, not an Exception
        pass

    def dies_midway(f, **arrays):
        calls.append(len(arrays))
        real(f, **dict(list(arrays.items())[: len(arrays) // 2]))  # half the file on disk
        f.flush()
        raise Killed

    monkeypatch.setattr(np, "savez", dies_midway)
    with pytest.raises(Killed):
        checkpoint.save(target, sim, extra={"stage": 2})
    monkeypatch.undo()
    assert calls and calls[0] > 20
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["ck.npz"]  # temporary file removed
    old, extra = checkpoint.load(target)
    assert extra == {"stage": 1} and old.step == 10


def test_written_files_get_normal_permissions(tmp_path, rng):
    import os

    from bondem.io import atomic_write

    atomic_write(tmp_path / "a.txt", b"x")
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o666 & ~umask
    sim = luding_box(rng)
    checkpoint.save(tmp_path / "ck.npz", sim)
    assert (tmp_path / "ck.npz").stat().st_mode & 0o777 == 0o666 & ~umask


# ------------------------------------------------------------------ extra state, bitwise
def assert_bitwise(a, b, where="extra"):
    assert type(a) is type(b), (where, type(a), type(b))
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, where
        assert a.tobytes(order="A") == b.tobytes(order="A"), where
        assert a.flags.f_contiguous == b.flags.f_contiguous, where
        assert b.flags.writeable, where
    elif isinstance(a, np.generic):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), where
    elif isinstance(a, float):
        assert struct.pack("<d", a) == struct.pack("<d", b), (where, a, b)
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        for k in a:
            assert_bitwise(k, next(kb for kb in b if kb == k), f"{where} key {k!r}")
            assert_bitwise(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_bitwise(x, y, f"{where}[{k}]")
    else:
        assert a == b, where


def test_extra_round_trips_bitwise(tmp_path, rng):
    nan_payload = struct.unpack("<d", bytes.fromhex("0100000000f8ff7f"))[0]
    shared = rng.normal(size=(4, 3))
    floats = [0.1, 1 / 3, -0.0, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
              math.pi, math.inf, -math.inf, math.nan, nan_payload, 1e22, 123456789.0]
    extra = {
        "floats": floats,
        "arrays": {"f8": np.array([0.1, -0.0, np.inf, -np.inf, np.nan, 5e-324]),
                   "f4": np.float32([0.1, 3.3]), "i1": np.int8([-128, 127]),
                   "u8": np.array([2**64 - 1], np.uint64), "bool": np.array([True, False]),
                   "c16": np.array([1 + 2j, -0.0 - 1e-300j]), "empty": np.zeros((0, 3)),
                   "scalar0d": np.array(2.5), "fortran": np.asfortranarray(shared),
                   "big_endian": np.array([1.5, 2.25], ">f8"),
                   "text": np.array(["a", "été"]),
                   "record": np.zeros(2, [("step", "<i8"), ("x", "<f8", (2,))])},
        "nested": {"a": {"b": {"c": [1, 2.5, None, True, "ü", (3, 4.0, ("x",))]}}},
        "ints": [0, -1, 2**80, -(2**70)],
        "numpy_scalars": [np.float64(0.1), np.float32(0.1), np.int64(-5), np.bool_(True)],
        "keys": {1: "one", (2, 3): "pair", 0.5: "half", "$type": "not a tag"},
        "bytes": b"\x00\xffabc",
        "empty": {}, "none": None, "tuple": (), "shared1": shared, "shared2": shared,
    }
    sim = luding_box(rng)
    sim.run(5)
    checkpoint.save(tmp_path / "ck.npz", sim, extra=extra)
    _, back = checkpoint.load(tmp_path / "ck.npz")
    assert_bitwise(extra, back)
    assert back["shared1"] is back["shared2"]  # one array stored once, read back once
    assert struct.pack("<d", back["floats"][10]).hex() == "0100000000f8ff7f"


def test_file_reads_with_plain_numpy(tmp_path, rng):
    sim = luding_box(rng)
    sim.run(50)
    checkpoint.save(tmp_path / "ck.npz", sim, extra={"note": "hi", "series": np.arange(3)})
    with zipfile.ZipFile(tmp_path / "ck.npz") as z:
        assert all(i.compress_type == zipfile.ZIP_STORED for i in z.infolist())
    with np.load(tmp_path / "ck.npz") as z:  # allow_pickle=False: no pickled entry
        manifest = json.loads(z["manifest"].tobytes())
        assert manifest["format"] == "bondem-checkpoint"
        assert manifest["version"] == checkpoint.VERSION
        assert manifest["bondem"] == bondem.__version__
        state = manifest["simulation"]["state"]
        assert manifest["simulation"]["class"] == "Simulation"
        assert state["step"] == 50 and state["time"] == sim.time
        assert state["contact"]["class"] == "contact.Luding"
        assert state["contact"]["state"]["k2"] == 1e5
        assert np.array_equal(z["sim/particles/x"], sim.particles.x)
        assert np.array_equal(z["sim/walls/3/point"], sim.walls[3].point)
        assert state["particles"]["state"]["x"]["key"] == "sim/particles/x"
        assert manifest["extra"]["note"] == "hi"
        assert np.array_equal(z[manifest["extra"]["series"]["key"]], np.arange(3))
        for k in z.files:
            assert z[k].dtype != object


# ------------------------------------------------------------------ bad files
def rewrite(src: Path, dst: Path, edit=None, edit_arrays=None):
    """Copy a checkpoint with its manifest changed by ``edit(manifest)`` and its arrays by
    ``edit_arrays(manifest, arrays)`` (a dict key -> array; the manifest names the keys)."""
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    doc = json.loads(arrays["manifest"].tobytes())
    if edit is not None:
        edit(doc)
    if edit_arrays is not None:
        edit_arrays(doc, arrays)
    arrays["manifest"] = np.frombuffer(json.dumps(doc).encode(), np.uint8)
    with open(dst, "wb") as f:
        np.savez(f, **arrays)
    return dst


@pytest.fixture
def saved(tmp_path, rng):
    sim = luding_box(rng)
    sim.run(20)
    return checkpoint.save(tmp_path / "ck.npz", sim)


def test_corrupt_or_truncated_file_gives_a_clear_error(saved, tmp_path):
    data = saved.read_bytes()
    (tmp_path / "half.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(BondemInputError, match=r"half\.npz: corrupt or truncated"):
        checkpoint.load(tmp_path / "half.npz")
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0xFF  # inside an array's bytes: the zip CRC catches it
    (tmp_path / "flip.npz").write_bytes(bytes(flipped))
    with pytest.raises(BondemInputError, match=r"flip\.npz: corrupt or truncated.*CRC"):
        checkpoint.load(tmp_path / "flip.npz")
    (tmp_path / "empty.npz").write_bytes(b"")
    with pytest.raises(BondemInputError, match="not a bondem checkpoint"):
        checkpoint.load(tmp_path / "empty.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(BondemInputError, match="not a bondem checkpoint"):
        checkpoint.load(tmp_path / "text.npz")
    import pickle

    (tmp_path / "old.pkl").write_bytes(pickle.dumps({"a": 1}))
    with pytest.raises(BondemInputError, match="pickle"):
        checkpoint.load(tmp_path / "old.pkl")
    np.savez(tmp_path / "other.npz", a=np.arange(3))
    with pytest.raises(BondemInputError, match="without a 'manifest'"):
        checkpoint.load(tmp_path / "other.npz")
    with zipfile.ZipFile(tmp_path / "lost.npz", "w") as z:  # an array the manifest names
        with zipfile.ZipFile(saved) as src:
            for info in src.infolist():
                if info.filename != "sim/particles/x.npy":
                    z.writestr(info, src.read(info))
    with pytest.raises(BondemInputError, match="sim/particles/x"):
        checkpoint.load(tmp_path / "lost.npz")


# the columns of a version-3 history (f_t, bond flag, dashpot force, rolling moment, δmax)
# that older versions kept, in their order: 1 had (f_t, rolling moment, bond flag, δmax), 2
# (f_t, bond flag, rolling moment, δmax); neither had the dashpot force
OLD_COLUMNS = {1: [0, 3, 1, 4], 2: [0, 1, 3, 4]}


@pytest.mark.parametrize("version", [1, 2])
def test_older_checkpoints_are_read_with_their_history_columns_moved(tmp_path, rng, version):
    # the same state written the old way loads into the same simulation, its dashpot column
    # 0, and continues bitwise (the dashpot force of the last step is in the books only; the
    # state is still the one the last run left: no new neighbour list, no new sum order)
    sim = luding_box(rng)
    sim.run(1500)  # contacts with friction, dashpot and rolling history
    saved = checkpoint.save(tmp_path / "ck.npz", sim)
    with np.load(saved) as z:
        arrays = {k: z[k] for k in z.files}
    for k in ("sim/_hist_flip", "sim/_hist", "sim/_wall_hist"):
        arrays[k] = np.ascontiguousarray(arrays[k][..., OLD_COLUMNS[version]])
    doc = json.loads(arrays["manifest"].tobytes())
    # those versions also saved the rebuild's second list (``run_state.OLD_BUFFERS``)
    for name, like in (("_hist2", "_hist"), ("_partner2", "_partner"), ("_start2", "_start")):
        arrays["sim/" + name] = arrays["sim/" + like].copy()
        node = dict(doc["simulation"]["state"][like], key="sim/" + name)
        doc["simulation"]["state"][name] = node
    doc["version"] = version
    doc["simulation"]["state"]["_nhist"] = 4
    wall_hist = sim._wall_hist  # the old bondem fingerprinted the state in its own layout
    sim._wall_hist = np.ascontiguousarray(wall_hist[..., OLD_COLUMNS[version]])
    doc["simulation"]["state"]["_fingerprint"] = sim._fingerprint_now()
    sim._wall_hist = wall_hist

    def reshape(node):  # the manifest's shapes of the arrays rewritten above
        if isinstance(node, dict):
            if node.get("$type") == "ndarray" and node["key"] in arrays:
                node["shape"] = list(arrays[node["key"]].shape)
            for v in node.values():
                reshape(v)
        elif isinstance(node, list):
            for v in node:
                reshape(v)
    reshape(doc)
    arrays["manifest"] = np.frombuffer(json.dumps(doc).encode(), np.uint8)
    old = tmp_path / f"v{version}.npz"
    with open(old, "wb") as f:
        np.savez(f, **arrays)
    a, b = checkpoint.load(saved)[0], checkpoint.load(old)[0]
    assert all(np.abs(a._hist[:, c]).max() > 0 for c in (0, 2, 3, 4))
    kept = [0, 1, 3, 4]
    for name in ("_hist", "_wall_hist", "_hist_flip"):
        assert np.array_equal(getattr(a, name)[..., kept], getattr(b, name)[..., kept]), name
    assert not {"_hist2", "_partner2", "_start2"} & set(vars(b))  # dropped on load
    assert (b._hist[:, 2] == 0).all() and b._hist_flip[2] == 1.0 and b._nhist == a._nhist
    a.run(30)
    b.run(30)
    assert np.array_equal(a.particles.x, b.particles.x)
    assert np.array_equal(a._hist[:, 2], b._hist[:, 2])  # the next step's dashpot forces


def old_bond_tables(saved, old, version):
    """The checkpoint ``saved`` (format 5) rewritten as format ``version`` (3 or 4) wrote it:
    the bonds as ``int``, ``ref``, ``par`` and a row-wise ``state`` (version 3: without the
    dashpot loads S_FDN..S_FDM, its last three columns)."""
    from bondem.bonds import layout as BL

    def tables_of(doc, arrays):
        node = doc["simulation"]["state"]["bonds"]["state"]
        record = arrays.pop(node.pop("record")["key"])
        st = arrays.pop(node.pop("st")["key"])
        tables = {"ref": record[:, :BL.NREF], "par": record[:, BL.NREF:],
                  "state": st.T[:, :BL.S_FDN] if version == 3 else st.T}
        for name, a in tables.items():
            key = f"sim/bonds/{name}"
            arrays[key] = np.ascontiguousarray(a)
            node[name] = {"$type": "ndarray", "key": key, "dtype": arrays[key].dtype.str,
                          "shape": list(a.shape)}
        doc["version"] = version

    return rewrite(saved, old, edit_arrays=tables_of)


@pytest.mark.parametrize("version", [3, 4])
def test_version_3_and_4_bond_tables_are_read_and_continue_bitwise(tmp_path, version):
    # versions 1 to 4 kept the bonds as four row-wise tables (int, ref, par, state), 1 to 3
    # without the dashpot loads (16 state columns, the new ones are the last three): the
    # same state written that way loads into the same record, the loads 0 for version 3,
    # and continues bitwise; only version 3's first step books its bond dashpots without
    # the old loads
    from bondem.bonds import layout as BL

    sys.path.insert(0, str(Path(__file__).parent / "bonds"))
    from test_sample import glued_sample

    sim = glued_sample()  # bond dashpots (damping ratio 0.1)
    sim.run(400)
    saved = checkpoint.save(tmp_path / "ck.npz", sim)
    old = old_bond_tables(saved, tmp_path / f"v{version}.npz", version)
    with np.load(old) as z:
        assert "sim/bonds/state" in z.files and "sim/bonds/st" not in z.files
    a, b = checkpoint.load(saved)[0], checkpoint.load(old)[0]
    assert np.abs(a.bonds.state[:, BL.S_FDN]).max() > 0
    assert b.bonds.state.shape == a.bonds.state.shape == (len(a.bonds), BL.NSTATE)
    for name in ("int", "ref", "par"):
        assert np.array_equal(getattr(a.bonds, name), getattr(b.bonds, name)), name
    if version == 3:
        assert (b.bonds.state[:, BL.S_FDN:] == 0).all()
        assert np.array_equal(b.bonds.state[:, :BL.S_FDN], a.bonds.state[:, :BL.S_FDN])
    else:
        assert np.array_equal(b.bonds.state, a.bonds.state)
    a.run(30)
    b.run(30)
    pa, pb = a.particles, b.particles
    for k in ("x", "v", "theta", "omega", "force", "torque"):
        assert np.array_equal(getattr(pa, k), getattr(pb, k)), k
    assert np.array_equal(a.bonds.state, b.bonds.state)  # the dashpot loads caught up
    ea, eb = a.energy(), b.energy()
    changed = {k for k in ea if ea[k] != eb[k]}
    if version == 3:
        assert changed <= {"dissipated_bond_damping", "dissipated", "balance"}
    else:
        assert not changed


def test_bonds_are_saved_as_their_record(tmp_path):
    # format 5: the bonds' record as the run holds it (no second copy, no derived column):
    # int, ref and par in one table, the state column-wise
    from bondem.bonds import layout as BL

    sys.path.insert(0, str(Path(__file__).parent / "bonds"))
    from test_sample import glued_sample

    sim = glued_sample()
    sim.run(50)
    saved = checkpoint.save(tmp_path / "ck.npz", sim)
    with np.load(saved) as z:
        doc = json.loads(z["manifest"].tobytes())
        node = doc["simulation"]["state"]["bonds"]["state"]
        assert set(node) == {"int", "record", "st"}
        assert z[node["int"]["key"]].dtype == np.int32  # format 6 (32 B a bond)
        nb = len(sim.bonds)
        assert z[node["record"]["key"]].shape == (nb, BL.NREF + BL.NPAR)
        assert z[node["st"]["key"]].shape == (BL.NSTATE, nb)
    back = checkpoint.load(saved)[0]
    for name in ("int", "ref", "par", "state"):
        assert np.array_equal(getattr(back.bonds, name), getattr(sim.bonds, name)), name


def test_wrong_format_or_version_gives_a_clear_error(saved, tmp_path):
    def version(v):
        return lambda d: d.update(version=v)

    newer = rewrite(saved, tmp_path / "v7.npz", version(7))
    with pytest.raises(BondemInputError,
                       match=r"format version 7 .*reads versions \(1, 2, 3, 4, 5, 6\).*upgrade"):
        checkpoint.load(newer)
    for bad in (0, "1", None, 1.0):
        with pytest.raises(BondemInputError, match="format version .* not supported"):
            checkpoint.load(rewrite(saved, tmp_path / "v.npz", version(bad)))
    other = rewrite(saved, tmp_path / "f.npz", lambda d: d.update(format="something"))
    with pytest.raises(BondemInputError, match="not a bondem checkpoint .*'something'"):
        checkpoint.load(other)


def test_manifest_cannot_name_arbitrary_classes_or_code(saved, tmp_path):
    def set_class(d):
        d["simulation"]["state"]["particles"]["class"] = "os.system"

    with pytest.raises(BondemInputError, match="class 'os.system' is not allowed"):
        checkpoint.load(rewrite(saved, tmp_path / "c.npz", set_class))

    def set_function(ref):
        def edit(d):
            d["simulation"]["state"]["walls"][3]["state"]["velocity_of_time"] = {
                "$type": "function", "ref": ref}
        return edit

    with pytest.raises(BondemInputError, match="not a Python function"):
        checkpoint.load(rewrite(saved, tmp_path / "f.npz", set_function("os:system")))
    with pytest.raises(BondemInputError, match="no_such_mod:f.*never imports code"):
        checkpoint.load(rewrite(saved, tmp_path / "g.npz", set_function("no_such_mod:f")))

    def unknown_tag(d):
        d["extra"] = {"x": {"$type": "pickle", "data": "..."}}

    with pytest.raises(BondemInputError, match="unknown entry type"):
        checkpoint.load(rewrite(saved, tmp_path / "u.npz", unknown_tag))

    def drop_state(d):
        del d["simulation"]["state"]["_hist"]

    with pytest.raises(BondemInputError, match="lacks the simulation state .*_hist"):
        checkpoint.load(rewrite(saved, tmp_path / "m.npz", drop_state))

    def nan_token(d):
        d["extra"] = {"x": math.nan}  # json.dumps writes NaN: not JSON, refused

    with pytest.raises(BondemInputError, match="corrupt or truncated.*NaN"):
        checkpoint.load(rewrite(saved, tmp_path / "n.npz", nan_token))


def test_bad_arguments(tmp_path, rng):
    sim = luding_box(rng)
    with pytest.raises(BondemInputError, match="expected a bondem.Simulation"):
        checkpoint.save(tmp_path / "a.npz", object())
    with pytest.raises(BondemInputError, match="extra=.*expected a dict"):
        checkpoint.save(tmp_path / "a.npz", sim, extra=[1])
    with pytest.raises(BondemInputError, match=r"extra\['obj'\].*cannot be stored"):
        checkpoint.save(tmp_path / "a.npz", sim, extra={"obj": object()})
    with pytest.raises(BondemInputError, match="dtype object"):
        checkpoint.save(tmp_path / "a.npz", sim, extra={"o": np.array([None])})
    with pytest.raises(BondemInputError, match="subclass"):
        checkpoint.save(tmp_path / "a.npz", sim, extra={"m": np.ma.masked_array([1.0])})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("model", [
    bondem.contact.Linear(kn=1e6, restitution=0.5, rolling_stiffness=1e-6),
    bondem.contact.Hertz(friction=0.3, restitution=0.7, overlap_ratio=0.02),
    bondem.contact.Luding(k1=1e5, k2=5e5, kc=1e4, phi_f=0.05, damping_coefficient=0.1)])
def test_every_contact_model_and_material_round_trips(model, tmp_path):
    sim = bondem.Simulation(contact=model, dt=1e-7, skin=2e-4)
    glass = bondem.Material(density=2500.0, young=7e10, poisson=0.22, friction=0.4,
                            restitution=0.9, name="glass")
    sim.add_particles(x=[[0.0, 0.0], [2.1e-3, 0.0]], radius=1e-3, material=glass,
                      v=[[1.0, 0.0], [-1.0, 0.0]])
    sim.run(500)
    resumed = checkpoint.load(checkpoint.save(tmp_path / "ck.npz", sim))[0]
    assert type(resumed.contact) is type(model) and vars(resumed.contact) == vars(model)
    assert resumed.materials == [glass] and resumed._dt_user == 1e-7
    sim.run(500)
    resumed.run(500)
    assert np.array_equal(snapshot(sim), snapshot(resumed))


def test_format_5_int64_bond_table_is_read_and_continues_bitwise(tmp_path):
    # format 5 held the bonds' integer table in int64, format 6 in int32: the same state
    # written as format 5 loads into the same bonds (int32) and continues bitwise
    sys.path.insert(0, str(Path(__file__).parent / "bonds"))
    from test_sample import glued_sample

    sim = glued_sample()
    sim.run(400)
    saved = checkpoint.save(tmp_path / "ck.npz", sim)

    def int64_table(doc, arrays):
        node = doc["simulation"]["state"]["bonds"]["state"]["int"]
        arrays[node["key"]] = arrays[node["key"]].astype(np.int64)
        node["dtype"] = arrays[node["key"]].dtype.str
        doc["version"] = 5

    old = rewrite(saved, tmp_path / "v5.npz", edit_arrays=int64_table)
    a, b = checkpoint.load(saved)[0], checkpoint.load(old)[0]
    assert b.bonds.int.dtype == np.int32 and np.array_equal(a.bonds.int, b.bonds.int)
    a.run(30)
    b.run(30)
    for k in ("x", "v", "theta", "omega", "force", "torque"):
        assert np.array_equal(getattr(a.particles, k), getattr(b.particles, k)), k
    assert np.array_equal(a.bonds.state, b.bonds.state)
    assert a.energy() == b.energy()
