"""Print-ready figures (issue 27, point 4), built from small synthetic histories (no
simulation run): every strain axis starts at the data, the modulus line never reaches
before the first strain, nothing (title, labels, tick labels, legend) lies outside the
figure, every axis is labelled with its unit in brackets, tick labels do not overlap; the
Mohr plot is framed on its circles, the Brazilian test is force against displacement, the
simple-shear pre-peak branch has a panel of its own."""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from bondem.campaign import calibrate_figures, strength_figures
from bondem.scenarios import report
from bondem.scenarios.indentation import figures as indentation_figures

UNIT = re.compile(r"\[[^\]]+\]")


def _texts(fig):
    """Every visible, non-empty text artist a reader sees: titles, axis labels, the tick
    labels of ticks inside the view, legends (whole box)."""
    out = [t for t in (fig._suptitle,) if t is not None and t.get_text()]
    for ax in fig.axes:
        out += [t for t in (ax.title, ax._left_title, ax._right_title, ax.xaxis.label,
                            ax.yaxis.label) if t.get_visible() and t.get_text()]
        for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            lo, hi = min(lo, hi), max(lo, hi)
            for tick in axis.get_major_ticks():
                loc = tick.get_loc()
                if lo <= loc <= hi and tick.label1.get_visible() and tick.label1.get_text():
                    out.append(tick.label1)
                if lo <= loc <= hi and tick.label2.get_visible() and tick.label2.get_text():
                    out.append(tick.label2)
        if ax.get_legend() is not None:
            out.append(ax.get_legend())
    out += list(fig.legends)
    return out


def check_figure(fig) -> None:
    """The automatic print checks: inside the figure, labelled with units, no overlapping
    tick labels."""
    FigureCanvasAgg(fig)  # the figure is closed once saved: draw it on a canvas of its own
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    box = fig.bbox
    for t in _texts(fig):
        e = t.get_window_extent(r)
        name = t.get_text() if hasattr(t, "get_text") else type(t).__name__
        assert (e.x0 >= box.x0 - 1 and e.y0 >= box.y0 - 1 and e.x1 <= box.x1 + 1
                and e.y1 <= box.y1 + 1), f"{name!r} outside the figure: {e} vs {box}"
    for ax in fig.axes:
        if not ax.get_visible() or ax.name == "3d":
            continue
        for axis, label in ((ax.xaxis, ax.get_xlabel()), (ax.yaxis, ax.get_ylabel())):
            shown = [t for t in axis.get_ticklabels() if t.get_text()]
            if shown and axis.get_visible():
                assert UNIT.search(label), f"axis label {label!r} has no [unit]"
        for axis, lim in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            lo, hi = min(lim), max(lim)
            for side in ("label1", "label2"):
                labels = [getattr(tick, side) for tick in axis.get_major_ticks()
                          if lo <= tick.get_loc() <= hi]
                boxes = [t.get_window_extent(r) for t in labels
                         if t.get_visible() and t.get_text()]
                for a, b in zip(boxes, boxes[1:], strict=False):
                    assert not a.overlaps(b), f"tick labels overlap on {ax.get_title()!r}"


def _lines_from(ax, start: float) -> None:
    """No line of ``ax`` (the modulus line included) reaches before strain ``start``, and
    the axis starts there."""
    assert ax.get_xlim()[0] >= start - 1e-12
    for line in ax.get_lines():
        xd = np.asarray(line.get_xdata(), float)
        if xd.size:
            assert np.nanmin(xd) >= start - 1e-12, line.get_label()


def history(test: str, n: int = 200, top: float = 0.02, peak: float = 0.0059) -> dict:
    """A made-up history: the load rises linearly to a peak, then softens to 60 %."""
    e = np.linspace(0.0, top, n)
    rise = np.minimum(e / peak, 1.0)
    soft = np.clip(1.0 - 0.4 * (e - peak) / (top - peak), 0.6, 1.0)
    q = 4e5 * np.where(e <= peak, rise, soft)
    h = {"axial_strain": e, "axial_stress": q, "broken": 50.0 * np.clip(e / top, 0, 1) ** 2,
         "broken_tension": 30.0 * np.clip(e / top, 0, 1) ** 2,
         "broken_shear": 20.0 * np.clip(e / top, 0, 1) ** 2}
    if test in ("biaxial", "periodic_biaxial"):
        h.update(lateral_stress=np.full(n, 1e5), deviator=q, axial_stress=q + 1e5,
                 volumetric_strain=0.2 * e - 30.0 * e ** 2)
    if test == "simple_shear":
        h.update(normal_stress=np.full(n, 5e4), volumetric_strain=-0.1 * e)
    return h


