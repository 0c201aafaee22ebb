"""Outputs and checkpoints.

* ``atomic_write`` / ``atomic_file`` / ``atomic_path`` (``bondem.io.atomic``): every file
  bondem writes is written to a temporary file in the same folder, fsynced and renamed.
* ``bondem.io.checkpoint``: ``save(path, sim, extra)`` / ``load(path)``, a documented
  ``.npz`` + JSON format (no pickle) from which a run resumes bitwise.
* ``bondem.io.vtk``: ``write_frame(sim, folder, index)`` and ``PvdSeries`` for ParaView.

The two submodules are imported on first use (``bondem.io.vtk`` imports meshio).
"""

from __future__ import annotations

import importlib

from .atomic import atomic_file, atomic_path, atomic_write, json_safe, write_json, write_png

_LAZY = ("checkpoint", "vtk")


def __getattr__(name: str):
    if name in _LAZY:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["atomic_file", "atomic_path", "atomic_write", "checkpoint", "json_safe", "vtk",
           "write_json", "write_png"]
