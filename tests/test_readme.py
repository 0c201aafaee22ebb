"""The README's quick start and the bond example of the first-script page do what they say
(issue 17, point 8): the clamped beam carries its own weight, and its clamp bond's moment is
the statics' value; the quick start's energy balance is the one the README quotes. (The
bond example moved to the documentation with issue 30.)"""

from __future__ import annotations

import math
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
FIRST_SCRIPT = ROOT / "docs" / "getting-started" / "first-script.md"


def _snippet(title: str, page: Path = README) -> str:
    text = page.read_text()
    start = text.index(title)
    return re.search(r"```python\n(.*?)```", text[start:], re.S).group(1)


def test_the_bond_quick_start_beam_holds_its_weight_with_the_static_clamp_moment():
    env: dict = {}
    exec(_snippet("## Cohesive bonds", FIRST_SCRIPT), env)  # noqa: S102 - the docs' own code
    sim = env["sim"]
    b = sim.bonds
    p = sim.particles
    assert b.intact.all() and len(b) == 9
    # statics: the clamp bond (at x = 1 mm, between disks 0 and 1) carries the moment of the
    # nine free disks' weights, m g Σ (x_k − 1 mm) with x_k = 2k mm (the sag, 0.17 mm at the
    # tip, shortens the arms by cos θ - 1 ~ 1e-3 at most, and the damped beam is at rest to
    # better than that): 0.2 %
    m = 2700.0 * math.pi * 1e-6 * 1.0
    expected = m * 9.81 * sum(2e-3 * k - 1e-3 for k in range(1, 10))
    assert math.isclose(b.moment[0], expected, rel_tol=2e-3), (b.moment[0], expected)
    # the tip sags as the README says (0.17 mm), the beam does not fall
    assert -2.0e-4 < p.x[-1, 1] < -1.5e-4


def _quick_start_balance(divide: int) -> float:
    """The quick start (the README's own code) run at dt / ``divide`` for the same time:
    its energy balance over the work of gravity."""
    code = _snippet("## Quick start")
    code = code.replace("sim.run(steps=20_000)",
                        f"sim.dt = sim.dt / {divide}\nsim.run(steps=20_000 * {divide})")
    env: dict = {}
    exec(code, env)  # noqa: S102 - the README's own code
    e = env["sim"].energy()
    return e["balance"] / e["work"]


def test_the_quick_start_energy_balance_is_second_order_as_the_readme_says():
    # the README quotes -7.5 %, -1.8 % and -0.6 % at dt, dt/2 and dt/4 (to the digit shown)
    b1, b2, b4 = (_quick_start_balance(k) for k in (1, 2, 4))
    assert round(100 * b1, 1) == -7.5 and round(100 * b2, 1) == -1.8
    assert round(100 * b4, 1) == -0.6
    # second order: quartering dt shrinks the error by more than first order's 4 (by 12.5)
    assert abs(b4) < abs(b1) / 8


def test_the_readme_quick_start_is_the_first_script_page_s():
    # one example in two places (the front page, the getting-started page): the same code
    assert _snippet("## Quick start") == _snippet("## Quick start", FIRST_SCRIPT)


def test_the_3d_quick_start_pile_comes_to_rest_on_its_walls(tmp_path, monkeypatch, capsys):
    import meshio
    import numpy as np

    monkeypatch.chdir(tmp_path)  # the snippet writes pile3d/ where it runs
    env: dict = {}
    exec(_snippet("## 3D quick start"), env)  # noqa: S102 - the README's own code
    assert capsys.readouterr().out.strip() == (
        "t = 0.28 s, 103 contacts; of the weight the floor carries 0.972, the walls 1.000")
    sim = env["sim"]
    # at rest, statics: the walls' vertical forces balance the weight, sum F_z = sum m a_z;
    # the pile's kinetic energy is 5e-5 of gravity's work, its residual accelerations a few
    # 1e-4 g: 1e-3 of the weight bounds them
    weight = sim.particles.mass.sum() * 9.81
    assert abs(-sum(w.force[2] for w in sim.walls) / weight - 1.0) < 1e-3
    e = sim.energy()
    assert e["kinetic"] < 1e-3 * e["work"]
    # the series: 10 frames (every 3000 steps of the run), the arrays ParaView's glyphs use
    frames = sorted((tmp_path / "pile3d").glob("particles_*.vtu"))
    assert len(frames) == 10 and (tmp_path / "pile3d" / "frames_particles.pvd").exists()
    m = meshio.read(frames[-1])
    np.testing.assert_array_equal(m.point_data["radius"], sim.particles.radius)
    assert m.point_data["axis"].shape == (64, 3)


def test_the_3d_bond_quick_start_twists_its_bond_to_failure(capsys):
    # the twist of particle 2 at ω = 100 rad/s for 0.5 ms is exactly 0.05 rad (the drift is
    # the exact exponential of a constant ω), M_t = -k_tw φ_t = -0.0025 N m; the paraboloid's
    # twist term (M_t/M_tc)² reaches 1 at φ_t = 0.06 rad, t = 0.60 ms
    env: dict = {}
    exec(_snippet("## 3D bonds"), env)  # noqa: S102 - the README's own code
    assert capsys.readouterr().out.strip().splitlines() == [
        "M_t = -0.0025 N m (k_tw φ_t = -0.0025)",
        "broken at t = 0.60 ms in twist: M_t = -0.003 N m"]
    sim = env["sim"]
    assert sim.bonds.mode[0] == "twist" and not sim.bonds.intact[0]
    # one step past the threshold at most: |M_t| - 3e-3 <= k_tw ω dt = 5e-7 N m
    assert -1e-12 <= -sim.breaks["mt"][0] - 3e-3 <= 5e-7 * (1 + 1e-9)  # (κ = 0 rounds)
