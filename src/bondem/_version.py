"""The version of bondem, in a module of its own: a module that needs it (checkpoints, run
logs) imports it from here, not from the package, whose ``__init__`` imports everything."""

__version__ = "0.1.0"
