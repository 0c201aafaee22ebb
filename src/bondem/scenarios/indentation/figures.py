"""The figures of an indentation test: the force–penetration curve (loading and unloading)
beside the broken bonds against the penetration by failure mode (``force_penetration``),
and the sample with its crack pattern and, when the bonds damage, the damage map
(``sample``). Written atomically as PNG (200 dpi) and PDF, as ``report``'s."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import report

FIGURES = ("force_penetration", "sample")  # NAME.png and NAME.pdf, as report.FIGURES


def figures(out: Path, sim, h: dict[str, np.ndarray], lab: dict) -> None:
    """``force_penetration`` and ``sample`` of the test into ``out``."""
    force_penetration(out / "force_penetration.png", h, lab, sim.thickness)
    b = sim.bonds
    damage = bool(len(b)) and bool((b.damage > 0.0).any())
    body = sim.walls[1]  # the sample and the indenter (disks thrown out are not framed)
    top = float(body.point[1]) + (0.5 * float(body.size[1]) if hasattr(body, "size")
                                  else body.radius)
    frame = (lab["x0"], lab["x0"] + lab["width0"], lab["y0"], max(top, lab["y1"]))
    report.sample_picture(out / "sample.png", sim,
                          f"indentation: {lab['n_particles']} disks, {lab['n_bonds']} bonds, "
                          f"{int(h['broken'][-1])} broken", damage=damage, frame=frame)


def force_penetration(path: Path, h: dict[str, np.ndarray], lab: dict, thickness: float):
    """The force–penetration curve (loading, unloading, F_max) beside the broken bonds by
    failure mode against the penetration (``lab``: ``indenter_shape``, ``indenter_size``;
    ``thickness`` [m] of the sample). Written as PNG and PDF; returns the figure."""
    plt = report.plt
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9.6, 3.8), layout="constrained")
    depth = 1e3 * h["penetration"]
    force = h["indenter_force"]
    turn = int(np.argmax(depth))
    ax.plot(depth[:turn + 1], force[:turn + 1], "k-", lw=1.3, label="loading")
    ax.plot(depth[turn:], force[turn:], "-", color="tab:orange", lw=1.3, label="unloading")
    k = int(np.argmax(force))
    ax.plot(depth[k], force[k], "o", color="tab:red", ms=5,
            label=f"F_max = {report.si_text(float(force[k]), 'N')}")
    ax.set_xlabel("penetration h [mm]")
    ax.set_ylabel(f"indenter force F [N] (thickness {thickness:g} m)")
    shape = "flat punch, width" if lab["indenter_shape"] == "flat" else "circle, radius"
    ax.set_title(f"(a) {shape} {1e3 * lab['indenter_size']:.3g} mm", fontsize=9)
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize=8, frameon=False)
    bx.plot(depth[:turn + 1], h["broken"][:turn + 1], "k-", lw=1.5, label="all")
    for mode, col in report.MODE_COLOURS.items():
        key = f"broken_{mode}"
        if key in h and h[key].max() > 0:
            bx.plot(depth[:turn + 1], h[key][:turn + 1], color=col, lw=1, label=mode)
    bx.set_xlabel("penetration h [mm] (loading)")
    bx.set_ylabel("broken bonds [-]")
    bx.set_ylim(bottom=0.0)
    bx.set_xlim(left=0.0)
    bx.set_title("(b) broken bonds by failure mode", fontsize=9)
    bx.legend(fontsize=8, frameon=False, title="failure mode", title_fontsize=8)
    report._save(fig, path)
    return fig
