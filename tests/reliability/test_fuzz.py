"""Bad input, fuzzed: the public API and the scenario loader.

Every property draws a mix of good and bad values (wrong types, NaN, Inf, huge and tiny
numbers, negative or zero sizes, empty or ragged arrays, ids that do not exist) and checks,
against an oracle of what is allowed, that the call either succeeds with a sane result or
raises ``BondemInputError`` whose message names one of the bad parameters; never another
exception, a traceback from a kernel, or a hang.

Behaviours chosen where the API leaves a choice (documented in ``Simulation``):

* coincident centres (closer than 1e-9 of the smaller radius: no contact normal) are refused
  when the state is next used (run, compute_forces, bond) with the two ids;
* a centre on or behind a wall is refused at run start, naming the particle and the wall;
* a huge but finite overlap is left to the contact law (the disks are pushed apart); if the
  run blows up it stops with ``FloatingPointError`` saying so;
* coordinates beyond 1e9 smallest radii are refused (float64 cannot resolve the overlaps
  there, and the cell grid would overflow);
* an exception or a bad value from a wall's velocity function is a ``BondemInputError``
  naming ``Line.velocity`` and the time; a run's ``callback`` is the user's code: its
  exceptions propagate unchanged;
* bond strengths edited in place must stay > 0 (inf: never reached), a skin at least 1e-12
  smallest radii, and the stable time step must be a float64 number > 0 (a stiffness of
  1e308 N/m is refused at run start);
* a scenario is validated strictly: numbers must be numbers (no "0.1" strings, no
  booleans), no NaN or Inf (but ``ultimate = inf``), and a sample estimated to hold more
  than 1e7 disks is refused.

The systems are tiny (1 to 4 disks, a few steps) and only the linear contact law runs: the
file takes about 15 s, 40 s when numba's cache is cold (compilation of the linear kernels).
Hypothesis tries 200 cases per property that runs a simulation, 500 per other property
(times ``BONDEM_FUZZ_SCALE`` from the environment, for a deeper search).
"""

from __future__ import annotations

import json
import math
import numbers
import os
import re
import string

import numba
import numpy as np
import pytest
from hypothesis import HealthCheck, currently_in_test_context, given, settings
from hypothesis import event as _event
from hypothesis import strategies as st

import bondem
from bondem import BondemInputError, bonds
from bondem.contact.model import ContactModel
from bondem.contact.restitution import HERTZ_A_MAX, LINEAR_E_MIN, hertz_damped_collision
from bondem.scenarios import schema
from bondem.walls import Line

SCALE = int(os.environ.get("BONDEM_FUZZ_SCALE", "1"))  # more cases for a deeper search
FAST = settings(max_examples=500 * SCALE, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SIMS = settings(max_examples=200 * SCALE, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

NAN, INF = math.nan, math.inf
HERTZ_E_MIN = float(hertz_damped_collision(HERTZ_A_MAX)[0])
R = 1e-3  # radius of the standard disks [m]


# ------------------------------------------------------------------ value strategies
class Opaque:
    """An object that is no number (and has a readable repr)."""

    def __repr__(self) -> str:
        return "Opaque()"


NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-10**6, 10**6),
    st.sampled_from([0, 0.0, -0.0, 1, 0.5, 1e-300, 5e-324, 1e300, -1e300, 10**400,
                     np.float64(0.25), np.int64(2), np.float32(0.5), np.int32(1)]),
)
GARBAGE = st.one_of(
    st.none(), st.booleans(), st.just(np.True_), st.text(max_size=4), st.just("1.0"),
    st.just(b"1"), st.just(1j), st.just(Opaque()), st.just({}), st.just({"a": 1}),
    st.lists(st.floats(-2, 2), max_size=3), st.just(np.array([1.0, 2.0])),
    st.just(np.array(np.nan)),
)
SCALAR = st.one_of(NUMBERS, GARBAGE)


def event(what: str) -> None:
    """Count an outcome in ``--hypothesis-show-statistics`` (no-op outside hypothesis)."""
    if currently_in_test_context():
        _event(what)


def num(v) -> float | None:
    """The float a proper real number stands for, else None (the oracle's notion)."""
    if isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real):
        return None
    try:
        return float(v)
    except OverflowError:
        return None


def ok_real(v, lo=-INF, hi=INF, lo_open=False, hi_open=False, allow_inf=False) -> bool:
    f = num(v)
    if f is None or math.isnan(f) or (math.isinf(f) and not allow_inf):
        return False
    return (f > lo if lo_open else f >= lo) and (f < hi if hi_open else f <= hi)


def ok_pos(v, zero=False) -> bool:
    return ok_real(v, 0.0, lo_open=not zero)


def ok_int(v, lo=None, hi=None) -> bool:
    if isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Integral):
        return False
    return (lo is None or v >= lo) and (hi is None or v <= hi)


def ok_pair(v) -> bool:
    """(a, b) of finite reals as a list, tuple or (2,) array."""
    if isinstance(v, np.ndarray):
        return v.shape == (2,) and v.dtype.kind in "iuf" and bool(np.isfinite(v).all())
    return isinstance(v, list | tuple) and len(v) == 2 and all(ok_real(c) for c in v)


@st.composite
def _mixed(draw, spec):
    names = [k for k, v in spec.items() if isinstance(v, tuple)]
    corrupt = draw(st.sets(st.sampled_from(names), max_size=2))
    out = {}
    for k, v in spec.items():
        if isinstance(v, tuple):
            v = v[1] if k in corrupt else v[0]
        out[k] = draw(v)  # (hypothesis 6.177 dropped draw's private ``label``)
    return out


def given_mixed(**spec):
    """``given`` for parameters ``name=(good, anything)``: all but at most two parameters
    take good values, the others anything (so that valid calls, single faults and double
    faults are all frequent); a plain strategy is always drawn."""
    def deco(test):
        def run(kw):
            return test(**kw)
        run.__name__, run.__qualname__, run.__doc__ = (test.__name__, test.__qualname__,
                                                       test.__doc__)
        return given(kw=_mixed(spec))(run)
    return deco


def expect(call, bad: list[str]):
    """Run ``call``: with ``bad`` empty it must succeed (its result is returned); otherwise it
    must raise BondemInputError naming one of the ``bad`` parameters (None is returned)."""
    try:
        out = call()
    except BondemInputError as e:
        assert bad, f"valid input refused: {e}"
        assert any(name in str(e) for name in bad), f"{e!s} does not name any of {bad}"
        event("refused")
        return None
    assert not bad, f"invalid {bad} accepted"
    event("accepted")
    return out


