"""The Mohr–Coulomb fit of ``bondem.campaign.strength`` (issue 18): exact on a known
envelope, and the coverage of its bootstrap intervals on noisy synthetic campaigns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bondem.campaign import strength
from bondem.validation import BondemInputError

C, PHI = 2.5e5, 31.0  # a cemented sand: c [Pa], φ [deg]
SIGMA3 = np.array([0.0, 2e4, 5e4, 1e5, 2e5])  # five confinements [Pa]


def test_the_fit_recovers_c_and_phi_from_points_on_the_envelope():
    """Both planes give c and φ to 1e-9 (relative) from exact points; R² = 1."""
    s1 = strength.envelope(C, PHI, SIGMA3)
    out = strength.fit(s1, SIGMA3)
    for plane in ("s1s3", "st"):
        assert out[plane]["c_Pa"] == pytest.approx(C, rel=1e-9)
        assert out[plane]["phi_deg"] == pytest.approx(PHI, rel=1e-9)
        assert out[plane]["r2"] == pytest.approx(1.0, abs=1e-12)
    k = math.tan(math.radians(45 + PHI / 2))
    assert out["s1s3"]["slope"] == pytest.approx(k * k, rel=1e-12)


def test_principal_stresses_of_a_sheared_state():
    """σ = p ± √(((σxx − σyy)/2)² + τ²): pure shear τ gives σ1,3 = ±τ about p."""
    s1, s3 = strength.principal(3e5, 1e5, 1e5)
    assert s1 == pytest.approx(2e5 + math.sqrt(2) * 1e5)
    assert s3 == pytest.approx(2e5 - math.sqrt(2) * 1e5)


def _coverage(trials, seeds, noise, level, rng):
    hits = {"c": 0, "phi": 0}
    for _ in range(trials):
        s3 = np.tile(SIGMA3, seeds)
        sid = np.repeat(np.arange(seeds), SIGMA3.size)
        # a packing's strength is off by a factor common to its points (its seed), and each
        # test scatters on top: the seeds are the independent units the bootstrap draws
        s1 = strength.envelope(C, PHI, s3) * (1 + noise * rng.normal(size=seeds))[sid] \
            + noise * 1e5 * rng.normal(size=s3.size)
        out = strength.fit(s1, s3, seeds=sid, resamples=800, level=level, rng=rng)["s1s3"]
        hits["c"] += out["c_interval_Pa"][0] <= C <= out["c_interval_Pa"][1]
        hits["phi"] += out["phi_interval_deg"][0] <= PHI <= out["phi_interval_deg"][1]
    return {k: v / trials for k, v in hits.items()}


@pytest.mark.parametrize("seeds", [5, 12])
def test_bootstrap_intervals_cover_the_true_values_at_their_rate(seeds):
    """250 synthetic campaigns of 5 confinements × ``seeds`` seeds: the 95 % interval covers
    the true c and φ in 95 % of them, within the binomial spread of 250 trials (3 sd =
    4.1 %; measured over 600 trials: 96 % for both seed counts, where the percentile
    interval gave 85 % with 5 seeds)."""
    rng = np.random.default_rng(7 + seeds)
    cover = _coverage(250, seeds, 0.03, 0.95, rng)
    for k in ("c", "phi"):
        assert abs(cover[k] - 0.95) <= 0.041, (k, cover[k])


def test_fit_input_is_checked():
    with pytest.raises(BondemInputError, match="same σ3"):
        strength.fit([1e5, 2e5], [1e4, 1e4])
    with pytest.raises(BondemInputError, match="at least 2"):
        strength.fit([1e5], [1e4])
    with pytest.raises(BondemInputError, match="seeds"):
        strength.fit([1e5, 2e5], [1e4, 2e4], seeds=[1])
    assert strength.reduced_pressure(2e-3, 1.0, 1e5, 200.0) == pytest.approx(1.0)
