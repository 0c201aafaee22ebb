"""The deformable periodic cell (2D): ``cell`` (its state array, the SLLOD formulation, the
image shifts and the helpers the step kernels call), ``control`` (mixed strain-rate / stress
control per component: ``StrainRate``, ``Stress``), ``neighbors`` (the neighbour search with
the stencil wrapped around the cell) and ``view`` (``Simulation.set_cell`` and the
``sim.cell`` view).

This ``__init__`` imports nothing: the step kernels import ``cell`` without loading the
control (which imports the engine's cache).
"""