def linear(**kw):
    return bondem.contact.Linear(kn=1e5, **kw)


def disks(x, contact=None, radius=R, **kw) -> bondem.Simulation:
    sim = bondem.Simulation(contact=contact or linear(damping_ratio=0.1), **kw)
    sim.add_particles(x=np.asarray(x, float), radius=radius, density=2500.0)
    return sim


def row(n=3):
    """n touching disks along x (centres 2R apart), lifted above y = 0."""
    return [[2 * R * k, 2 * R] for k in range(n)]


def sane(sim):
    p = sim.particles
    for a in (p.x, p.v, p.theta, p.omega, p.force, p.torque):
        assert np.isfinite(a).all()


def run_outcome(sim, steps=5):
    """A run that does not succeed must stop with a clear error: a BondemInputError (refused
    at run start) or a FloatingPointError saying that it blew up. Returns the error or None."""
    try:
        sim.run(steps)
    except BondemInputError as e:
        event("run refused")
        return e
    except FloatingPointError as e:
        assert "blew up" in str(e), e
        event("run blew up")
        return e
    sane(sim)
    event("run done")
    return None


# ------------------------------------------------------------------ Simulation(...)
NTHREADS = numba.config.NUMBA_NUM_THREADS


@FAST
@given_mixed(
    contact=(st.builds(linear), st.sampled_from(["linear", None, Opaque(), linear()])),
    gravity=(st.tuples(st.floats(-20, 20), st.floats(-20, 20)),
             st.one_of(st.tuples(NUMBERS, NUMBERS), st.lists(NUMBERS, max_size=3), GARBAGE)),
    thickness=(st.floats(1e-3, 10), SCALAR), dt=(st.none() | st.floats(1e-9, 1e-5), SCALAR),
    skin=(st.none() | st.floats(1e-5, 1e-3), SCALAR), local_damping=(st.floats(0, 0.9), SCALAR),
    safety=(st.floats(0.01, 1.0), SCALAR),
    threads=(st.none() | st.integers(1, NTHREADS),
             st.one_of(st.integers(-2, NTHREADS + 2), GARBAGE, st.just(1.0))))
def test_simulation_constructor(contact, gravity, thickness, dt, skin, local_damping, safety,
                                threads):
    kw = dict(contact=contact, gravity=gravity, thickness=thickness, dt=dt, skin=skin,
              local_damping=local_damping, safety=safety, threads=threads)
    bad = [k for k, good in [
        ("contact", isinstance(contact, ContactModel)),
        ("gravity", ok_pair(gravity)),
        ("thickness", ok_pos(thickness)),
        ("dt", dt is None or ok_pos(dt)),
        ("skin", skin is None or ok_pos(skin)),
        ("local_damping", ok_real(local_damping, 0.0, 1.0, hi_open=True)),
        ("safety", ok_real(safety, 0.0, 1.0, lo_open=True)),
        ("threads", threads is None or ok_int(threads, 1, numba.config.NUMBA_NUM_THREADS)),
    ] if not good]
    sim = expect(lambda: bondem.Simulation(**kw), bad)
    if sim is not None:
        assert sim.thickness == float(thickness) > 0
        assert sim.gravity.shape == (2,) and np.isfinite(sim.gravity).all()
        assert 0 <= sim.local_damping < 1 and 0 < sim.safety <= 1


# ------------------------------------------------------------------ add_particles
COORD = st.one_of(st.floats(-0.02, 0.02), st.sampled_from([0.0, 1e-3, NAN, INF, -INF, 1e300,
                                                           -1e20, 1e10, 5e-324]),
                  st.just("1"), st.none(), st.booleans())
RADIUS = st.one_of(st.floats(1e-4, 3e-3),
                   st.sampled_from([0.0, -1e-3, NAN, INF, 1e200, 1e-200, "1e-3", None, True]))


def per_particle_ok(v, n, check=None) -> bool:
    """A finite number, or n of them (``check``: the test of each, default ok_real)."""
    check = check or ok_real
    if isinstance(v, list | np.ndarray) and np.ndim(v) == 1:
        return n is not None and len(v) == n and all(check(c) for c in v)
    return check(v)


def x_ok(x) -> bool:
    return (isinstance(x, list) and len(x) > 0
            and all(isinstance(r, list) and len(r) == 2 and all(ok_real(c) for c in r)
                    for r in x))


GOOD_COORD = st.floats(-0.02, 0.02) | st.sampled_from([0.0, 1e-3])


@SIMS
@given_mixed(
    x=(st.lists(st.lists(GOOD_COORD, min_size=2, max_size=2), min_size=1, max_size=4),
       st.one_of(st.lists(st.lists(COORD, min_size=2, max_size=2), min_size=0, max_size=4),
                 st.lists(st.lists(COORD, min_size=1, max_size=3), min_size=1, max_size=3),
                 st.lists(COORD, max_size=2), GARBAGE)),
    radius=(st.floats(5e-4, 3e-3), st.one_of(RADIUS, st.lists(RADIUS, min_size=0, max_size=5))),
    density=(st.floats(100.0, 1e4), SCALAR),
    v=(st.none() | st.tuples(st.floats(-1, 1), st.floats(-1, 1)), GARBAGE),
    omega=(st.none() | st.floats(-10, 10), GARBAGE), data=st.data())
def test_add_particles(x, radius, density, v, omega, data):
    sim = bondem.Simulation(contact=linear(damping_ratio=0.1))
    bad = []
    good_x = x_ok(x)
    n = len(x) if good_x else None
    if not good_x:
        bad.append("x")
    if isinstance(radius, list):
        good_r = (n is not None and len(radius) == n
                  and all(ok_real(r, 0.0, lo_open=True) for r in radius))
    else:
        good_r = ok_real(radius, 0.0, lo_open=True)
    if good_r and n:
        r = np.broadcast_to(np.asarray(radius, float), (n,))
        if per_particle_ok(density, n, ok_pos):  # mass, inertia: finite and > 0 in float64
            each = np.ndim(density) == 1 and isinstance(density, list | np.ndarray)
            dens = np.array([num(c) for c in density]) if each else num(density)
            with np.errstate(over="ignore", under="ignore"):
                mass = dens * math.pi * r**2
                inertia = 0.5 * mass * r**2
            good_r = bool(np.all(np.isfinite(mass) & (mass > 0) & np.isfinite(inertia)
                                 & (inertia > 0)))
        if good_x and good_r and np.abs(np.asarray(x, float)).max() > 1e9 * r.min():
            bad.append("x")  # too far for float64 to resolve the radii
    if not good_r:
        bad.append("radius")
    if not per_particle_ok(density, n, ok_pos):  # a scalar or one per particle
        bad.append("density")
    if v is not None and not ok_pair(v):
        bad.append("v")
    if omega is not None and not per_particle_ok(omega, n):
        bad.append("omega")
    ids = expect(lambda: sim.add_particles(x=x, radius=radius, density=density, v=v,
                                           omega=omega), bad)
    if ids is None:
        assert sim.particles.n == 0 and not sim.materials  # a refused call changes nothing
        return
    p = sim.particles
    np.testing.assert_array_equal(ids, np.arange(len(x)))
    assert (p.mass > 0).all() and np.isfinite(p.mass).all() and (p.inertia > 0).all()
    np.testing.assert_array_equal(p.x, np.asarray(x, float))
    # the first run: a duplicate (coincident centres) is refused, anything else runs or
    # stops with a blow-up message
    xy = p.x.copy()
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).T)
    rr = np.minimum(p.radius[:, None], p.radius[None, :])
    coincident = bool(np.any((d <= 1e-9 * rr)[np.triu_indices(len(xy), 1)]))
    err = run_outcome(sim, data.draw(st.integers(0, 5), label="steps"))
    if coincident:
        assert isinstance(err, BondemInputError) and "coincident" in str(err), err
    else:
        assert not isinstance(err, BondemInputError), err


