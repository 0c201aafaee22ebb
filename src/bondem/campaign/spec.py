"""A campaign file: a base scenario and what varies, expanded into resolved cases.

A campaign file (TOML) has the top-level keys

* ``name`` (default: the file's stem);
* ``scenario``: the base scenario file, relative to the campaign file (default: the built-in
  defaults, as ``bondem run`` without a file);
* ``[set]``: changes to the base for every case, any scenario key (``sample.width = 0.03``);
* ``[[vary]]``: blocks of assignments (``bondem.campaign.designs``: grid, zip, cases, sobol,
  lhs), combined as a product in file order;
* ``[replicas]``: ``count = N`` (packing seeds ``seed``, ``seed + 1``, ... from the case's
  seed) or ``seeds = [...]``; every case is run once per seed (innermost).

Each case is the base with ``[set]``, its assignments and its seed applied, validated by the
scenario schema (``bondem.scenarios.schema``) into the resolved scenario, and keyed by the
SHA-256 of that scenario as canonical JSON (sorted keys), less the keys that change no
result: ``threads`` (the campaign's: one numba thread per worker by default) and
``output.vtk_every``, ``output.checkpoint_every``, ``output.plots``. A key the schema does not
know is an error before anything runs; a value the schema refuses makes that case *failed*
(with the schema's message) and the others run. Cases that resolve to one scenario are run
once (the first is kept).

A campaign of more than ``max_cases`` cases (``MAX_CASES`` by default; ``bondem sweep
--max-cases``) is refused before anything is expanded: its size is the product of the
blocks' sizes (``designs.size``: a grid's is the product of its lists' lengths, a draw's its
count) and the replica count, computed from the counts as written.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from ..scenarios import schema
from ..validation import BondemInputError
from . import designs

TOP_LEVEL = ("name", "scenario", "set", "vary", "replicas")
# keys of a resolved scenario that change no result: left out of the case key
NOT_HASHED = ("threads", "output.vtk_every", "output.checkpoint_every", "output.plots")
# keys added to the schema after campaigns were keyed, and the value that means "as before"
ADDED_OFF = {"contact.match_hertz": False, "sample.compaction_contact": None}
CASES = "cases"  # the folder of the case folders, in the campaign's output folder
KEY_CHARS = 16  # a case folder is named by the first characters of its key
MAX_CASES = 100_000  # the largest campaign expanded unless asked (bondem sweep --max-cases)


@dataclass
class Case:
    """One case: ``values`` its varied keys (dotted) as assigned; ``scenario`` the resolved
    scenario (``Scenario.model_dump()``) or None where the schema refused it (``error``)."""

    index: int
    values: dict[str, Any]
    replica: int | None
    key: str
    scenario: dict | None = None
    error: str | None = None

    @property
    def folder(self) -> str:
        """The case folder, relative to the campaign's output folder."""
        return f"{CASES}/{self.key[:KEY_CHARS]}"

    @property
    def seed(self) -> int | None:
        if self.scenario is not None:
            return self.scenario["seed"]
        seed = self.values.get("seed")
        return seed if isinstance(seed, int) else None

    def value(self, key: str) -> Any:
        """The case's value of a dotted key: the resolved one, else as assigned."""
        if self.scenario is not None:
            d: Any = self.scenario
            for part in key.split("."):
                if not isinstance(d, dict) or part not in d:
                    return self.values.get(key)
                d = d[part]
            return d
        return self.values.get(key)


@dataclass
class Campaign:
    name: str
    source: str
    base: dict  # the raw base scenario with [set] applied
    varied: list[str]  # the varied keys, in order of first appearance
    cases: list[Case] = field(default_factory=list)
    duplicates: int = 0  # cases that resolved to the scenario of an earlier case


