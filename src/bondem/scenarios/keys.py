"""``bondem keys [SECTION]``: every scenario key with its type, default, allowed range and
description (unit in brackets), read from the schema itself (``schema``), so the list can
never disagree with what ``bondem run`` accepts."""

from __future__ import annotations

import difflib
import typing

from pydantic import BaseModel

from ..validation import BondemInputError
from .schema import Scenario

_BOUNDS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))


def _type_name(annotation) -> str:
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) is typing.Annotated:  # int >= 0 | "auto": the int
        return _type_name(args[0])
    if typing.get_origin(annotation) is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if args:
        return " | ".join(_type_name(a) for a in args)
    return "None" if annotation is type(None) else getattr(annotation, "__name__",
                                                              str(annotation))


def _range(field) -> str:
    parts = []
    for meta in field.metadata:
        for attr, sign in _BOUNDS:
            v = getattr(meta, attr, None)
            if v is not None:
                parts.append(f"{sign} {v:g}")
    return ", ".join(parts)


def _table(annotation):
    """The section class of a field (a table, or an optional one: ``Damage | None``)."""
    for a in (annotation, *typing.get_args(annotation)):
        if isinstance(a, type) and issubclass(a, BaseModel):
            return a
    return None


def _walk(model, prefix: str, out: list, tables: list) -> None:
    for key, f in model.model_fields.items():
        name = f"{prefix}{key}"
        sub = _table(f.annotation)
        if sub is None:
            out.append(_row(name, f))
            continue
        tables.append(name)
        if prefix:  # a sub-table (bond.damage): its own row, then its keys
            out.append(_row(name, f))
        _walk(sub, f"{name}.", out, tables)


def tables() -> list[str]:
    """Every table of the scenario, sub-tables included (``bond.damage``)."""
    found: list[str] = []
    _walk(Scenario, "", [], found)
    return found


def rows(section: str | None = None) -> list[dict]:
    """One dict per key (``key``, ``type``, ``default``, ``range``, ``description``), in the
    schema's order, sub-tables' keys included (``bond.damage.softening_ratio``);
    ``section``: only that table's (``bond``, ``bond.damage``; "top": the top-level keys;
    a key: its row). An unknown one is refused with the closest names (``difflib``)."""
    out: list[dict] = []
    found: list[str] = []
    _walk(Scenario, "", out, found)
    if section is None:
        return out
    if section == "top":
        return [r for r in out if "." not in r["key"]]
    one = [r for r in out if r["key"] == section]
    if section not in found and one:  # a key: its own row
        return one
    if section not in found:
        names = dict.fromkeys(["top", *found, *(r["key"] for r in out)])
        close = difflib.get_close_matches(section, list(names), n=3, cutoff=0.6)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        raise BondemInputError(f"section={section!r}: not a table of the scenario{hint} "
                               f"(expected one of top, {', '.join(found)})")
    return [r for r in out if r["key"].startswith(f"{section}.")]


def suggest(key: str, allowed) -> str:
    """" (did you mean 'x'?)" with the closest of ``allowed`` to ``key`` (``difflib``), or
    ""."""
    close = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _row(key: str, f) -> dict:
    default = "(required)" if f.is_required() else f.get_default(call_default_factory=True)
    if isinstance(default, BaseModel) or (default is None and _table(f.annotation)):
        default = "(a table)" if default is not None else "(a table, off unless given)"
    return {"key": key, "type": _type_name(f.annotation), "default": default,
            "range": _range(f), "description": f.description or ""}


def text(section: str | None = None) -> str:
    """The keys as aligned text lines."""
    table = rows(section)
    width = max(len(r["key"]) for r in table)
    lines = []
    for r in table:
        rng = f"  ({r['range']})" if r["range"] else ""
        lines.append(f"{r['key']:<{width}}  = {r['default']!r}{rng}  {r['description']}"
                     f"  [{r['type']}]")
    return "\n".join(lines)


def resolved_settings(sc: Scenario, lab: dict | None = None) -> dict:
    """The scenario as the run used it (``summary.json``'s ``settings``): ``sc.model_dump()``
    with the keys left null (or overridden) resolved to the values the run took, so that the
    settings never say null where a default acts, and loading them back as a scenario gives
    the same run:

    * ``contact.kt``: k_n / 2 (linear, Luding; Hertz keeps null: Mindlin's 8 G* sqrt(R* δ),
      not a constant; ``match_hertz``: computed on the packing, in ``contact_match``);
    * ``contact.damping_ratio``: ``lab.DEFAULT_DAMPING_RATIO`` (0.1) for the linear and
      Luding laws when neither it nor ``restitution`` is given; Hertz without either: 0.0
      (no dashpot); ``match_hertz`` keeps null (refused there: ``restitution`` damps both);
    * ``bond.kn``, ``bond.kt``, ``bond.kr`` with ``bond.binder_young``: null (each bond's
      stiffness comes from the binder and its radii, ``LinearElastic.from_binder``; the
      table's defaults 1e8, 4e7, 20 do not act);
    * ``indenter.size``, ``indenter.depth`` of an indentation test, from the run's ``lab``
      state (``indentation.setup``: a fifth of the width, two mean diameters) when given.

    Only the settings text changes: the run itself reads ``sc``."""
    from . import lab as L  # here, not in results: lab imports results

    out = sc.model_dump()
    c, con = out["contact"], sc.contact
    if not con.match_hertz:
        if con.law != "hertz" and con.kt is None:
            c["kt"] = 0.5 * con.kn
        if con.damping_ratio is None and con.restitution is None:
            c["damping_ratio"] = 0.0 if con.law == "hertz" else L.DEFAULT_DAMPING_RATIO
    if sc.bond.binder_young is not None:  # per bond, from the binder: the table's unused
        out["bond"].update(kn=None, kt=None, kr=None)
    if lab is not None and sc.test == "indentation":
        if "indenter_size" in lab:
            out["indenter"]["size"] = float(lab["indenter_size"])
        if "max_depth" in lab:
            out["indenter"]["depth"] = float(lab["max_depth"])
    return out