def test_empty_and_duplicate_particle_sets():
    sim = bondem.Simulation(contact=linear())
    for empty in ([], np.zeros((0, 2))):
        with pytest.raises(BondemInputError, match="x"):
            sim.add_particles(x=empty, radius=R, density=2500.0)
    with pytest.raises(BondemInputError, match="no particles"):
        sim.run(1)
    with pytest.raises(BondemInputError, match="no particles"):
        sim.compute_forces()
    assert len(sim.bond_touching(bonds.BondModel(bonds.LinearElastic(1e5, 1e5, 1.0),
                                                 bonds.TensionOnly(1.0)))) == 0
    # the same disk added twice: refused with both ids when the state is used
    sim.add_particles(x=[[0.0, 0.0]], radius=R, density=2500.0)
    sim.add_particles(x=[[0.0, 0.0]], radius=R, density=2500.0)
    for use in (sim.run, lambda _: sim.compute_forces(),
                lambda _: sim.bond([[0, 1]], bonds.BondModel(
                    bonds.LinearElastic(1e5, 1e5, 1.0), bonds.TensionOnly(1.0)))):
        with pytest.raises(BondemInputError, match=r"particles 0 and 1 have coincident"):
            use(1)
    assert len(sim.bonds) == 0


@pytest.mark.parametrize("x1", [[1e20, 0.0], [1e300, 0.0], [-1.7e308, 1.7e308]])
def test_huge_coordinates_are_refused_before_any_kernel(x1):
    # used to overflow the cell grid: a segmentation fault
    sim = disks([[0.0, 0.0], [3 * R, 0.0]])
    sim.particles.x[1] = x1
    with pytest.raises(BondemInputError, match=r"particles\.x\[1, \d\]=.*within"):
        sim.run(1)
    with pytest.raises(BondemInputError, match=r"x\[0, 0\]=.*within"):
        sim.add_particles(x=[x1], radius=R, density=2500.0)


# ------------------------------------------------------------------ state edited in place
@SIMS
@given(name=st.sampled_from(["x", "v", "ext_force", "theta", "omega", "ext_torque", "radius",
                             "mass", "inertia"]),
       k=st.integers(0, 2),
       value=st.sampled_from([NAN, INF, -INF, 0.0, -1.0, 1e300, 1e-300, 0.5e-3]))
def test_state_edited_between_runs(name, k, value):
    sim = disks(row(3))
    sim.run(2)
    a = getattr(sim.particles, name)
    if a.ndim == 2:
        a[k, 1] = value
    else:
        a[k] = value
    positive_only = name in ("radius", "mass", "inertia")
    bad = [f"particles.{name}"] if not math.isfinite(value) or (
        positive_only and value <= 0) else []
    if name == "x" and abs(value) > 1e9 * R:
        bad.append("particles.x")
    if name == "radius" and 0 < value and abs(sim.particles.x).max() > 1e9 * value:
        bad.append("particles.x")  # coordinates beyond 1e9 smallest radii
    # extreme sizes or masses may also leave no representable stable time step
    may = ["dt="] if positive_only and value in (1e300, 1e-300) else []
    try:
        sim.run(3)
    except BondemInputError as e:
        assert bad or may, e
        assert any(b in str(e) for b in bad + may), e
        return
    except FloatingPointError as e:  # e.g. a tiny mass launched by a contact
        assert "blew up" in str(e) and not bad, e
        return
    assert not bad, f"particles.{name}[{k}] = {value} accepted"
    sane(sim)


# ------------------------------------------------------------------ walls
def _vel_ok(t):
    return (0.0, -0.01)


def _vel_nan(t):
    return (NAN, 0.0)


def _vel_raises(t):
    raise RuntimeError("no velocity today")


def _vel_three(t):
    return (0.0, 0.0, 0.0)


def _vel_text(t):
    return "up"


def _vel_none(t):
    return None


def _vel_bools(t):
    return (True, False)


def _vel_array(t):
    return np.array([0.0, 0.001])


def _vel_late_nan(t):
    return (0.0, 0.0) if t < 1e-5 else (0.0, INF)


GOOD_FUNCTIONS = (_vel_ok, _vel_array)
BAD_FUNCTIONS = (_vel_nan, _vel_raises, _vel_three, _vel_text, _vel_none, _vel_bools)
WALL_NUM = st.one_of(st.floats(-1e-2, 1e-2), st.sampled_from([0.0, NAN, INF, 1e308, 5e-324,
                                                              -1e308, 1e300]))


SMALL = st.floats(-1e-2, 1e-2)


@SIMS
@given_mixed(
    point=(st.tuples(SMALL, SMALL), st.tuples(WALL_NUM, WALL_NUM) | GARBAGE),
    normal=(st.tuples(SMALL, SMALL).filter(lambda n: n != (0.0, 0.0)),
            st.tuples(WALL_NUM, WALL_NUM) | GARBAGE),
    velocity=(st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1))
              | st.sampled_from(GOOD_FUNCTIONS),
              st.one_of(st.tuples(WALL_NUM, WALL_NUM), st.sampled_from(BAD_FUNCTIONS),
                        GARBAGE)),
    material=(st.sampled_from([None, bondem.Material(friction=0.2)]), st.just("steel")))
