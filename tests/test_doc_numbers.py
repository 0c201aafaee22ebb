"""The physical numbers the documentation quotes (issue 30, point 3), asserted.

Each test reads the number off its page (so a page edited without its test fails here) and
asserts it: from a closed form, from a cheap computation with bondem (the disks of a
sample are placed, not compacted), from the file or the constant that sets it, or, for the
tables of the long studies, that the table is consistent with itself and with the text
around it (the differences, ratios, fits and Mohr–Coulomb strengths the text derives from
its figures). The figures those tables hold are measured outputs of runs of minutes; their
pages say which script, date and machine measured them (they are not asserted here), and
timings are never asserted. The pages point here with ``<!-- asserted by ... -->``.
Tolerances are the rounding of the figures as printed (half a unit of the last digit)."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXAMPLES = ROOT / "examples"
README = ROOT / "README.md"
G = 9.81


def page(name: str) -> str:
    """A page's text, with its line breaks turned into spaces (numbers are quoted across
    the wrapped lines of a paragraph)."""
    path = README if name == "README.md" else DOCS / name
    return re.sub(r"\s*\n\s*", " ", path.read_text())


def quotes(name: str, *texts: str) -> None:
    """The page quotes each of ``texts`` (a regular expression each)."""
    text = page(name)
    for t in texts:
        assert re.search(t, text), f"{name} no longer quotes {t!r}: update its test"


def number(cell: str) -> float:
    """A table cell as a number: '−4.9 %' -> -4.9, '1.4e-4' -> 1.4e-4."""
    m = re.search(r"[−+-]?\d+(\.\d+)?(e[−+-]?\d+)?", cell.replace("−", "-"))
    assert m, cell
    return float(m.group(0).replace("−", "-"))


def table(name: str, header: str) -> list[list[str]]:
    """The rows (cells stripped) of the Markdown table of page ``name`` whose header line
    contains ``header``."""
    path = README if name == "README.md" else DOCS / name
    lines = path.read_text().splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("|") and header in line)
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


def half_unit(cell: str) -> float:
    """Half a unit of the last digit printed in ``cell`` (its rounding)."""
    m = re.search(r"\d+(\.(\d+))?", cell)
    return 0.5 * 10.0 ** -(len(m.group(2)) if m.group(2) else 0)


# ---------------------------------------------------------------- the quick start
def test_the_quick_start_s_disks_step_and_impacts():
    """README and first-script: 1 m thick disks of R = 1 mm, ρ = 2700 kg/m³ weigh
    ρπR²t = 8.48 g; the automatic step gives ω dt = 0.22 (ω = sqrt(k_n/m)); and each disk
    makes ~33 wall impacts: dropped from h0 = 4 mm it lands at v0 = sqrt(2 g h0), each
    bounce keeps e = exp(−πζ/sqrt(1 − ζ²)) of its speed (the linear dashpot, ζ = 0.05),
    and it bounces while its flight 2v/g outlasts a contact, π/ω: k impacts with
    e^k v0 > g π/(2ω). (The run, counted every 2 steps, gives 297 impacts for the 9 free
    disks: 33 each; too slow for a test with a callback that often.)"""
    import bondem

    quotes("getting-started/first-script.md", r"8\.5 g each", r"ω dt = 0\.22 here",
           r"~33 wall impacts")
    quotes("README.md", r"~33 wall impacts")
    kn, r, rho, zeta = 1e6, 1e-3, 2700.0, 0.05
    m = rho * math.pi * r**2 * 1.0
    assert round(1e3 * m, 1) == 8.5
    sim = bondem.Simulation(
        contact=bondem.contact.Linear(kn=kn, kt=5e5, friction=0.5, damping_ratio=zeta),
        gravity=(0.0, -G))
    sim.add_particles(x=[[1.1e-3, 5e-3], [3.3e-3, 5e-3]], radius=r, density=rho)
    assert sim.particles.mass[0] == pytest.approx(m, rel=1e-12)
    omega = math.sqrt(kn / m)
    assert round(sim.dt * omega, 2) == 0.22
    e = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    v0 = math.sqrt(2 * G * 4e-3)
    impacts = 1 + math.floor(math.log(G * math.pi / omega / (2 * v0)) / math.log(e))
    assert abs(impacts - 33) <= 2, impacts   # "~33": the estimate ignores the clipping


def test_the_clamped_beam_s_numbers():
    """first-script: the clamp's moment is the weight's, m g Σ (x_k − 1 mm) over the nine
    free disks at x_k = 2k mm: 6.7e-3 N m (the run itself: tests/test_readme.py)."""
    quotes("getting-started/first-script.md", r"6\.7e-3 N m at the clamp",
           r"the 9 neighbours")
    m = 2700.0 * math.pi * 1e-6
    moment = m * G * sum(2e-3 * k - 1e-3 for k in range(1, 10))
    assert f"{moment:.1e}" == "6.7e-03"


def test_the_weaker_clamp_breaks_in_bending_as_the_page_says():
    """first-script: "With m_c=5e-3 the clamp's bond breaks in bending and the beam
    falls": the weight's moment at the clamp, 6.7e-3 N m (above), exceeds M^c = 5e-3 N m,
    so κ = (M/M^c)² + ... > 0 there; the page's own code with that M^c."""
    quotes("getting-started/first-script.md", r"With `m_c=5e-3` the clamp's bond breaks in "
           r"bending \(`sim\.breaks\[\"mode\"\]` is `\['moment'\]`\)")
    text = (DOCS / "getting-started" / "first-script.md").read_text()
    start = text.index("## Cohesive bonds")
    code = re.search(r"```python\n(.*?)```", text[start:], re.S).group(1)
    assert "m_c=0.05" in code
    env: dict = {}
    exec(code.replace("m_c=0.05", "m_c=5e-3"), env)  # noqa: S102 - the docs' own code
    sim = env["sim"]
    assert list(sim.breaks["mode"]) == ["moment"] and sim.breaks["bond"][0] == 0
    assert sim.particles.x[-1, 1] < -1e-3   # the beam falls (it sagged 0.17 mm clamped)