def modulus(h: dict, window=(0.1, 0.5)) -> dict:
    """A fit as ``results.modulus_fit`` gives one: its line meets σ = 0 before ε = 0 when
    the curve starts under load (σ1 = σ3 at ε = 0)."""
    e, s = h["axial_strain"], h["axial_stress"]
    k = int(np.argmax(s))
    slope = (s[k] - s[0]) / (e[k] - e[0])
    b = float(s[0])
    return {"modulus": float(slope), "poisson": 0.2, "intercept": b, "window": window,
            "strain_range": (-b / slope, (s[k] - b) / slope)}


def failure_of(h: dict, key: str = "axial_stress") -> dict:
    s = h.get("deviator", h[key])
    k = int(np.argmax(s))
    j = k + int(np.argmax(s[k:] <= 0.8 * s[k]))
    return {"strain_at_strength": float(h["axial_strain"][k]), "strength": float(s[k]),
            "strain": float(h["axial_strain"][j]), "load": float(s[j])}


@pytest.mark.parametrize("test", ["uniaxial", "biaxial", "periodic_biaxial", "tension",
                                  "simple_shear"])
def test_stress_strain_starts_at_the_data_and_fits_the_page(tmp_path, test):
    h = history(test)
    fit = modulus(h) if test != "biaxial" else modulus({"axial_strain": h["axial_strain"],
                                                        "axial_stress": h["axial_stress"]})
    assert fit["strain_range"][0] < 0.0 or test not in ("biaxial", "periodic_biaxial")
    fig = report.stress_strain(tmp_path / "s.png", test, h, failure=failure_of(h), fit=fit)
    assert (tmp_path / "s.png").stat().st_size > 10_000 and (tmp_path / "s.pdf").exists()
    check_figure(fig)
    for ax in fig.axes:
        if ax.get_xlabel() or ax.get_lines():
            _lines_from(ax, 0.0)
    main = fig.axes[0]
    cyan = [ln for ln in main.get_lines() if ln.get_label().startswith(("E =", "G ="))]
    assert len(cyan) == 1  # the modulus line, from the first strain on
    assert min(cyan[0].get_xdata()) == pytest.approx(0.0, abs=1e-12)


def test_simple_shear_pre_peak_branch_has_its_own_panel(tmp_path):
    """τ peaks at γ = 0.3 % of a run to 12 %: on the whole run's axis the pre-peak branch is
    a vertical line; its panel spans ZOOM × γ_peak, where the branch fills the width."""
    h = history("simple_shear", n=600, top=0.12, peak=0.003)
    fig = report.stress_strain(tmp_path / "s.png", "simple_shear", h,
                               failure=failure_of(h), fit=modulus(h))
    zoom = next(ax for ax in fig.axes if ax.get_title().startswith("pre-peak"))
    lo, hi = zoom.get_xlim()
    assert lo == 0.0 and hi == pytest.approx(report.ZOOM * 0.003, rel=0.05)
    # the rise from 0 to the peak covers a third of the panel's width (not 2.5 % of it)
    assert 0.003 / (hi - lo) > 0.3
    check_figure(fig)


def test_brazilian_is_force_against_displacement(tmp_path):
    h = history("brazilian", top=0.004, peak=0.002)
    lab = {"diameter": 0.04, "width0": 0.04}
    fig = report.stress_strain(tmp_path / "s.png", "brazilian", h, failure=failure_of(h),
                               lab=lab, thickness=1.0)
    ax = fig.axes[0]
    assert ax.get_xlabel().startswith("platen displacement δ [mm]")
    assert ax.get_ylabel().startswith("platen force F [kN]")
    line = ax.get_lines()[0]
    # δ = ε D [mm], F = σ_t π D t / 2 [kN]
    assert max(line.get_xdata()) == pytest.approx(1e3 * 0.004 * 0.04)
    assert max(line.get_ydata()) == pytest.approx(4e5 * math.pi * 0.04 * 1.0 / 2 / 1e3, rel=0.01)
    check_figure(fig)
    fig = report.broken_bonds(tmp_path / "b.png", h, "brazilian", lab=lab, thickness=1.0)
    assert fig.axes[0].get_xlabel().startswith("platen displacement δ [mm]")
    check_figure(fig)
    # without the geometry: the splitting stress against δ/D, never "axial strain"
    fig = report.stress_strain(tmp_path / "t.png", "brazilian", h)
    assert "axial strain" not in fig.axes[0].get_xlabel()
    check_figure(fig)


def test_fit_segment_is_clipped_to_the_data():
    fit = {"modulus": 1e8, "intercept": 1e5, "strain_range": (-1e-3, 5e-3)}
    assert report.fit_segment(fit, 0.0, 0.02, 0.0, 4e5) == (0.0, 3e-3)
    assert report.fit_segment(fit, 0.01, 0.02, 0.0, 4e5) is None


def test_broken_bonds_figure(tmp_path):
    fig = report.broken_bonds(tmp_path / "b.png", history("uniaxial"), "uniaxial")
    check_figure(fig)
    _lines_from(fig.axes[0], 0.0)