def test_walls(point, normal, velocity, material):
    bad = []
    if not ok_pair(point):
        bad.append("Line.point")
    if not ok_pair(normal) or not np.any(np.asarray(normal, float) != 0):
        bad.append("Line.normal")
    if any(velocity is f for f in BAD_FUNCTIONS) or (not callable(velocity)
                                                      and not ok_pair(velocity)):
        bad.append("Line.velocity")
    if material == "steel":
        bad.append("Line.material")
    sim = disks([[0.0, 2 * R], [3 * R, 2 * R]])

    def make():
        sim.add_wall(Line(point=point, normal=normal, velocity=velocity, material=material))
        return sim.walls[-1]

    wall = expect(make, bad)
    if wall is None:
        assert not sim.walls
        return
    assert abs(float(np.hypot(*wall.normal)) - 1.0) < 1e-15
    # a centre on or behind the wall is refused at run start, naming both
    dist = (sim.particles.x - wall.point) @ wall.normal
    err = run_outcome(sim, 4)
    if (dist <= 0).any():
        assert isinstance(err, BondemInputError), err
        assert re.search(r"particle \d is on or behind wall 0", str(err)), err
    else:
        assert not isinstance(err, BondemInputError), err


def test_wall_velocity_function_failing_mid_run_is_named():
    sim = disks([[0.0, 2 * R]], dt=1e-6)
    sim.add_wall(Line(point=(0.0, 0.0), normal=(0.0, 1.0), velocity=_vel_late_nan))
    with pytest.raises(BondemInputError, match=r"Line.velocity.*returned \(0.0, inf\) at t="):
        sim.run(50)


def test_state_stays_in_id_order_after_a_failing_velocity_function():
    # the arrays are in the neighbour list's cell order during a run
    sim = disks([[5 * R, 2 * R], [R, 2 * R], [3 * R, 2 * R]], dt=1e-6)
    sim.add_wall(Line(point=(0.0, 0.0), normal=(0.0, 1.0), velocity=_vel_late_nan))
    with pytest.raises(BondemInputError):
        sim.run(50)
    np.testing.assert_array_equal(sim.particles.id, np.arange(3))
    np.testing.assert_array_equal(sim.particles.x[:, 0], [5 * R, R, 3 * R])
    sim.walls[0].set_velocity((0.0, 0.0))
    sim.run(5)  # and the simulation goes on
    sane(sim)


def test_wall_added_twice_and_normals_at_the_float_limits():
    sim = disks([[0.0, 2 * R]])
    w = Line(point=(0, 0), normal=(0, 1))
    sim.add_wall(w)
    with pytest.raises(BondemInputError, match="already sim.walls"):
        sim.add_wall(w)
    # used to give (0, 0) (hypot overflows) and (1, 1) (hypot underflows)
    for n in [(1e308, 1e308), (5e-324, 5e-324), (-1e308, 1e308), (1.5e308, 5e-324)]:
        u = Line(normal=n).normal
        want = np.array(n) / max(abs(c) for c in n)
        np.testing.assert_allclose(u, want / np.hypot(*want), rtol=1e-15, atol=0)


# ------------------------------------------------------------------ contact models
POS = st.floats(1e-3, 1e8)
FRAC = st.floats(0.0, 0.99)


@FAST
@given_mixed(kn=(POS, SCALAR), kt=(st.none() | POS, SCALAR), friction=(st.none() | FRAC, SCALAR),
             damping=st.sampled_from([None, "damping_ratio", "restitution",
                                      "damping_coefficient", "two"]),
             dvalue=(st.floats(0.2, 0.99), SCALAR), rolling_stiffness=(FRAC, SCALAR),
             rolling_friction=(FRAC, SCALAR))
def test_linear_contact_parameters(kn, kt, friction, damping, dvalue, rolling_stiffness,
                                   rolling_friction):
    kw = dict(kn=kn, kt=kt, friction=friction, rolling_stiffness=rolling_stiffness,
              rolling_friction=rolling_friction)
    bad = [k for k, good in [("kn", ok_pos(kn)), ("kt", kt is None or ok_pos(kt, True)),
                             ("friction", friction is None or ok_pos(friction, True)),
                             ("rolling_stiffness", ok_pos(rolling_stiffness, True)),
                             ("rolling_friction", ok_pos(rolling_friction, True))] if not good]
    if damping == "two":
        kw.update(damping_ratio=0.1, restitution=0.5)
        bad += ["damping_ratio", "restitution"]
    elif damping is not None and dvalue is not None:  # (None: not given)
        kw[damping] = dvalue
        good = {"damping_ratio": ok_real(dvalue, 0.0, 0.999),
                "restitution": ok_real(dvalue, LINEAR_E_MIN, 1.0),
                "damping_coefficient": ok_pos(dvalue, True)}[damping]
        if not good:
            bad.append(damping)
    model = expect(lambda: bondem.contact.Linear(**kw), bad)
    if model is not None:
        coef = model.table([bondem.Material()])
        assert np.isfinite(coef).all() and (coef >= 0).all()


@FAST
@given_mixed(young=(st.none() | POS, SCALAR), poisson=(st.none() | st.floats(-0.9, 0.49), SCALAR),
             restitution=(st.none() | st.sampled_from([0.5, 1.0]), SCALAR),
             overlap_ratio=(st.floats(1e-4, 1.0), SCALAR))
def test_hertz_contact_parameters(young, poisson, restitution, overlap_ratio):
    bad = [k for k, good in [("young", young is None or ok_pos(young)),
                             ("poisson", poisson is None
                              or ok_real(poisson, -1.0, 0.5, True, True)),
                             ("restitution", restitution is None
                              or ok_real(restitution, HERTZ_E_MIN, 1.0)),
                             ("overlap_ratio", ok_real(overlap_ratio, 1e-6, 1.0))] if not good]
    model = expect(lambda: bondem.contact.Hertz(young=young, poisson=poisson,
                                                restitution=restitution,
                                                overlap_ratio=overlap_ratio), bad)
    if model is not None and young is not None and poisson is not None \
            and restitution is None:  # (a restitution costs a bisection on an ODE: 0.3 s)
        coef = model.table([bondem.Material()])
        assert np.isfinite(coef).all()


@FAST
@given_mixed(k1=(st.floats(1.0, 1e4), SCALAR), k2=(st.floats(1e4, 1e6), SCALAR),
             kc=(st.floats(0, 1e4), SCALAR), phi_f=(st.none() | FRAC.filter(bool), SCALAR),
             kt=(st.none() | POS, SCALAR), damping_ratio=(st.none() | FRAC, SCALAR),
             damping_coefficient=(st.none(), SCALAR))
