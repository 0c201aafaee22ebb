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
from .outputs import _csv_bytes, write_envelope  # noqa: F401
from .results import (  # noqa: F401
    CURVE_FIELDS,
    EnvelopeResult,
    PathResult,
    _criterion_name,
)

if __name__ == "__main__":
    raise SystemExit(main())
