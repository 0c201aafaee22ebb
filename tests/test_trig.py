"""The vectorised cos/sin of the bond pass against libm (numpy)."""

from __future__ import annotations

import numpy as np
import pytest

from bondem.trig import FAST_LIMIT, cos_sin_all


@pytest.mark.parametrize("scale", [1e-6, 1.0, 40.0, 1e3, 1e5])
def test_cos_sin_within_two_ulp_of_libm(scale):
    rng = np.random.default_rng(5)
    theta = rng.uniform(-scale, scale, 20000)
    theta[:8] = [0.0, -0.0, np.pi / 4, np.pi / 2, np.pi, -np.pi / 2, 3 * np.pi / 4, scale]
    cs = np.empty((2, theta.size))
    cos_sin_all(theta, cs)
    for got, ref in ((cs[0], np.cos(theta)), (cs[1], np.sin(theta))):
        # 2 ulp of the result, or of the reduced argument's size near a zero of the function
        # (where the result is the reduction's remainder, exact to ~1 ulp of π/2 · k)
        tol = 2 * np.spacing(np.maximum(np.abs(ref), np.spacing(np.abs(theta)) + 1e-300))
        assert (np.abs(got - ref) <= tol).all()


def test_large_or_nan_angles_fall_back_to_libm():
    theta = np.array([0.3, 2.0 * FAST_LIMIT, -1e12, np.nan])
    cs = np.empty((2, 4))
    cos_sin_all(theta, cs)
    assert np.array_equal(cs[0, :3], np.cos(theta[:3]))
    assert np.array_equal(cs[1, :3], np.sin(theta[:3]))
    assert np.isnan(cs[:, 3]).all()