def test_luding_contact_parameters(k1, k2, kc, phi_f, kt, damping_ratio, damping_coefficient):
    bad = [k for k, good in [("k1", ok_pos(k1)), ("k2", ok_pos(k2)), ("kc", ok_pos(kc, True)),
                             ("phi_f", phi_f is None or ok_pos(phi_f)),
                             ("kt", kt is None or ok_pos(kt, True)),
                             ("damping_ratio", damping_ratio is None
                              or ok_real(damping_ratio, 0.0, 0.999)),
                             ("damping_coefficient", damping_coefficient is None
                              or ok_pos(damping_coefficient, True))] if not good]
    if ok_pos(k1) and ok_pos(k2) and num(k1) > num(k2):
        bad.append("k2")
    if damping_ratio is not None and damping_coefficient is not None:
        bad += ["damping_ratio", "damping_coefficient"]
    model = expect(lambda: bondem.contact.Luding(
        k1=k1, k2=k2, kc=kc, phi_f=phi_f, kt=kt, damping_ratio=damping_ratio,
        damping_coefficient=damping_coefficient), bad)
    if model is not None:
        assert 0 < model.k1 <= model.k2 and np.isfinite(model.table([bondem.Material()])).all()


@FAST
@given_mixed(density=(POS, SCALAR), young=(st.none() | POS, SCALAR),
             poisson=(st.none() | st.floats(-0.9, 0.49), SCALAR),
             friction=(st.none() | FRAC, SCALAR), restitution=(st.none() | FRAC, SCALAR),
             name=(st.text(max_size=3), st.integers(0, 3) | st.none()))
def test_material_parameters(density, young, poisson, friction, restitution, name):
    bad = [k for k, good in [("density", ok_pos(density)),
                             ("young", young is None or ok_pos(young)),
                             ("poisson", poisson is None
                              or ok_real(poisson, -1.0, 0.5, True, True)),
                             ("friction", friction is None or ok_pos(friction, True)),
                             ("restitution", restitution is None
                              or ok_real(restitution, 0.0, 1.0)),
                             ("name", isinstance(name, str))] if not good]
    expect(lambda: bondem.Material(density=density, young=young, poisson=poisson,
                                   friction=friction, restitution=restitution, name=name), bad)


def test_material_restitution_outside_the_dashpot_range_is_named():
    # used to be a plain ValueError from deep inside the first run
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e5))
    sim.add_particles(x=[[0.0, 0.0]], radius=R, material=bondem.Material(restitution=0.05,
                                                                          name="sand"))
    with pytest.raises(BondemInputError, match=r"Material\('sand'\).restitution=0.05"):
        sim.run(1)
    with pytest.raises(BondemInputError, match=r"restitution=0.01: the Hertz"):
        bondem.contact.Hertz(young=1e9, poisson=0.3, restitution=0.01)


# ------------------------------------------------------------------ bond models
STRENGTH = st.one_of(SCALAR, st.just(INF), st.just(-INF))


def ok_strength(v):
    return ok_real(v, 0.0, lo_open=True, allow_inf=True)


GOOD_STRENGTH = st.floats(0.1, 1e3) | st.just(INF)


@FAST
@given_mixed(
    kn=(POS, SCALAR), kt=(st.floats(0.0, 0.5), SCALAR), kr=(st.floats(0.1, 2.0), SCALAR),
    zeta=(st.floats(0.0, 1.0), SCALAR), binder=st.booleans(),
    crit=st.sampled_from(["TensionOnly", "Thresholds", "Elliptic", "Paraboloid"]),
    s=(st.tuples(*[GOOD_STRENGTH] * 4), st.tuples(*[STRENGTH] * 4)),
    inelastic=(st.one_of(st.none(),
                         st.tuples(st.just("damage"), st.floats(1.0, 5.0),
                                   st.sampled_from(["linear", "exponential"])),
                         st.tuples(st.just("plasticity"), st.floats(0.0, 5.0), GOOD_STRENGTH)),
               st.one_of(st.tuples(st.just("damage"), SCALAR,
                                   st.sampled_from(["linear", "exponential", "cubic", 3, None])),
                         st.tuples(st.just("plasticity"), SCALAR, STRENGTH),
                         st.just(("both",)), st.just(("garbage",)))),
    rebond=(st.booleans() | st.just(np.False_), st.sampled_from([0, 1, "no", None])))
def test_bond_model_parameters(kn, kt, kr, zeta, binder, crit, s, inelastic, rebond):
    bad = []
    if binder:  # from_binder(young=kn, poisson=kt, width_ratio=kr, thickness=1.0)
        call_law = lambda: bonds.LinearElastic.from_binder(kn, kt, kr, 1.0, zeta)  # noqa: E731
        bad += [k for k, good in [("young", ok_pos(kn)), ("poisson", ok_real(kt, 0.0, 0.5)),
                                  ("width_ratio", ok_pos(kr)),
                                  ("damping_ratio", ok_real(zeta, 0.0, 1.0))] if not good]
    else:
        call_law = lambda: bonds.LinearElastic(kn, kt, kr, zeta)  # noqa: E731
        bad += [k for k, good in [("kn", ok_pos(kn)), ("kt", ok_pos(kt, True)),
                                  ("kr", ok_pos(kr, True)),
                                  ("damping_ratio", ok_real(zeta, 0.0, 1.0))] if not good]
    names = {"TensionOnly": ("fn_c",), "Paraboloid": ("fn_c", "ft_c", "m_c")}.get(
        crit, ("fn_c", "fc_c", "ft_c", "m_c"))
    ckw = dict(zip(names, s, strict=False))
    bad += [k for k, v in ckw.items() if not ok_strength(v)]
    extra = {}
    if inelastic is not None:
        kind = inelastic[0]
        if kind == "damage":
            extra["damage"] = lambda: bonds.Damage(inelastic[1], inelastic[2])
            if not ok_real(inelastic[1], 1.0):
                bad.append("softening_ratio")
            if inelastic[2] not in ("linear", "exponential"):
                bad.append("law")
        elif kind == "plasticity":
            extra["plasticity"] = lambda: bonds.Plasticity(inelastic[1], inelastic[2])
            if not ok_pos(inelastic[1], True):
                bad.append("hardening")
            if not ok_real(inelastic[2], 0.0, allow_inf=True):
                bad.append("ultimate")
        elif kind == "both":
            extra = {"damage": lambda: bonds.Damage(2.0), "plasticity": bonds.Plasticity}
            bad += ["damage=", "plasticity="]
        else:
            extra["damage"] = lambda: "a lot"
            bad.append("damage=")
    if not isinstance(rebond, bool | np.bool_):
        bad.append("rebond")

    def build():
        law = call_law()
        criterion = getattr(bonds, crit)(**ckw)
        parts = {k: f() for k, f in extra.items()}
        return bonds.BondModel(law, criterion, rebond=rebond, **parts)

    model = expect(build, bad)
    if model is not None:
        sim = disks(row(2))
        with np.errstate(over="ignore"):
            k = model.law.stiffness(np.array([R]), np.array([R]))
        finite = all(np.isfinite(a).all() and (a >= 0).all() for a in k)  # binder overflow
        got = expect(lambda: sim.bond([[0, 1]], model), [] if finite else ["model.law"])
        if got is not None:  # stiffnesses beyond float64's time step are refused at run
            err = run_outcome(sim, 2)
            assert err is None or "dt=" in str(err) or "blew up" in str(err), err


