"""The quaternion helpers of bondem.spheres against scipy's Rotation on random draws: the
convention (scalar first, active rotation, q_a ⊗ q_b = b then a, exp map of ω dt)."""

from __future__ import annotations

import numpy as np
import pytest

from bondem.spheres import quaternion as Q

Rotation = pytest.importorskip("scipy.spatial.transform").Rotation

# every operation is a few products of unit-size numbers: a few ulps; 1e-13 leaves room
TOL = 1e-13


def _ours(r) -> np.ndarray:
    """scipy's quaternions (scalar last) in our order (scalar first), w >= 0."""
    q = r.as_quat()[..., [3, 0, 1, 2]]
    return q * np.where(q[..., :1] < 0, -1.0, 1.0)


def _canon(q):
    return q * np.where(q[..., :1] < 0, -1.0, 1.0)


@pytest.fixture
def draws():
    rng = np.random.default_rng(31)
    return rng, Rotation.random(200, random_state=rng), Rotation.random(200, random_state=rng)


def test_product_is_composition_b_then_a(draws):
    _, a, b = draws
    got = _canon(Q.multiply(_ours(a), _ours(b)))
    assert np.abs(got - _ours(a * b)).max() < TOL  # scipy's a * b: b first, then a


def test_rotation_of_vectors_is_active(draws):
    rng, a, _ = draws
    v = rng.normal(size=(200, 3))
    assert np.abs(Q.rotate(_ours(a), v) - a.apply(v)).max() < TOL * 10
    m = Q.as_matrix(_ours(a))
    assert np.abs(m - a.as_matrix()).max() < TOL


def test_exp_map_is_the_rotation_vector(draws):
    rng, _, _ = draws
    r = rng.normal(size=(200, 3)) * rng.uniform(0, 3, (200, 1))
    r[0] = 0.0  # the identity
    r[1] = [1e-30, 0.0, 0.0]  # tiny angles: no 0/0
    got = _canon(Q.from_rotvec(r))
    assert np.abs(got - _ours(Rotation.from_rotvec(r))).max() < TOL
    assert np.abs(np.linalg.norm(got, axis=1) - 1.0).max() < TOL


def test_drift_composes_in_the_world_frame_and_renormalises(draws):
    """q <- exp(ω dt) ⊗ q: the world-frame rotation of the step applied after q; a q off
    the unit sphere by 1e-6 comes back to it."""
    rng, a, _ = draws
    q = _ours(a) * (1.0 + 1e-6)
    w = rng.normal(size=(200, 3)) * 50.0
    dt = 1e-3
    out = q.copy()
    for i in range(200):
        Q.drift_orientation(out, i, w[i, 0], w[i, 1], w[i, 2], dt)
    want = _ours(Rotation.from_rotvec(w * dt) * a)
    assert np.abs(_canon(out) - want).max() < TOL
    assert np.abs(np.linalg.norm(out, axis=1) - 1.0).max() < 4e-16


def test_drift_series_branches_match_scipy():
    """The drift's series (exp(ω dt) below a half angle of 1e-3, 1/|q| for |q|² = 1 + e,
    |e| < 1e-8) against scipy on both sides of each switch. The series' truncation is below
    1e-28, so what remains is the product's and scipy's roundings of unit-size numbers: a
    few ulps (measured 2.2e-16); 1e-15 leaves a factor ~4."""
    rng = np.random.default_rng(5)
    a = Rotation.random(400, random_state=rng)
    q = _ours(a)
    half = 10 ** rng.uniform(-7, -1.5, 400)  # |ω| dt / 2 from 1e-7 to 0.03
    assert 50 < (half < 1e-3).sum() < 350  # both branches drawn (~290 below)
    axis = rng.normal(size=(400, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    dt = 1e-4
    w = axis * (2.0 * half / dt)[:, None]
    out = q.copy()
    for i in range(400):
        Q.drift_orientation(out, i, w[i, 0], w[i, 1], w[i, 2], dt)
    assert np.abs(_canon(out) - _ours(Rotation.from_rotvec(w * dt) * a)).max() < 1e-15
    # the renormalisation alone (ω = 0: exp(0) is the identity, exactly): q off the unit
    # sphere by δ from 1e-12 to 1e-6, both signs, |e| = |2δ + δ²| either side of 1e-8
    delta = 10 ** rng.uniform(-12, -6, 400) * rng.choice([-1.0, 1.0], 400)
    assert 50 < (np.abs(2 * delta) < 1e-8).sum() < 350  # ~250 below
    off = q * (1.0 + delta)[:, None]
    for i in range(400):
        Q.drift_orientation(off, i, 0.0, 0.0, 0.0, dt)
    assert np.abs(off - q).max() < 1e-15
    assert np.abs(np.linalg.norm(off, axis=1) - 1.0).max() < 4e-16


def test_the_drift_in_simd_lanes_is_the_scalar_drift_bit_for_bit():
    """The engine drifts a block of orientations at once (``drift_block``: SIMD lanes with
    selects, the exact path for a particle beyond the series); it must give the bits of
    ``drift_orientation`` one particle at a time, on every side of every switch: ω zero
    (with a -0.0 component), half angles from 1e-9 to 0.03 (the series and the exact exp),
    |q|² - 1 either side of 1e-8 (the series and the square root), blocks not full."""
    rng = np.random.default_rng(11)
    n = 3 * Q.DRIFT_LANES + 17
    q = _ours(Rotation.random(n, random_state=rng))
    q *= (1.0 + 10 ** rng.uniform(-12, -6, n) * rng.choice([-1.0, 1.0], n))[:, None]
    dt = 1e-4
    half = 10 ** rng.uniform(-9, -1.5, n)
    axis = rng.normal(size=(n, 3))
    w = axis / np.linalg.norm(axis, axis=1)[:, None] * (2.0 * half / dt)[:, None]
    w[::9] = 0.0
    w[::9, 1] = -0.0
    assert 20 < (half[w[:, 0] != 0] >= 1e-3).sum() < n - 40  # both paths of exp
    want = q.copy()
    for i in range(n):
        Q.drift_orientation(want, i, w[i, 0], w[i, 1], w[i, 2], dt)
    got = q.copy()
    scratch = np.empty(Q.DRIFT_ROWS * Q.DRIFT_LANES)
    for lo in range(0, n, Q.DRIFT_LANES):
        Q.drift_block(got, w, lo, min(Q.DRIFT_LANES, n - lo), dt, scratch)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
