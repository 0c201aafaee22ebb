"""The command line of the bonded-pair envelope (``bondem envelope``): the model from plain
arguments (``make_model``), ``run_envelope``, the options (``add_arguments``), ``cli_envelope``
and ``main``."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path as _FsPath

from ...bonds import BondModel, LinearElastic, Paraboloid, TensionOnly
from ...validation import BondemInputError, positive
from .geometry import CRITERIA
from .geometry3d import CRITERIA3, OPTIONS3, add_arguments3
from .outputs import write_envelope

# ---------------------------------------------------------------------- command line
DEFAULT_STRENGTHS = {"fn_c": 2.0, "ft_c": 1.0, "m_c": 4e-4, "fc_c": math.inf}
_STRENGTHS_OF = {"tension": ("fn_c",), "paraboloid": ("fn_c", "ft_c", "m_c"),
                 "thresholds": ("fn_c", "fc_c", "ft_c", "m_c"),
                 "elliptic": ("fn_c", "fc_c", "ft_c", "m_c")}


def make_model(criterion: str = "paraboloid", fn_c: float | None = None,
               fc_c: float | None = None, ft_c: float | None = None, m_c: float | None = None,
               kn: float | None = None, kt: float | None = None, kr: float | None = None,
               damping_ratio: float = 0.0, radius: float = 1e-3) -> BondModel:
    """A brittle linear-elastic BondModel from plain arguments; criterion among "tension",
    "thresholds", "elliptic", "paraboloid". Strengths left None take DEFAULT_STRENGTHS
    (f_n^c = 2 N, f_t^c = 1 N, M^c = 4e-4 N m, f_c^c = inf); a strength the criterion does not
    have (f_c^c of the paraboloid, anything but f_n^c of tension) is refused. Stiffnesses
    left None follow from f_n^c and ``radius`` R [m] so that the bond fails in tension at
    δn = 1e-3 R (small strains): k_n = 1000 f_n^c / R, k_t = k_n / 2, k_r = k_n R² / 3 (a
    binder bridge of the disks' width)."""
    if criterion not in CRITERIA:
        raise BondemInputError(f"criterion={criterion!r}: allowed {sorted(CRITERIA)}")
    given = {k: v for k, v in (("fn_c", fn_c), ("fc_c", fc_c), ("ft_c", ft_c), ("m_c", m_c))
             if v is not None}
    extra = sorted(set(given) - set(_STRENGTHS_OF[criterion]))
    if extra:
        raise BondemInputError(f"criterion={criterion!r} has no strength {extra} (its "
                               f"strengths: {', '.join(_STRENGTHS_OF[criterion])})")
    st = DEFAULT_STRENGTHS | given
    radius = positive("radius", radius)
    kn = 1e3 * st["fn_c"] / radius if kn is None else kn
    kt = 0.5 * kn if kt is None else kt
    kr = kn * radius**2 / 3.0 if kr is None else kr
    if criterion == "tension":
        crit = TensionOnly(st["fn_c"])
    elif criterion == "paraboloid":
        crit = Paraboloid(st["fn_c"], st["ft_c"], st["m_c"])
    else:
        crit = CRITERIA[criterion](st["fn_c"], st["fc_c"], st["ft_c"], st["m_c"])
    return BondModel(law=LinearElastic(kn=kn, kt=kt, kr=kr, damping_ratio=damping_ratio),
                     criterion=crit)


def run_envelope(criterion: str = "paraboloid", fn_c: float | None = None,
                 fc_c: float | None = None, ft_c: float | None = None,
                 m_c: float | None = None, kn: float | None = None, kt: float | None = None,
                 kr: float | None = None, damping_ratio: float = 0.0, radius: float = 1e-3,
                 radius2: float | None = None, density: float = 2500.0, steps: int = 1000,
                 max_load: float = 10.0, out="results/envelope",
                 meta: dict | None = None) -> dict:
    """``bondem envelope`` with plain arguments: build the model (``make_model``, strict about
    strengths), run the default paths on a pair of radii (radius, radius2 or radius) and
    write the outputs into ``out``; returns the summary (as envelope.json)."""
    model = make_model(criterion, fn_c, fc_c, ft_c, m_c, kn, kt, kr, damping_ratio, radius)
    r2 = radius if radius2 is None else radius2
    return write_envelope(out, model, radius=(radius, r2), density=density, steps=steps,
                          max_load=max_load, meta=meta)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``bondem envelope`` (to add to a subcommand's parser); the parsed
    namespace goes to ``cli_envelope``."""
    a = parser.add_argument
    a("--criterion", choices=sorted(set(CRITERIA) | set(CRITERIA3)), default="paraboloid",
      help="linear_sum and beam: --dimension 3 only")
    a("--fn-c", type=float, default=None, help="tensile strength [N] (default 2)")
    a("--fc-c", type=float, default=None,
      help="compressive strength [N] (thresholds, elliptic; default inf)")
    a("--ft-c", type=float, default=None, help="shear strength [N] (default 1)")
    a("--m-c", type=float, default=None, help="moment strength [N m] (default 4e-4)")
    a("--kn", type=float, default=None, help="normal stiffness [N/m] (default 1000 fn_c/R)")
    a("--kt", type=float, default=None, help="tangential stiffness [N/m] (default kn/2)")
    a("--kr", type=float, default=None,
      help="rotational stiffness [N m/rad] (default kn R^2/3)")
    a("--damping-ratio", type=float, default=0.0, help="bond dashpots ζ")
    a("--radius", type=float, default=1e-3, help="radius R of particle 1 [m]")
    a("--radius2", type=float, default=None, help="radius of particle 2 [m] (default: R)")
    a("--density", type=float, default=2500.0, help="[kg/m^3]")
    a("--steps", type=int, default=1000,
      help="steps to the failure load of each path (resolution 1/steps)")
    a("--max-load", type=float, default=10.0,
      help="paths that do not fail stop at this load / reference strengths")
    a("--out", type=_FsPath, default=_FsPath("results/envelope"))
    add_arguments3(parser)  # --dimension and the options only 3D reads


_RUN_KEYS = ("criterion", "fn_c", "fc_c", "ft_c", "m_c", "kn", "kt", "kr", "damping_ratio",
             "radius", "radius2", "density", "steps", "max_load", "out")


def cli_envelope(args: argparse.Namespace | None = None, /, verbose: bool = True,
                 **options) -> dict:
    """``bondem envelope``: ``args`` parsed from ``add_arguments`` and/or keyword ``options``
    of ``run_envelope`` (keywords win). Unlike ``run_envelope`` it ignores the strengths the
    chosen criterion does not have (a parser's defaults may give all four), and lists them
    under "ignored_options" of the summary. Prints one line per path unless ``verbose`` is
    False; returns the summary (as envelope.json). ``dimension`` 3 (an option or
    ``args.dimension``) runs the 3D envelope instead (``figures3d.cli_envelope3``)."""
    dimension = options.pop("dimension", getattr(args, "dimension", 2))
    if dimension == 3:
        from .figures3d import cli_envelope3

        return cli_envelope3(args, verbose=verbose, **options)
    if dimension != 2:
        raise BondemInputError(f"dimension={dimension!r}: 2 or 3")
    given3 = sorted(k for k in OPTIONS3 if getattr(args, k, None) is not None
                    or options.get(k) is not None)
    if given3:
        raise BondemInputError(f"{', '.join(given3)}: 3D options (--dimension 3)")
    options = {k: v for k, v in options.items() if k not in OPTIONS3}
    opts = {k: v for k, v in vars(args).items() if k in _RUN_KEYS} if args is not None else {}
    unknown = sorted(set(options) - set(_RUN_KEYS))
    if unknown:
        raise TypeError(f"cli_envelope: unknown option(s) {unknown}; allowed: {_RUN_KEYS}")
    opts.update(options)
    crit = opts.get("criterion", "paraboloid")
    if crit not in CRITERIA:
        raise BondemInputError(f"criterion={crit!r}: allowed {sorted(CRITERIA)}")
    ignored = sorted(k for k in ("fn_c", "fc_c", "ft_c", "m_c")
                     if opts.get(k) is not None and k not in _STRENGTHS_OF[crit])
    for k in ignored:
        opts[k] = None
    s = run_envelope(**opts, meta={"ignored_options": ignored})
    if verbose:
        for p in s["paths"]:
            err = p["rel_error"]
            tail = f"  (rel. error {err:.2e})" if err is not None else ""
            print(f"{p['name']:>14}: {p['status']}{tail}")
        if ignored:
            print(f"ignored (not strengths of the {crit} criterion): {', '.join(ignored)}")
        print(f"results written to {s['out_dir']}/ ({', '.join(s['files'])})")
    return s


def main(argv: list[str] | None = None) -> int:
    """``python -m bondem.scenarios.bonded_pair [options]``."""
    ap = argparse.ArgumentParser(prog="bondem envelope",
                                 description="bonded-pair failure envelope (seed Fig. 5)")
    add_arguments(ap)
    try:
        cli_envelope(ap.parse_args(argv))
    except BondemInputError as e:
        print(f"bondem envelope: error: {e}", file=sys.stderr)
        return 2
    return 0

