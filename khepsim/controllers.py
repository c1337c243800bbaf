"""Resolving a controller from a name or a file given on the command line.

khepsim knows nothing of fuzzy logic: besides its own Braitenberg vehicle it asks the
loaders registered under the entry-point group ``khepsim.controllers`` (the
``controllers`` package registers one for rule-set and genome files), and it accepts
``module:attribute`` for any Python callable or factory.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from importlib.metadata import entry_points

from .braitenberg import Braitenberg

BUILTIN = {"braitenberg": Braitenberg}


class ControllerError(ValueError):
    """A controller spec that names nothing loadable."""


def load_controller(spec: str) -> Callable:
    """A controller from ``spec``: "braitenberg", "module:attr", or anything a loader takes.

    Loaders are tried in name order; each returns a controller or raises
    FileNotFoundError / ValueError (a message the user can act on).
    """
    if spec in BUILTIN:
        return BUILTIN[spec]()
    if ":" in spec and not spec.startswith((".", "/")):
        module, _, attr = spec.partition(":")
        try:
            obj = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise ControllerError(f"{spec}: cannot import {attr!r} from {module!r}: {exc}") from exc
        return obj() if isinstance(obj, type) else obj
    errors = []
    for ep in sorted(entry_points(group="khepsim.controllers"), key=lambda e: e.name):
        try:
            return ep.load()(spec)
        except (FileNotFoundError, ValueError) as exc:
            errors.append(str(exc))
    known = ", ".join(sorted(BUILTIN))
    detail = f" ({'; '.join(errors)})" if errors else ""
    raise ControllerError(f"{spec}: not a known controller ({known}), module:attr, "
                          f"rule-set or genome file{detail}")
