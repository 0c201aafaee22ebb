"""The bonded-pair test of the experiments (seed, section 3, Figs. 4-5): load one bond along
displacement paths, record its force-displacement curves and failure points, and compare them
with the analytic failure surface κ = 0 in the (f_n, f_t, M) space.

This module is the public face of the envelope and re-exports its parts, which live by
concept in (the set-up, the prescribed motion and the conventions: ``driver``):

* ``geometry``: κ, ``ray_failure``, ``reference_strengths``, ``normalised_load``,
  ``Path``, the pair's geometry and the default paths;
* ``results``: ``PathResult``, ``EnvelopeResult``;
* ``driver``: ``envelope`` (and the drive of one path);
* ``figures``: ``plot_envelope``, ``plot_curves``, ``section``;
* ``outputs``: ``write_envelope`` (CSV, JSON and figures);
* ``cli``: ``make_model``, ``run_envelope``, ``add_arguments``, ``cli_envelope``,
  ``main`` (``bondem envelope``, ``python -m bondem.scenarios.bonded_pair``).

In 3D (spheres, issue 33; ``bondem envelope --dimension 3``, the set-up in ``driver3d``):

* ``geometry3d``: ``frame``, ``Pair3`` (the kinematic inversion ``pose``, ``lam_star``),
  ``pair3``, ``Path3``, ``default_paths3``, ``make_model3``;
* ``driver3d``: ``envelope3``, ``PathResult3``, ``EnvelopeResult3``;
* ``figures3d``: ``plot_envelope3``, ``plot_curves3``, ``section3``, ``write_envelope3``,
  ``run_envelope3``, ``cli_envelope3``.
"""

from __future__ import annotations

# re-exports: every name of the former single module stays importable from here
from .cli import (  # noqa: F401
    _RUN_KEYS,
    _STRENGTHS_OF,
    DEFAULT_STRENGTHS,
    add_arguments,
    cli_envelope,
    main,
    make_model,
    run_envelope,
)
from .driver import (  # noqa: F401
    _NAN_FAILURE,
    GEOMETRIC_CAP,
    _drive,
    _StopPathError,
    envelope,
)
from .driver3d import EnvelopeResult3, PathResult3, envelope3  # noqa: F401
from .figures import (  # noqa: F401
    _LABEL,
    _PLANES,
    MODE_COLORS,
    _plt,
    _save,
    _surface_points,
    plot_curves,
    plot_envelope,
    section,
)
from .figures3d import (  # noqa: F401
    cli_envelope3,
    plot_curves3,
    plot_envelope3,
    run_envelope3,
    section3,
    write_envelope3,
)
from .geometry import (  # noqa: F401
    CRITERIA,
    Path,
    _as_paths,
    _Geometry,
    _geometry,
    _plane_paths,
    default_paths,
    kappa,
    normalised_load,
    ray_failure,
    reference_strengths,
)
from .geometry3d import (  # noqa: F401
    CRITERIA3,
    Pair3,
    Path3,
    default_paths3,
    frame,
    make_model3,
    pair3,
)
from .outputs import _csv_bytes, write_envelope  # noqa: F401
from .results import (  # noqa: F401
    CURVE_FIELDS,
    EnvelopeResult,
    PathResult,
    _criterion_name,
)

if __name__ == "__main__":
    raise SystemExit(main())