def read_toml(path: str | Path, what: str = "campaign") -> dict:
    """The parsed TOML file ``path``; a missing or unreadable file, or bad TOML, is a
    ``BondemInputError`` naming the ``what`` file."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BondemInputError(f"{path}: no such {what} file") from None
    except tomllib.TOMLDecodeError as e:
        raise BondemInputError(f"{path}: not valid TOML ({e})") from None
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise BondemInputError(f"{path}: cannot read the {what} file ({e})") from None


def load(path: str | Path, overrides: list[str] | None = None,
         max_cases: int = MAX_CASES) -> Campaign:
    """Read a campaign file and expand it; ``overrides`` (``key=value`` strings, as
    ``--set``) change the base of every case after the file's ``[set]``; a campaign of more
    than ``max_cases`` cases is refused (``BondemInputError``) before it is expanded."""
    path = Path(path)
    data = read_toml(path)
    return expand(data, source=str(path), root=path.parent, name=path.stem,
                  overrides=overrides, max_cases=max_cases)


def expand(data: dict, source: str = "campaign", root: str | Path = ".",
           name: str = "campaign", overrides: list[str] | None = None,
           max_cases: int = MAX_CASES) -> Campaign:
    """Expand campaign data (the parsed TOML) into its cases (at most ``max_cases``: see
    the module's text)."""
    if not isinstance(max_cases, int) or isinstance(max_cases, bool) or max_cases < 1:
        raise BondemInputError(f"--max-cases {max_cases!r}: expected an integer >= 1")
    unknown = sorted(set(data) - set(TOP_LEVEL))
    if unknown:
        raise BondemInputError(f"{source}: unknown key '{unknown[0]}'; allowed here: "
                               f"{', '.join(TOP_LEVEL)}")
    name = data.get("name", name)
    if not isinstance(name, str) or not name:
        raise BondemInputError(f"{source}: name={name!r}: expected a non-empty string")
    base = _base(data.get("scenario"), Path(root), source)
    sets = data.get("set", {})
    if not isinstance(sets, dict):
        raise BondemInputError(f"{source}: set={sets!r}: expected a table of scenario keys")
    for k, v in designs.flatten(sets).items():
        check_key(k, f"{source}: set")
        _assign(base, k, v)
    for item in overrides or []:
        parts, value = schema.parse_override(item)
        check_key(".".join(parts), "--set")
        _assign(base, ".".join(parts), value)
    vary = data.get("vary", [])
    if isinstance(vary, dict):
        vary = [vary]
    if not isinstance(vary, list):
        raise BondemInputError(f"{source}: vary: expected [[vary]] blocks")
    check_size(vary, data.get("replicas"), source, max_cases)
    blocks = [designs.expand(b, f"{source}: vary[{i}]") for i, b in enumerate(vary)]
    varied: list[str] = []
    for b in blocks:
        for assignment in b:
            for k in assignment:
                if k not in varied:
                    check_key(k, f"{source}: vary")
                    varied.append(k)
    seeds = _replicas(data.get("replicas"), source, "seed" in varied)
    camp = Campaign(name=name, source=source, base=base, varied=varied)
    seen: set[str] = set()
    for combo in itertools.product(*blocks) if blocks else [()]:
        values: dict[str, Any] = {}
        for part in combo:
            values.update(part)
        for replica, seed in enumerate(seeds or [None]):
            case_values = dict(values)
            if seed is not None:
                start = case_values.get("seed", base.get("seed", schema.Scenario().seed))
                case_values["seed"] = seed if seeds.explicit else start + seed
            case = resolve(base, case_values, len(camp.cases),
                           replica if seed is not None else None)
            if case.key in seen:
                camp.duplicates += 1
                continue
            seen.add(case.key)
            camp.cases.append(case)
    return camp


def check_size(vary: list, replicas: Any, source: str, max_cases: int) -> int:
    """The number of cases of the blocks ``vary`` times the replicas (before duplicates are
    dropped), counted without expanding anything; refused above ``max_cases``."""
    sizes = [designs.size(b, f"{source}: vary[{i}]") for i, b in enumerate(vary)]
    n_rep = 1
    if isinstance(replicas, dict) and "count" in replicas:
        n_rep = replicas["count"]
        if not isinstance(n_rep, int) or isinstance(n_rep, bool) or n_rep < 1:
            raise BondemInputError(f"{source}: replicas.count={n_rep!r}: expected an "
                                   "integer >= 1")
    elif isinstance(replicas, dict) and isinstance(replicas.get("seeds"), list):
        n_rep = max(1, len(replicas["seeds"]))
    total = math.prod(sizes) * n_rep
    if total > max_cases:
        parts = [f"vary[{i}]: {n:,}" for i, n in enumerate(sizes)]
        parts += [f"replicas: {n_rep:,}"] if n_rep > 1 else []
        raise BondemInputError(f"{source}: the campaign has {total:,} cases "
                               f"({' x '.join(parts)}), more than --max-cases "
                               f"{max_cases:,}; make it smaller or raise --max-cases")
    return total


class _Seeds(list):
    explicit = False  # True: the seeds themselves; False: offsets from each case's seed


def _replicas(table: Any, source: str, seed_varied: bool) -> _Seeds | None:
    if table is None:
        return None
    where = f"{source}: replicas"
    if not isinstance(table, dict) or len(table) != 1 or not {"count", "seeds"} & set(table):
        raise BondemInputError(f"{where}: expected count = N or seeds = [...]")
    if seed_varied:
        raise BondemInputError(f"{where}: 'seed' is varied in [[vary]] too; give the seeds in "
                               "one place")
    out = _Seeds()
    if "count" in table:
        n = table["count"]
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise BondemInputError(f"{where}.count={n!r}: expected an integer >= 1")
        out.extend(range(n))
        return out
    seeds = table["seeds"]
    if (not isinstance(seeds, list) or not seeds
            or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                       for s in seeds)):
        raise BondemInputError(f"{where}.seeds={seeds!r}: expected a list of integers >= 0")
    out.explicit = True
    out.extend(seeds)
    return out


