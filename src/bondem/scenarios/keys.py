"""``bondem keys [SECTION]``: every scenario key with its type, default, allowed range and
description (unit in brackets), read from the schema itself (``schema``), so the list can
never disagree with what ``bondem run`` accepts."""

from __future__ import annotations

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


def rows(section: str | None = None) -> list[dict]:
    """One dict per key (``key``, ``type``, ``default``, ``range``, ``description``), in the
    schema's order; ``section``: only that section's (or the top-level keys: "top")."""
    out = []
    sections = []
    for name, field in Scenario.model_fields.items():
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            sections.append(name)
            if section not in (None, name):
                continue
            for key, f in ann.model_fields.items():
                out.append(_row(f"{name}.{key}", f))
        elif section in (None, "top"):
            out.append(_row(name, field))
    if section is not None and section != "top" and section not in sections:
        raise BondemInputError(f"section={section!r}: expected one of top, "
                               f"{', '.join(sections)}")
    return out


def _row(key: str, f) -> dict:
    default = f.get_default(call_default_factory=True)
    if isinstance(default, BaseModel):
        default = "(a table)"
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