MODEL = bonds.BondModel(bonds.LinearElastic(1e5, 5e4, 1e-2, 0.1), bonds.Paraboloid(1.0, 1.0, 1e-3))
ID = st.one_of(st.integers(0, 3), st.sampled_from([-1, 4, 2**62, 1.0, True, None, "0",
                                                   np.int64(1), np.uint8(2)]))


def ok_id(v, n=4):
    return ok_int(v, 0, n - 1)


@SIMS
@given_mixed(
    first=(st.lists(st.lists(st.integers(0, 3), min_size=2, max_size=2), max_size=4),
           st.one_of(st.lists(st.lists(ID, min_size=2, max_size=2), max_size=4),
                     st.lists(st.lists(ID, min_size=1, max_size=3), min_size=1, max_size=3),
                     st.lists(ID, max_size=3), GARBAGE)),
    second=st.none() | st.lists(st.lists(st.integers(0, 3), min_size=2, max_size=2),
                                min_size=1, max_size=2),
    model=(st.just(MODEL), st.sampled_from([None, "glue"])))
def test_bond_pairs(first, second, model):
    sim = disks(row(4))
    done = []
    for pairs in (first, second):
        if pairs is None:
            continue
        bad = []
        if not isinstance(model, bonds.BondModel):
            bad.append("model")
        shaped = isinstance(pairs, list) and all(isinstance(p, list) for p in pairs)
        # (not ``pairs == [[]]``: with a NumPy integer inside, that compares it with a list)
        empty = isinstance(pairs, list) and (
            len(pairs) == 0 or (len(pairs) == 1 and isinstance(pairs[0], list) and not pairs[0]))
        if not empty:
            if not (shaped and all(len(p) == 2 for p in pairs)
                    or (isinstance(pairs, list) and len(pairs) == 2
                        and all(ok_id(v) for v in pairs))):
                bad.append("pairs")
            else:
                rows = pairs if shaped else [pairs]
                if not all(ok_id(v) for p in rows for v in p):
                    bad.append("pairs")
                else:
                    keys = [tuple(sorted(map(int, p))) for p in rows]
                    if (any(a == b for a, b in keys) or len(set(keys)) < len(keys)
                            or set(keys) & set(done)):
                        bad.append("pairs")
        n_before = len(sim.bonds)
        got = expect(lambda pairs=pairs: sim.bond(pairs, model), bad)
        if got is None:
            assert len(sim.bonds) == n_before
            continue
        rows = [] if empty else (pairs if shaped else [pairs])
        np.testing.assert_array_equal(got, np.arange(n_before, n_before + len(rows)))
        done += [tuple(sorted(map(int, p))) for p in rows]
    if len(sim.bonds):
        assert run_outcome(sim, 3) is None
        assert sim.bonds.intact.all()


@SIMS
@given(b=st.integers(0, 1), c=st.integers(0, 3),
       value=st.sampled_from([0.0, -0.0, -1.0, NAN, -INF, INF, 5e-324, 1e300, 0.5]))
def test_bond_strengths_edited_between_runs(b, c, value):
    # a zero strength used to raise ZeroDivisionError from inside the bond kernel
    sim = disks(row(3))
    sim.bond([[0, 1], [1, 2]], bonds.BondModel(bonds.LinearElastic(1e5, 5e4, 1e-2),
                                               bonds.Thresholds(1.0, 1.0, 1.0, 1e-3)))
    sim.bonds.strength[b, c] = value
    err = run_outcome(sim, 3)
    if not value > 0:
        assert isinstance(err, BondemInputError), err
        assert f"bonds.strength[{b}, {c}]" in str(err) and ("fn_c", "fc_c", "ft_c",
                                                             "m_c")[c] in str(err)
    else:
        assert err is None, err


def test_binder_stiffness_beyond_float64_is_refused_by_bond():
    sim = disks(row(2))
    model = bonds.BondModel(bonds.LinearElastic.from_binder(young=1e300, width_ratio=1e10),
                            bonds.TensionOnly(1.0))
    with pytest.raises(BondemInputError, match=r"model.law: bond kn=inf"):
        sim.bond([[0, 1]], model)
    assert len(sim.bonds) == 0


@pytest.mark.parametrize("skin,ok", [(1e-300, False), (1e-20, False), (1e-9 * R, True),
                                     (1e300, True)])
def test_extreme_skins(skin, ok):
    # a skin whose square underflows used to trip the blow-up detector at step 0
    sim = disks(row(3), skin=skin)
    err = run_outcome(sim, 3)
    if ok:
        assert err is None, err
    else:
        assert isinstance(err, BondemInputError) and "skin=" in str(err), err


# ------------------------------------------------------------------ prescribe / fix / release
IDS = st.one_of(st.lists(ID, max_size=3), ID, st.just(np.array([0, 2])),
                st.just(np.array([True, False])), st.just([[0, 1]]), GARBAGE)


def ids_ok(ids) -> bool:
    if isinstance(ids, np.ndarray):
        return ids.dtype.kind in "iu" and bool(((ids >= 0) & (ids < 3)).all())
    if isinstance(ids, list):
        flat = [v for r in ids for v in (r if isinstance(r, list) else [r])]
        return all(ok_id(v, 3) for v in flat)
    return ok_id(ids, 3)


@SIMS
@given_mixed(op=st.sampled_from(["prescribe", "fix", "release"]),
             ids=(st.lists(st.integers(0, 2), max_size=3) | st.integers(0, 2), IDS),
             velocity=(st.none() | st.tuples(st.none() | st.floats(-1, 1),
                                             st.none() | st.floats(-1, 1)),
                       st.one_of(st.tuples(SCALAR, SCALAR),
                                 st.lists(st.floats(-1, 1), max_size=3), GARBAGE)),
             omega=(st.none() | st.floats(-5, 5), SCALAR))