def _base(scenario: Any, root: Path, source: str) -> dict:
    if scenario is None:
        return {}
    if not isinstance(scenario, str):
        raise BondemInputError(f"{source}: scenario={scenario!r}: expected the path of a "
                               "scenario file (relative to the campaign file)")
    path = Path(scenario)
    path = path if path.is_absolute() else root / path
    schema.load(path)  # the base itself must be valid: its errors name its own file
    return tomllib.loads(path.read_text(encoding="utf-8"))


def _assign(data: dict, key: str, value: Any) -> None:
    d = data
    parts = key.split(".")
    for k in parts[:-1]:
        if not isinstance(d.get(k), dict):
            d[k] = {}
        d = d[k]
    d[parts[-1]] = copy.deepcopy(value)


def check_key(key: str, where: str) -> None:
    """Refuse a dotted key that the scenario schema does not have (naming what is allowed),
    and ``threads`` (the campaign sets it)."""
    if key == "threads":
        raise BondemInputError(f"{where}: 'threads' is the campaign's (bondem sweep "
                               "--threads-per-worker), not a case's")
    section: type[BaseModel] | None = schema.Scenario
    parts = key.split(".")
    for k, part in enumerate(parts):
        if section is None:
            raise BondemInputError(f"{where}: '{'.'.join(parts[:k])}' is not a section "
                                   f"(in '{key}')")
        fields = section.model_fields
        if part not in fields:
            prefix = ".".join(parts[:k])
            here = f" in [{prefix}]" if prefix else ""
            raise BondemInputError(f"{where}: unknown scenario key '{key}'; allowed{here}: "
                                   f"{', '.join(sorted(fields))}")
        ann = fields[part].annotation
        section = next((a for a in getattr(ann, "__args__", (ann,))
                        if isinstance(a, type) and issubclass(a, BaseModel)), None)


def resolve(base: dict, values: dict[str, Any], index: int = 0,
            replica: int | None = None) -> Case:
    """The case of ``base`` with ``values`` (dotted keys) applied: resolved and keyed, or
    carrying the schema's message."""
    data = copy.deepcopy(base)
    data.pop("threads", None)
    for k, v in values.items():
        _assign(data, k, v)
    try:
        sc = schema.validate(data, "case")
    except BondemInputError as e:
        raw = _canonical({"invalid": data})
        return Case(index, dict(values), replica, hashlib.sha256(raw).hexdigest(),
                    error=str(e))
    resolved = sc.model_dump()
    return Case(index, dict(values), replica, scenario_key(resolved), scenario=resolved)


def scenario_key(scenario: dict) -> str:
    """SHA-256 (hex) of a resolved scenario (``model_dump()``) as canonical JSON, less the
    keys of ``NOT_HASHED``, the ``[indenter]`` of a test without one (a section the test
    never reads) and the ``ADDED_OFF`` keys at their old meaning: the keys of earlier
    campaigns stay valid."""
    d = copy.deepcopy(scenario)
    if d.get("test") != "indentation":
        d.pop("indenter", None)
    for key, default in ADDED_OFF.items():  # a key added later, at its default: no change
        section, name = key.split(".")
        if d.get(section, {}).get(name, default) == default:
            d.get(section, {}).pop(name, None)
    for key in NOT_HASHED:
        parts = key.split(".")
        node = d
        for p in parts[:-1]:
            node = node.get(p, {})
        node.pop(parts[-1], None)
    return hashlib.sha256(_canonical(d)).hexdigest()


def _canonical(obj: Any) -> bytes:
    # floats in Python's shortest round-trip repr; inf as "Infinity" (allow_nan)
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True,
                      default=str).encode()