def test_indentation_force_penetration_figure(tmp_path):
    h_ = np.linspace(0.0, 2e-3, 100)
    depth = np.concatenate([h_, h_[::-1][1:]])
    force = np.concatenate([5e3 * h_ / 2e-3, np.linspace(5e3, 0.0, 99)])
    h = {"penetration": depth, "indenter_force": force,
         "broken": np.linspace(0.0, 40.0, depth.size),
         "broken_tension": np.linspace(0.0, 40.0, depth.size)}
    fig = indentation_figures.force_penetration(
        tmp_path / "f.png", h, {"indenter_shape": "circle", "indenter_size": 6e-3}, 1.0)
    check_figure(fig)
    for ax in fig.axes:
        assert ax.get_xlim()[0] == 0.0


# ---------------------------------------------------------------- bondem strength
def strength_block() -> dict:
    """A strength result (``strength.fit`` of three confinements) as ``bondem strength``
    hands it to its figures."""
    from bondem.campaign import strength

    s3 = np.array([1e5, 2e5, 4e5])
    s1 = strength.envelope(1e5, 30.0, s3)
    f = strength.fit(s1, s3)
    pts = [{"confining_stress_Pa": float(a), "sigma1_Pa": float(b), "sigma3_Pa": float(a)}
           for a, b in zip(s3, s1, strict=True)]
    return {"peak": {"points": pts, "fit": f}}


def test_mohr_plot_is_framed_on_its_circles(tmp_path):
    """Before: aspect equal with the data limits adjusted, half the axes empty above the
    circles. Now: σ from the origin (c in view) to the largest σ1, τ from 0 to the largest
    radius (the upper halves: the convention), each with a 5 % margin."""
    block = strength_block()
    fig = strength_figures._mohr("biaxial", block, tmp_path / "m.png")
    check_figure(fig)
    ax = fig.axes[0]
    s1 = max(p["sigma1_Pa"] for p in block["peak"]["points"])
    radius = max(0.5 * (p["sigma1_Pa"] - p["sigma3_Pa"]) for p in block["peak"]["points"])
    lo, hi = ax.get_xlim()
    bottom, top = ax.get_ylim()
    assert bottom == 0.0 and radius < top <= 1.15 * radius
    assert lo <= 0.0 and s1 < hi <= s1 + 0.1 * 2 * radius
    assert ax.get_aspect() == 1.0
    fig = strength_figures._qp("biaxial", block, tmp_path / "q.png")
    check_figure(fig)


# ---------------------------------------------------------------- bondem calibrate
def calibration_result(n: int = 12, log: bool = True, parameters: int = 1):
    rng = np.random.default_rng(3)
    P = [SimpleNamespace(key=("bond.fn_c", "bond.ft_c")[k], log=log, low=60.0, high=400.0,
                         from_unit=lambda u: 60.0 * (400.0 / 60.0) ** u)
         for k in range(parameters)]
    T = [SimpleNamespace(name="UCS", key="peak_stress_Pa", value=1.8e5, spread=1e4)]
    X = rng.random((n, parameters))
    values = [{p.key: float(p.from_unit(x[k])) for k, p in enumerate(P)} for x in X]
    mean = np.array([[1e3 * v[P[0].key]] for v in values])
    return SimpleNamespace(parameters=P, targets=T, values=values, mean=mean,
                           sd=0.05 * mean, iteration=np.repeat(np.arange(3), n // 3),
                           best=int(np.argmin(np.abs(mean[:, 0] - 1.8e5))), surrogate=None,
                           X=X, misfit=np.abs(mean[:, 0] - 1.8e5) / 1e4)


@pytest.mark.parametrize("parameters", [1, 2])
def test_calibration_sensitivity_title_and_log_ticks_fit(tmp_path, parameters):
    """Before: the title ran past a one-parameter figure (3.2 in wide) and the log axis over
    less than a decade labelled its minor ticks on top of each other."""
    res = calibration_result(parameters=parameters)
    assert calibrate_figures.sensitivity(res, tmp_path / "s.png").stat().st_size > 5_000
    fig = calibrate_figures.sensitivity_figure(res)
    check_figure(fig)
    ax = fig.axes[0]
    ticks = [t for t in ax.get_xticks() if 60.0 <= t <= 400.0]
    assert 2 <= len(ticks) <= 4 and ticks == [100.0, 200.0]
    fig = calibrate_figures.misfit_figure(res)
    check_figure(fig)


def test_log_ticks_choose_a_readable_set():
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.set_xscale("log")
    assert calibrate_figures.log_ticks(ax.xaxis, 1e3, 1e9) == [1e3, 1e5, 1e7, 1e9]
    assert calibrate_figures.log_ticks(ax.xaxis, 1.5e5, 9e5) == [2e5, 5e5]
    assert calibrate_figures.log_ticks(ax.xaxis, 2e-3, 3e-1) == [1e-2, 1e-1]
    assert calibrate_figures.log_ticks(ax.xaxis, 1.1, 1.9) == [1.1, 1.9]
    plt.close(fig)