def test_prescribe_fix_release(op, ids, velocity, omega):
    sim = disks(row(3))
    bad = [] if ids_ok(ids) else ["ids"]
    if op == "prescribe":
        if velocity is not None:
            try:
                pair = (isinstance(velocity, list | tuple | np.ndarray)
                        and np.ndim(velocity) == 1 and len(velocity) == 2)
            except ValueError:  # ragged
                pair = False
            if not pair:
                bad.append("velocity")
            elif not all(c is None or ok_real(c) for c in velocity):
                bad.append("velocity")
        if omega is not None and not ok_real(omega):
            bad.append("omega")
        call = lambda: sim.prescribe(ids, velocity=velocity, omega=omega)  # noqa: E731
    else:
        call = lambda: getattr(sim, op)(ids)  # noqa: E731
    before = sim.particles.dof.copy()
    expect(lambda: call() or True, bad)
    p = sim.particles
    if bad:
        np.testing.assert_array_equal(p.dof, before)  # nothing changed
        return
    sel = np.zeros(3, bool)
    sel[np.asarray(ids, np.int64).ravel()] = True
    if op == "release":
        assert (p.dof[sel] == 0).all()
    elif op == "fix":
        assert (p.dof[sel] == 7).all() and (p.v[sel] == 0).all()
    err = run_outcome(sim, 3)
    assert not isinstance(err, BondemInputError), err
    if err is not None:  # a huge prescribed velocity: the blow-up detection stopped the run
        return
    if op == "prescribe" and velocity is not None:
        for c in (0, 1):
            if velocity[c] is not None:
                assert np.all(p.v[sel, c] == float(velocity[c]))
    if op == "prescribe" and omega is not None:
        assert np.all(p.omega[sel] == float(omega))


# ------------------------------------------------------------------ run arguments
def _callback(sim):
    sim.calls.append(sim.step)


@SIMS
@given_mixed(steps=(st.integers(0, 12) | st.just(np.int64(4)),
                    st.sampled_from([-1, 1.5, 2.0, "3", True, None, np.float64(2)])),
             every=(st.none() | st.integers(1, 5) | st.just(np.int64(3)),
                    st.sampled_from([0, -1, 1.0, True, "2"])),
             callback=(st.sampled_from([None, _callback]), st.sampled_from([5, "print"])))
def test_run_arguments(steps, every, callback):
    sim = disks(row(2))
    sim.calls = []
    bad = [k for k, good in [("steps", ok_int(steps, 0)),
                             ("every", every is None or ok_int(every, 1)),
                             ("callback", callback is None or callable(callback))] if not good]
    if expect(lambda: sim.run(steps, callback=callback, every=every) or True, bad) is None:
        assert sim.step == 0
        return
    assert sim.step == steps and type(sim.step) is int
    if callback is not None:
        k = every or steps or 1
        assert len(sim.calls) == (math.ceil(steps / k) if steps else 0)
    sane(sim)


def test_callback_exceptions_propagate_and_leave_the_state_usable():
    sim = disks(row(3))

    def boom(s):
        raise KeyError("the user's own error")

    with pytest.raises(KeyError, match="own error"):
        sim.run(4, callback=boom, every=2)
    assert sim.step == 2
    np.testing.assert_array_equal(sim.particles.id, np.arange(3))
    sim.run(2)
    assert sim.step == 4


# ------------------------------------------------------------------ geometry at run start
@SIMS
@given(angle=st.floats(0, 2 * math.pi), offset=st.floats(-3 * R, 3 * R),
       gap=st.floats(-2 * R, 2 * R))
def test_particles_behind_walls(angle, offset, gap):
    sim = disks([[0.0, 0.0], [2 * R + abs(gap), 0.0]])
    normal = (math.cos(angle), math.sin(angle))
    sim.add_wall(Line(point=(offset * normal[0], offset * normal[1]), normal=normal))
    w = sim.walls[0]
    dist = (sim.particles.x - w.point) @ w.normal
    err = run_outcome(sim, 5)
    if (dist <= 0).any():
        k = int(np.argmax(dist <= 0))
        assert isinstance(err, BondemInputError), err
        assert f"particle {k} is on or behind wall 0" in str(err)
    else:
        assert err is None or isinstance(err, FloatingPointError), err


@SIMS
@given(frac=st.one_of(st.floats(0.0, 1.0), st.sampled_from([0.0, 5e-324, 1e-300, 1e-200,
                                                             1e-12, 1e-10, 1e-9, 1e-6])),
       angle=st.floats(0, 2 * math.pi), r2=st.floats(0.2 * R, 5 * R),
       damping=st.sampled_from([0.0, 0.05, 0.7]), x0=st.sampled_from([0.0, 1e-3, 123.456]))
def test_huge_initial_overlaps(frac, angle, r2, damping, x0):
    # the linear law only: Hertz and Luding would each add ~15 s of compilation on a cold
    # numba cache; their force is as finite as the linear one for any overlap < R1 + R2
    contact = linear(damping_ratio=damping)
    d = frac * (R + r2)
    x = [[x0, 0.0], [x0 + d * math.cos(angle), d * math.sin(angle)]]
    sim = bondem.Simulation(contact=contact)
    sim.add_particles(x=x, radius=[R, r2], density=2500.0)
    dd = float(np.hypot(*(sim.particles.x[1] - sim.particles.x[0])))
    err = run_outcome(sim, 10)
    if dd <= 1e-9 * min(R, r2):
        assert isinstance(err, BondemInputError) and "coincident" in str(err), err
    else:
        assert not isinstance(err, BondemInputError), err


# ------------------------------------------------------------------ scenario loader
@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


SECTIONS = {name: sorted(cls.model_fields) for name, cls in
            [("sample", schema.Sample), ("contact", schema.Contact), ("bond", schema.Bond),
             ("loading", schema.Loading), ("output", schema.Output)]}
TOP = ["test", "seed", "threads"]
LEAF = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20),
                 st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
                 st.sampled_from(["uniform", "lognormal", "list", "hertz", "linear",
                                  "paraboloid", "tension", "biaxial", "brazilian", "exponential"]))
VALUE = st.recursive(LEAF, lambda c: st.lists(c, max_size=3)
                     | st.dictionaries(st.text(max_size=5), c, max_size=3), max_leaves=8)
ANY_KEY = st.one_of(st.sampled_from(TOP + list(SECTIONS)), st.text(max_size=6))