def test_the_short_settling_pile_closes_its_books_as_the_page_says(tmp_path):
    """first-script: the settling pile of examples/settle_pile.py, 300 disks, on the short
    run tests/test_examples.py makes, closes its energy books to 0.85 % of the work of
    gravity (deterministic: the digits shown; ~4 s)."""
    import importlib.util

    quotes("getting-started/first-script.md", r"300 disks: 0\.85 %")
    spec = importlib.util.spec_from_file_location("settle_pile", EXAMPLES / "settle_pile.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    s = mod.run_demo(tmp_path, n=300, steps=20_000, every=5_000)
    assert round(100 * s["energy_balance_error_rel"], 2) == 0.85


# ---------------------------------------------------------------- sample sizes
@pytest.mark.parametrize("scenario,overrides,disks,pages", [
    ("uniaxial", [], 2870, {"README.md": (r"about 2900 polydisperse disks", 2900),
                            "getting-started/first-run.md": (r"about 2900 polydisperse", 2900),
                            "guide/campaigns.md": (r"2870 disks", 2870),
                            "guide/calibration.md": (r"~2900 disks", 2900)}),
    ("uniaxial", ["sample.width=0.012", "sample.height=0.024"], 115,
     {"guide/outputs.md": (r"115 disks", 115)}),
    ("periodic_biaxial", [], 638, {"guide/periodic-cell.md": (r"~640 disks", 640)}),
    ("hertz_vs_linear_hertz", [], 359, {"guide/hertz-vs-linear.md": (r"~360 disks", 360)}),
    ("simple_shear", ["sample.width=0.03", "sample.height=0.03"], 359,
     {"guide/strength.md": (r"0\.03 m sample \(~360 disks\)", 360),
      "guide/calibration.md": (r"~360 disks", 360)}),
    ("indentation", [], 717, {"guide/indentation.md": (r"717 disks", 717)}),
])
def test_the_sample_sizes_the_pages_quote(scenario, overrides, disks, pages):
    """The disks of a sample are drawn before the compaction, which keeps them: placing
    them (``preparation.start``) gives the count without compacting; "about" and "~" are
    the count rounded to 2 significant figures."""
    from bondem.scenarios import lab, preparation, schema

    sc = schema.load(EXAMPLES / "scenarios" / f"{scenario}.toml", overrides)
    proc, _ = preparation.start(sc, lab.compaction_model(sc))
    assert proc.sim.particles.n == disks
    for name, (text, quoted) in pages.items():
        quotes(name, text)
        assert quoted == disks or quoted == float(f"{disks:.2g}"), (name, quoted, disks)


# ---------------------------------------------------------------- Hertz vs linear
def test_hertz_vs_linear_closed_forms():
    """k_n = 4/3 E* sqrt(R̄* δ̄) with E* = E/(2(1 − ν²)) (E = 3e12 Pa, ν = 0.25 from the
    scenario) at δ̄ = 3.42 µm = 0.86 % of R̄*: 7.87e7 N/m (the packing's δ̄ itself is a
    measured output: 3.424 µm, reproduced on 2026-12-24 in 2.5 min); Hertz's tangent
    stiffness d f/dδ = 2 E* sqrt(R* δ) is 3/2 of that secant (checked on bondem's law);
    the unbonded moduli meet near (2/3)³ × 200 kPa = 59 kPa."""
    quotes("guide/hertz-vs-linear.md", r"E = 3e12 Pa", r"k_n = 7\.87e7 N/m",
           r"δ̄ = 3\.42 µm = 0\.86 % of R̄\*", r"3/2 k_n", r"\(2/3\)³ × 200 kPa ≈ 59 kPa")
    sc = tomllib.loads((EXAMPLES / "scenarios" / "hertz_vs_linear_linear.toml").read_text())
    young, nu = sc["contact"]["young"], sc["contact"]["poisson"]
    assert (young, nu, sc["sample"]["compaction_pressure"]) == (3e12, 0.25, 2e5)
    e_star = young / (2 * (1 - nu**2))
    d = 3.42e-6
    for ratio in (0.00855, 0.00865):   # 0.86 % as printed
        kn = 4 / 3 * e_star * math.sqrt(d / ratio * d)
        assert abs(kn - 7.87e7) <= 0.005e7 + 7.87e7 * 0.5 * (0.005 / 3.42 + 0.00005 / ratio)
    # the tangent of bondem's Hertz law (the kernels' scalar function, run as Python) at
    # δ̄, against its secant; a central difference of step h: O((h/δ)²) = 1e-6
    from bondem.contact import normal

    def force(overlap: float) -> float:
        return normal.elastic_normal.py_func(normal.HERTZ, 4 / 3 * e_star, overlap, 4e-4)[0]

    h = 1e-3 * d
    tangent = (force(d + h) - force(d - h)) / (2 * h)
    assert tangent / (force(d) / d) == pytest.approx(1.5, rel=1e-5)
    assert round((2 / 3) ** 3 * 200) == 59


def test_hertz_vs_linear_table_is_consistent_with_its_text():
    """The table's ΔE and Δq are (linear − Hertz)/Hertz of its columns, and the text's
    claims follow from it: bonded up to 200 kPa E within 0.3 % and the peak 3–5 % lower;
    400 kPa bonded E −9 %, peak −8 %; unbonded moduli −19 % to −47 %, peaks within 3 % up
    to 200 kPa; the exponents of E ∝ σ3^b (least squares in log–log): 0.36 and 0.04
    unbonded, 0.01 and −0.04 bonded (to ±0.01: the fit of rounded moduli)."""
    quotes("guide/hertz-vs-linear.md", r"σ3\^0\.36 with Hertz", r"σ3\^0\.04 with linear",
           r"σ3\^0\.01 and σ3\^−0\.04", r"E within 0\.3 % and the peak within 5 % \(3–5 % lower\)",
           r"E −9 %, peak −8 %", r"\(−19 % to −47 %\)", r"stays within 3 % up to 200 kPa")
    rows = table("guide/hertz-vs-linear.md", "E Hertz [MPa]")
    assert len(rows) == 8
    out = {}
    for s3, sample, eh, el, de, qh, ql, dq, *_ in rows:
        for a, b, delta in ((eh, el, de), (qh, ql, dq)):
            x, y = number(a), number(b)
            # rounding of both columns, and of the printed difference (0.05 %)
            tol = 100 * (half_unit(a) / x + half_unit(b) / y) * (y / x) + 0.05
            assert abs(100 * (y - x) / x - number(delta)) <= tol, (s3, sample, a, b, delta)
        out[(sample, number(s3))] = (number(eh), number(el), number(de), number(dq))
    bonded = [v for (s, p), v in out.items() if s == "bonded" and p <= 200]
    assert all(abs(de) <= 0.3 and -5 <= dq <= -3 for _, _, de, dq in bonded)
    assert round(out[("bonded", 400)][2]) == -9 and round(out[("bonded", 400)][3]) == -8
    unb = [v for (s, p), v in out.items() if s == "unbonded"]
    assert min(v[2] for v in unb[1:]) == pytest.approx(-47.3) and unb[1][2] == -19.3
    assert all(abs(v[3]) <= 3 for (s, p), v in out.items() if s == "unbonded" and p <= 200)
    s3 = np.log([50.0, 100.0, 200.0, 400.0])
    for sample, col, b in (("unbonded", 0, 0.36), ("unbonded", 1, 0.04),
                           ("bonded", 0, 0.01), ("bonded", 1, -0.04)):
        e = np.log([out[(sample, p)][col] for p in (50, 100, 200, 400)])
        assert abs(np.polyfit(s3, e, 1)[0] - b) <= 0.01, (sample, col)


# ---------------------------------------------------------------- indentation
def test_the_indentation_campaign_s_inputs():
    """The study's materials as the page describes them: a circle of 10 mm radius pushed
    to 2 mm, about 1.2 mean diameters (uniform radii 0.6–1.0 mm: mean diameter 1.6 mm);
    strengths 200 and 60 N (a ratio of 3.3), softening ratios 1 and 3."""
    quotes("guide/indentation.md", r"10 mm radius", r"to 2 mm \(about 1\.2 mean diameters\)",
           r"f_c = 200 and 60 N", r"softening_ratio = 1", r"`= 3`", r"ratio of 3\.9–4\.0 for 3\.3")
    sc = tomllib.loads((EXAMPLES / "scenarios" / "indentation.toml").read_text())
    camp = tomllib.loads((EXAMPLES / "campaigns" / "indentation.toml").read_text())
    ind, sample = sc["indenter"], sc["sample"]
    assert (ind["shape"], ind["size"], ind["depth"]) == ("circle", 0.01, 0.002)
    mean_d = sample["radius_min"] + sample["radius_max"]   # 2 × the mean of a uniform radius
    assert round(ind["depth"] / mean_d, 1) in (1.2, 1.3)   # 1.25: "about 1.2"
    zipped, grid = camp["vary"][0]["zip"], camp["vary"][1]["grid"]
    assert zipped["bond.fn_c"] == [200.0, 60.0]
    assert grid["bond.damage.softening_ratio"] == [1.0, 3.0]
    assert round(200 / 60, 1) == 3.3


def test_the_indentation_table_is_consistent_with_its_text():
    """H = F_max / (L t) with L = 2 sqrt(2 R h − h²) the chord at h (R = 10 mm, t = 1 m),
    and W = fracture + friction + damping (W_e = 0, the text says), each to the rounding
    of the printed figures; the text's ratios: F_max 8.4–8.8 against 2.2 kN/m (3.9–4.0),
    damage changes F_max by at most 4 % and adds 28 % (hard) and 70 % (soft) to W."""
    quotes("guide/indentation.md", r"within 4 %", r"28 % \(hard\) to 70 % \(soft\) more work",
           r"h_r = h_max, W_e = 0")
    rows = {r[0]: r for r in table("guide/indentation.md", "H [MPa]")}
    assert len(rows) == 4
    R = 0.01
    for name, (_, H, F, h, W, frac, fric, damp, _) in rows.items():
        f, hh = 1e3 * number(F), 1e-3 * number(h)
        chord = 2 * math.sqrt(2 * R * hh - hh**2)
        # dH/H = dF/F + dL/L, dL/L = (R − h)/(2Rh − h²) dh
        tol = (half_unit(F) / number(F) + (R - hh) / (2 * R * hh - hh**2)
               * 1e-3 * half_unit(h)) * f / chord + 1e6 * half_unit(H)
        assert abs(f / chord - 1e6 * number(H)) <= tol, name
        parts = [frac, fric, damp]
        tol = sum(half_unit(c) for c in [W, *parts])
        assert abs(sum(number(c) for c in parts) - number(W)) <= tol, name
    F = {k: number(v[2]) for k, v in rows.items()}
    W = {k: number(v[4]) for k, v in rows.items()}
    ratios = [F[f"hard, {k}"] / F[f"soft, {k}"] for k in ("brittle", "damaging")]
    assert [round(x, 1) for x in ratios] == [3.9, 4.0]   # hard against soft, alike in damage
    for kind in ("hard", "soft"):
        assert round(100 * abs(F[f"{kind}, damaging"] / F[f"{kind}, brittle"] - 1)) <= 4
    for kind, more in (("hard", 28), ("soft", 70)):
        a, b = rows[f"{kind}, damaging"][4], rows[f"{kind}, brittle"][4]
        ratio = number(a) / number(b)
        tol = ratio * (half_unit(a) / number(a) + half_unit(b) / number(b)) + 0.005
        assert abs(100 * (ratio - 1) - more) <= 100 * tol, (kind, ratio)


# ---------------------------------------------------------------- strength
def test_the_strength_campaign_s_size():
    """examples/campaigns/strength.toml: 2 confined tests × 5 confinements (25–400 kPa) × 5
    seeds + 3 unconfined tests × 5 seeds = 65 cases, on 15 packings (per seed: the cell,
    the walls, the Brazilian square), as expanded by bondem (no run)."""
    from bondem.campaign import strength_campaign
    from bondem.scenarios import preparation, schema

    quotes("guide/strength.md", r"25, 50, 100, 200 and 400 kPa × 5 packing seeds",
           r"65 cases", r"The 15 packings")
    camp = strength_campaign.load(EXAMPLES / "campaigns" / "strength.toml")
    assert len(camp.cases) == 65 and all(c.error is None for c in camp.cases)
    keys = {preparation.packing_key(schema.validate(c.scenario, "case")) for c in camp.cases}
    assert len(keys) == 15
    data = tomllib.loads((EXAMPLES / "campaigns" / "strength.toml").read_text())
    assert data["confining_stress"] == [2.5e4, 5e4, 1e5, 2e5, 4e5] and data["seeds"] == 5


def test_the_strength_table_is_consistent_with_its_text():
    """Mohr–Coulomb from the table's peak (c, φ): the UCS 2c cos φ/(1 − sin φ) the
    envelopes predict is 203–221 kPa and their tensile strength 2c cos φ/(1 + sin φ)
    91–112 kPa; UCS/BTS = 177/51 = 3.4 (to the rounding of both); each interval holds its
    estimate."""
    quotes("guide/strength.md", r"UCS is 177 ± 25 kPa, against 203–221 kPa",
           r"Brazilian strength 51 ± 6 kPa", r"tensile strengths are 91–112 kPa",
           r"UCS/BTS = 3\.4")
    rows = {r[0]: r for r in table("guide/strength.md", "c [kPa] (95 %)")}
    ucs, ten = [], []
    for name, (_, c, phi, r2) in rows.items():
        cv, lo, hi = (number(x) for x in re.findall(r"[\d.]+", c))
        pv, plo, phi_hi = (number(x) for x in re.findall(r"[\d.]+", phi))
        assert lo < cv < hi and plo < pv < phi_hi and 0 < number(r2) <= 1, name
        if name.endswith("peak"):
            p = math.radians(pv)
            ucs.append(2 * cv * math.cos(p) / (1 - math.sin(p)))
            ten.append(2 * cv * math.cos(p) / (1 + math.sin(p)))
    assert [round(min(ucs)), round(max(ucs))] == [203, 221]
    assert [round(min(ten)), round(max(ten))] == [91, 112]
    assert abs(177 / 51 - 3.4) <= 0.05 + 3.47 * (0.5 / 177 + 0.5 / 51)


# ---------------------------------------------------------------- calibration
def test_the_calibration_files_hold_what_the_page_says():
    """The two calibration files: targets, seeds, budgets and the tied strengths the page
    quotes; the budget of the flagship is 24 points (12 Sobol + 3 batches of 4) × 3 seeds ×
    2 tests = 144 runs, that of (c, φ) 16 points × 3 confinements × 2 seeds = 96."""
    quotes("guide/calibration.md", r"\(80 ± 4 MPa, 250 ± 15 kPa, 50 ± 4 kPa\)",
           r"3 packing seeds, a budget of 144 runs \(24 points: 12 Sobol, then 3 batches of 4\)",
           r"c = 68 ± 5 kPa, φ = 22\.3 ± 1°", r"at 50, 100 and 200 kPa × 2 seeds, 6 runs a point",
           r"budget of 96 runs", r"f_c\^c = 10 f_n\^c, M\^c = 5e-4 m × f_n\^c")
    flag = tomllib.loads((EXAMPLES / "campaigns" / "calibrate.toml").read_text())
    t = flag["targets"]
    assert (t["E"]["value"], t["E"]["spread"]) == (8.0e7, 4e6)
    assert (t["UCS"]["value"], t["UCS"]["spread"]) == (2.5e5, 1.5e4)
    assert (t["BTS"]["value"], t["BTS"]["spread"]) == (5.0e4, 4e3)
    st = flag["settings"]
    assert flag["seeds"] == 3 and st["initial"] == 12 and st["batch"] == 4
    assert flag["budget"] == (st["initial"] + 3 * st["batch"]) * flag["seeds"] * 2 == 144
    cphi = tomllib.loads((EXAMPLES / "campaigns" / "calibrate_strength.toml").read_text())
    c, phi = cphi["targets"]["c"], cphi["targets"]["phi"]
    assert (c["value"], c["spread"], phi["value"], phi["spread"]) == (6.8e4, 5e3, 22.3, 1.0)
    assert c["confining_stress"] == phi["confining_stress"] == [5e4, 1e5, 2e5]
    assert cphi["seeds"] == 2 and cphi["budget"] == 16 * 3 * 2
    assert cphi["parameters"]["bond.fn_c"]["tied"] == {"bond.ft_c": 1.0, "bond.fc_c": 10.0,
                                                       "bond.m_c": 5e-4}


def test_the_calibration_results_are_consistent_with_the_targets():
    """The flagship's best point: each best value inside its compatible range, each
    achieved target within its spread of the target value; the first batch's exponents
    sum to 1.00 and 1.03 (to the rounding of the exponents and the sum); the micro–macro
    estimates the page quotes are bondem's (Z = 4, n = 0.18 in E; 1.5 and 0.4)."""
    from bondem.campaign import calibrate

    quotes("guide/calibration.md",
           r"UCS ∝ fn_c\^0\.50 ft_c\^0\.51 and BTS ∝ fn_c\^0\.60 ft_c\^0\.43",
           r"sum to 1\.00 and 1\.03", r"E ≈ 2Z\(1−n\)k_n/\(3πt\), UCS ≈ 1\.5 f_c/\(dt\), "
           r"BTS ≈ 0\.4 f_c/\(dt\)")
    rows = table("guide/calibration.md", "compatible range")
    targets = {"E": (80, 4), "UCS": (250, 15), "BTS": (50, 4)}
    for key, best, rng, achieved in rows:
        lo, hi = (number(x) for x in rng.split("–"))
        assert lo <= number(best) <= hi, key
        name, value = achieved.split(" = ")
        target, spread = targets[name]
        assert abs(number(value) - target) <= spread, key
    # two exponents rounded to 0.01 and their sum too: 1.5 × 0.01 at most
    assert abs(0.50 + 0.51 - 1.00) <= 0.0151 and abs(0.60 + 0.43 - 1.03) <= 0.0151
    assert (calibrate.VOIGT_Z, calibrate.VOIGT_N) == (4.0, 0.18)
    assert calibrate.STRENGTH_FACTOR == {"peak_stress_Pa": 1.5,
                                         "splitting_tensile_strength_Pa": 0.4}


# ---------------------------------------------------------------- lab tests
def test_the_quasi_static_verdicts_follow_from_the_bounds():
    """lab-tests: pass is I ≤ 1e-3 and a median ratio ≤ 0.05 (``scenarios.summary``), and
    every row of the table's verdict is what these bounds give for its figures."""
    from bondem.scenarios import summary

    quotes("guide/lab-tests.md", r"I ≤ 1e-3 and a median ratio ≤ 0\.05")
    assert (summary.MAX_INERTIAL_NUMBER, summary.MAX_MEDIAN_UNBALANCED) == (1e-3, 0.05)
    rows = table("guide/lab-tests.md", "max I")
    assert len(rows) == 10
    for name, inertial, median, _, verdict in rows:
        ok = number(inertial) <= 1e-3 and number(median) <= 0.05
        assert ok == verdict.startswith("yes"), name


def test_the_defaults_and_bounds_the_pages_quote():
    """Scenario defaults and the code's constants, as the pages quote them."""
    import inspect

    from bondem import Simulation, health, integrator, parallel, run_context
    from bondem.bonds import criteria
    from bondem.bonds import table as bond_table
    from bondem.campaign import case, spec, strength_campaign
    from bondem.contact import Hertz
    from bondem.periodic_cell import control
    from bondem.scenarios import failure, preparation, results, runner, schema, summary

    sc = schema.load(None)
    quotes("guide/lab-tests.md", r"`loading\.failure_drop` \(20 %\)", r"default 125",
           r"Δε ≤ 0\.2 × the strain at the peak", r"\|x − xc\| ≤ D/6, \|y − yc\| ≤ D/3")
    assert sc.loading.failure_drop == 0.2 and sc.loading.control_every == 125
    assert failure.BRITTLE_STRAIN == 0.2
    quotes("guide/scenario-files.md", r"`loading\.arc_angle` = 10°",
           r"largest overlap at most 5 % of the smaller radius",
           r"unbalanced-force ratio at most 0\.01", r"overlaps pass 10 % \(twice the 5 %\)")
    assert sc.loading.arc_angle == 10.0   # (the 10 % stop is 2 × MAX_OVERLAP in the code)
    assert (preparation.MAX_OVERLAP, preparation.MAX_UNBALANCED) == (0.05, 0.01)
    quotes("getting-started/first-run.md", r"isotropic compaction to 200 kPa")
    assert sc.sample.compaction_pressure == 2e5 and sc.sample.thickness == 1.0
    quotes("theory/contacts.md", r"`overlap_ratio` \(5 %\)")
    assert Hertz(young=1e9, poisson=0.3).overlap_ratio == 0.05
    quotes("reference/api-overview.md", r"safety=0\.2")
    assert integrator.DEFAULT_SAFETY == 0.2
    quotes("guide/threads.md", r"one thread below 2000 disks", r"`GOMP_SPINCOUNT=1000`",
           r"below 50 000 under workqueue")
    assert run_context.PARALLEL_MIN_PARTICLES == 2000
    assert parallel.WORKQUEUE_MIN_PARTICLES == 50_000
    assert parallel.OMP_SETTINGS["GOMP_SPINCOUNT"] == "1000"
    quotes("theory/bonds.md", r"60 % of κ's positive part")
    assert criteria.MIXED_SHARE == 0.6
    quotes("contributing/design.md", r"fixed group of 256 bonds")
    assert bond_table.GROUP == 256
    quotes("guide/campaigns.md", r"\(default 100 000\)", r"after 3 interrupted attempts")
    assert spec.MAX_CASES == 100_000 and case.FAULT_ATTEMPTS == 3
    quotes("guide/reliability.md", r"beyond half the smaller radius",
           r"drifting by a quarter of the energy")
    assert (health.OVERLAP_LIMIT, health.ENERGY_TOLERANCE) == (0.5, 0.25)
    quotes("guide/lab-tests.md", r"20 to 42 frames")
    assert runner.VTK_FRAMES == 20   # between VTK_FRAMES and 2 VTK_FRAMES + 2 frames
    quotes("guide/hertz-vs-linear.md", r"modulus \(10–50 % of the peak σ1\)")
    assert results.MODULUS_WINDOW == (0.1, 0.5)
    quotes("guide/strength.md", r"mean over the last 10 % of the strain")
    quotes("guide/periodic-cell.md", r"over the last 10 % of γ")
    assert results.RESIDUAL_SPAN == 0.1
    quotes("guide/strength.md", r"every secant angle above it within 10 % of the fit's")
    assert strength_campaign.BEND_TOLERANCE == 0.1
    quotes("guide/lab-tests.md", r"from when the sample carries 10 % of its peak to the peak")
    assert summary.LOADING_FROM == 0.1
    quotes("guide/periodic-cell.md", r"the quasi-static limit \(inertial number 1e-3\)")
    assert control.QUASI_STATIC == 1e-3
    for name in ("README.md", "index.md"):
        quotes(name, r"`thickness`, 1 m by default")
    assert inspect.signature(Simulation).parameters["thickness"].default == 1.0


# ---------------------------------------------------------------- timings: never asserted
MEASURED = re.compile(r"[Mm]easured with (`[^`]+`|these two commands).{0,200}? on "
                      r"20\d\d-\d\d-\d\d, on a \d+-core x86_64 VM")
TIMED = ["README.md", "getting-started/first-run.md", "guide/speed.md", "guide/campaigns.md",
         "guide/strength.md", "guide/calibration.md", "guide/hertz-vs-linear.md",
         "guide/indentation.md", "guide/periodic-cell.md", "guide/lab-tests.md",
         "contributing/testing.md", "theory/contacts.md"]


@pytest.mark.parametrize("name", TIMED)
def test_timings_and_measured_outputs_say_how_when_and_where(name):
    """A page quoting a timing or a measured output of a long run says, in one form, what
    measured it, when, and on what machine ("Measured with `COMMAND` ... on YYYY-MM-DD, on
    a 2-core x86_64 VM"); the figures themselves are never asserted."""
    assert MEASURED.search(page(name)), f"{name}: no 'Measured with `...` on DATE, on a ...'"
