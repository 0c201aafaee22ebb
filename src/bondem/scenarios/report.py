"""Figures and tables of a laboratory test: stress–strain curve with breaks by mode, broken
bonds against strain, and the sample with its bonds coloured by state (the crack pattern).
Every file is written atomically."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from ..io import atomic_write, write_png  # noqa: E402

MODE_COLOURS = {"tension": "tab:red", "compression": "k", "shear": "tab:blue",
                "moment": "tab:green", "mixed": "tab:purple"}
STRESS_LABEL = {"uniaxial": "axial stress σ1 [Pa] (compression +)",
                "biaxial": "axial stress σ1 [Pa] (compression +)",
                "brazilian": "splitting stress 2F/(πDt) [Pa]",
                "tension": "tensile stress [Pa]"}


def _save(fig, path: Path, **kw) -> None:
    write_png(path, fig, **kw)


def write_csv(path: Path, columns: list[str], rows) -> None:
    """A CSV with a header; floats written with repr (round-trip exact)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([repr(float(v)) if isinstance(v, float | np.floating) else v for v in row])
    atomic_write(path, buf.getvalue().encode())


def stress_strain(path: Path, test: str, h: dict[str, np.ndarray]) -> None:
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot(h["axial_strain"], h["axial_stress"], "k-", lw=1.5, label="stress")
    ax.set_xlabel("axial strain [-]")
    ax.set_ylabel(STRESS_LABEL[test])
    ax2 = ax.twinx()
    for mode, col in MODE_COLOURS.items():
        key = f"broken_{mode}"
        if key in h and h[key].max() > 0:
            ax2.plot(h["axial_strain"], h[key], color=col, lw=1, ls="--",
                     label=f"broken: {mode}")
    ax2.set_ylabel("broken bonds")
    fig.legend(loc="upper left", fontsize=8, bbox_to_anchor=(0.12, 0.88))
    ax.set_title(f"{test} test")
    fig.tight_layout()
    _save(fig, path, dpi=110)


def broken_bonds(path: Path, h: dict[str, np.ndarray]) -> None:
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(h["axial_strain"], h["broken"], "k-", lw=1.5, label="all")
    for mode, col in MODE_COLOURS.items():
        key = f"broken_{mode}"
        if key in h and h[key].max() > 0:
            ax.plot(h["axial_strain"], h[key], color=col, lw=1, label=mode)
    ax.set_xlabel("axial strain [-]")
    ax.set_ylabel("broken bonds")
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path, dpi=110)


def sample_picture(path: Path, sim, title: str = "") -> None:
    """Disks, intact bonds (grey) and broken bonds coloured by failure mode."""
    p, b = sim.particles, sim.bonds
    fig, ax = plt.subplots(figsize=(5, 7))
    ax.add_collection(PatchCollection([Circle(c, r) for c, r in zip(p.x, p.radius,
                                                                    strict=True)],
                                      facecolor="0.92", edgecolor="0.75", linewidth=0.2))
    if len(b):
        seg = np.stack([p.x[b.i], p.x[b.j]], axis=1)
        intact = b.intact
        ax.add_collection(LineCollection(seg[intact], colors="0.55", linewidths=0.3))
        modes = b.mode
        for mode, col in MODE_COLOURS.items():
            sel = (~intact) & (modes == mode)
            if sel.any():
                ax.add_collection(LineCollection(seg[sel], colors=col, linewidths=1.4,
                                                 label=f"{mode} ({int(sel.sum())})"))
    pad = 2.0 * float(p.radius.max())
    ax.set_xlim(float(p.x[:, 0].min()) - pad, float(p.x[:, 0].max()) + pad)
    ax.set_ylim(float(p.x[:, 1].min()) - pad, float(p.x[:, 1].max()) + pad)
    ax.set_aspect("equal")
    if len(b) and (~b.intact).any():
        ax.legend(loc="upper right", fontsize=7, title="broken bonds", title_fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    _save(fig, path, dpi=120, bbox_inches="tight")