@st.composite
def scenario_data(draw):
    """Raw scenario data: mostly real sections and keys, with random values and extras."""
    data = {}
    for key in draw(st.lists(ANY_KEY, max_size=5, unique=True)):
        if key in SECTIONS and draw(st.booleans()):
            fields = SECTIONS[key] + (["damage", "plasticity"] if key == "bond" else [])
            sec = {}
            for f in draw(st.lists(st.sampled_from(fields) | st.text(max_size=5), max_size=5,
                                   unique=True)):
                if f in ("damage", "plasticity") and draw(st.booleans()):
                    sec[f] = draw(st.dictionaries(
                        st.sampled_from(["softening_ratio", "law", "hardening", "ultimate",
                                         "x"]), VALUE, max_size=3))
                else:
                    sec[f] = draw(VALUE)
            data[key] = sec
        else:
            data[key] = draw(VALUE)
    return data


def _validate_only_clear_errors(call):
    try:
        sc = call()
    except BondemInputError as e:
        assert str(e)
        event("refused")
        return None
    event("valid scenario")
    assert isinstance(sc, schema.Scenario)
    # a valid scenario round-trips through its JSON form (runner.resume reads it back)
    assert schema.validate(json.loads(json.dumps(sc.model_dump()))) == sc
    return sc


@FAST
@given(data=st.one_of(scenario_data(), VALUE))
def test_scenario_validate_garbage(data):
    _validate_only_clear_errors(lambda: schema.validate(data))


def _toml_key(k: str) -> str:
    return k if k and re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, int | str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v if x is not None) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()
                               if x is not None) + "}"
    return '""'


def to_toml(data: dict) -> str:
    lines, tables = [], []
    for k, v in data.items():
        if v is None:
            continue
        if isinstance(v, dict):
            tables.append(f"[{_toml_key(k)}]")
            tables += [f"{_toml_key(f)} = {_toml_value(x)}" for f, x in v.items()
                       if x is not None]
        else:
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    return "\n".join(lines + tables) + "\n"


OVERRIDE = st.one_of(
    st.builds(lambda k, f, v: f"{k}.{f}={v}", st.sampled_from(list(SECTIONS)),
              st.sampled_from(sorted({f for fs in SECTIONS.values() for f in fs})),
              st.sampled_from(["0", "-1", "1e300", "nan", "inf", "true", "'x'", "[1, 2]",
                               "{a = 1}", "0.01", "2", "=", "", "[", "\"unterminated"])),
    st.text(string.printable, max_size=12), st.integers(), st.none())


@FAST
@given(content=st.one_of(scenario_data().map(to_toml), st.text(max_size=60),
                         st.binary(max_size=30)),
       overrides=st.one_of(st.none(), st.lists(OVERRIDE, max_size=3), st.text(max_size=5),
                           st.integers()))
def test_scenario_load_random_files_and_overrides(scratch, content, overrides):
    path = scratch / "fuzz.toml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    _validate_only_clear_errors(lambda: schema.load(path, overrides))


def test_scenario_loader_odd_paths(tmp_path):
    for path, match in [(tmp_path, "cannot read"), (tmp_path / "none.toml", "no such"),
                        (5, "path=5"), (str(tmp_path / "a\0b"), "cannot read")]:
        with pytest.raises(BondemInputError, match=match):
            schema.load(path)


GOOD_SCENARIO = st.fixed_dictionaries({}, optional={
    "test": st.sampled_from(["uniaxial", "tension", "brazilian", "biaxial"]),
    "seed": st.integers(0, 2**63 - 1),
    "threads": st.none() | st.integers(1, numba.config.NUMBA_NUM_THREADS),
    "sample": st.fixed_dictionaries({}, optional={
        "width": st.floats(0.01, 0.2), "height": st.floats(0.01, 0.2),
        "thickness": st.floats(1e-3, 10), "density": st.integers(100, 10_000),
        "compaction_friction": st.floats(0, 1)}),
    "contact": st.fixed_dictionaries({}, optional={
        "kn": st.floats(1.0, 1e12), "friction": st.floats(0, 2),
        "rolling_stiffness": st.floats(0, 1)}),
    "bond": st.fixed_dictionaries({}, optional={
        "criterion": st.sampled_from(["paraboloid", "elliptic", "thresholds", "tension"]),
        "fn_c": st.floats(1e-3, 1e6), "damping_ratio": st.floats(0, 1),
        "plasticity": st.fixed_dictionaries({"hardening": st.floats(0, 10),
                                             "ultimate": st.just(INF) | st.floats(0, 10)})}),
    "loading": st.fixed_dictionaries({}, optional={
        "max_strain": st.floats(1e-4, 0.49), "safety": st.floats(0.01, 1.0),
        "local_damping": st.floats(0, 0.99)}),
    "output": st.fixed_dictionaries({}, optional={"every": st.integers(1, 10**6),
                                                 "plots": st.booleans()}),
})


@st.composite
def corrupted_scenario(draw):
    """Good data with one or two values replaced by anything (or one unknown key added):
    returns (data, names of the corrupted keys)."""
    data = draw(GOOD_SCENARIO)
    names = []
    for _ in range(draw(st.integers(1, 2))):
        section = draw(st.sampled_from(list(SECTIONS) + ["top"]))
        key = draw(st.sampled_from(TOP if section == "top" else SECTIONS[section])
                   | st.text(string.ascii_lowercase, min_size=1, max_size=4))
        where = data if section == "top" else data.setdefault(section, {})
        where[key] = draw(VALUE)
        names.append(key)
    return data, names


@FAST
@given(case=corrupted_scenario())
def test_scenario_corrupted_good_data(case):
    data, names = case
    sc = _validate_only_clear_errors(lambda: schema.validate(data))
    if sc is None:
        with pytest.raises(BondemInputError) as e:
            schema.validate(data)
        assert any(n in str(e.value) for n in names), (str(e.value), names)


@FAST
@given(data=GOOD_SCENARIO)
def test_scenario_good_data_validates(scratch, data):
    sc = schema.validate(data)
    for section, values in data.items():
        if isinstance(values, dict):
            for k, v in values.items():
                got = getattr(getattr(sc, section), k)
                if isinstance(v, dict):
                    assert got.model_dump() == v
                else:
                    assert got == v
        else:
            assert getattr(sc, section) == values
    path = scratch / "good.toml"
    path.write_text(to_toml(data))
    assert schema.load(path) == sc


def test_make_test_replays_the_same_draws():
    """CI's profile is derandomised (a fixed seed per test, no example database), so the
    same commit draws the same cases on every run; ``make fuzz`` loads the random one."""
    from hypothesis import settings as current

    profile = os.environ.get("BONDEM_HYPOTHESIS_PROFILE", "ci")
    assert current.default.derandomize is (profile == "ci")
    assert FAST.derandomize is (profile == "ci") and SIMS.derandomize is (profile == "ci")
