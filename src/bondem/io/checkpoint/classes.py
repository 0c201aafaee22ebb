"""The classes a checkpoint may hold, under stable names independent of the module layout
(``register``), and the state an instance is saved as (``state_of``). ``Simulation`` registers
itself (in ``bondem.simulation``): this package does not import it."""

from __future__ import annotations

import dataclasses

from ...bonds.criteria import (
    Beam,
    Elliptic,
    LinearSum,
    Paraboloid,
    TensionOnly,
    Thresholds,
    Unbreakable,
)
from ...bonds.model import BondModel, Damage, LinearElastic, Plasticity
from ...bonds.store import Bonds
from ...contact.model import Hertz, Linear, Luding
from ...materials import Material
from ...periodic_cell.control import CellControl, StrainRate, Stress
from ...state import Particles
from ...validation import BondemInputError
from ...walls import Box, Circle, Line

CLASSES: dict[str, type] = {}
NAMES: dict[type, str] = {}


def register(name: str, cls: type) -> None:
    """Allow instances of ``cls`` in checkpoints under the stable ``name`` (a new contact
    model, a scenario object): saved as their ``__getstate__`` / ``__dict__`` (dataclass
    fields for dataclasses), rebuilt without calling ``__init__`` (dataclasses: with it)."""
    if not isinstance(name, str) or not name:
        raise BondemInputError(f"register: name={name!r}: expected a non-empty string")
    if not isinstance(cls, type):
        raise BondemInputError(f"register: cls={cls!r}: expected a class")
    if CLASSES.get(name, cls) is not cls or NAMES.get(cls, name) != name:
        raise BondemInputError(f"register: {name!r} or {cls.__qualname__} is already "
                               "registered under another name")
    CLASSES[name] = cls
    NAMES[cls] = name


for _name, _cls in (("Particles", Particles), ("Bonds", Bonds), ("Material", Material),
                    ("walls.Line", Line), ("walls.Box", Box), ("walls.Circle", Circle),
                    ("contact.Linear", Linear), ("contact.Hertz", Hertz),
                    ("contact.Luding", Luding), ("bonds.BondModel", BondModel),
                    ("bonds.LinearElastic", LinearElastic), ("bonds.Damage", Damage),
                    ("bonds.Plasticity", Plasticity), ("bonds.TensionOnly", TensionOnly),
                    ("bonds.Thresholds", Thresholds), ("bonds.Elliptic", Elliptic),
                    ("bonds.Paraboloid", Paraboloid), ("bonds.Unbreakable", Unbreakable),
                    ("bonds.LinearSum", LinearSum), ("bonds.Beam", Beam),
                    ("cell.StrainRate", StrainRate), ("cell.Stress", Stress),
                    ("cell.CellControl", CellControl)):
    register(_name, _cls)


def state_of(obj) -> dict:
    """The attributes ``obj`` is saved as (a copy): dataclass fields, ``__getstate__`` or
    ``__dict__``."""
    cls = type(obj)
    if dataclasses.is_dataclass(cls):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(cls)}
    getstate = getattr(cls, "__getstate__", None)
    if getstate is not None and getstate is not getattr(object, "__getstate__", None):
        state = obj.__getstate__()
    else:
        state = vars(obj)
    if not isinstance(state, dict):
        raise BondemInputError(f"checkpoint: {cls.__qualname__}.__getstate__ must return a "
                               "dict")
    return dict(state)


def simulation_class() -> type:
    """The class registered as ``"Simulation"`` (by ``bondem.simulation``, which every
    ``import bondem`` imports)."""
    cls = CLASSES.get("Simulation")
    if cls is None:
        raise RuntimeError("checkpoint: no class is registered as 'Simulation' "
                           "(bondem.simulation registers it when it is imported)")
    return cls


def simulation_classes() -> tuple[type, ...]:
    """The classes a checkpoint's simulation may be: the 2D ``Simulation`` and every class
    registered with a ``CHECKPOINT_ENTRIES`` dict (its own manifest entries, e.g. the 3D
    ``bondem.spheres.Simulation``'s ``{"dimension": 3}``) and a
    ``_checkpoint_loaded(path, doc)`` method (its checks after loading, in place of the 2D
    ``run_state.finish``)."""
    return (simulation_class(),
            *(c for c in CLASSES.values() if isinstance(getattr(c, "CHECKPOINT_ENTRIES", None),
                                                        dict)))


def check_kind(path, doc: dict, kind: type | None) -> None:
    """Refuse, before decoding it, a checkpoint ``doc`` whose simulation is of another
    registered simulation class than ``kind`` (None: any)."""
    if kind is None:
        return
    entry = doc.get("simulation")
    name = entry.get("class") if isinstance(entry, dict) else None
    cls = CLASSES.get(name) if isinstance(name, str) else None  # else: the decoder's error
    if cls is not None and cls is not kind and cls in simulation_classes():
        raise BondemInputError(
            f"{path}: a checkpoint of a bondem.{NAMES[cls]}, not of a bondem.{NAMES[kind]}: "
            f"read it with bondem.{NAMES[cls]}.load_checkpoint")
