"""Resolving a controller from a name or a file given on the command line.

khepsim knows nothing of fuzzy logic: besides its own Braitenberg vehicle it asks the
loaders registered under the entry-point group ``khepsim.controllers`` (the
``controllers`` package registers one for rule-set and genome files), and it accepts
``module:attribute`` for any Python callable or factory.

A controller is a callable ``controller(readings (8,)) -> (v0, v1)``: eight IR readings in
[0, 1023] to two finite wheel commands.
"""

from __future__ import annotations

import importlib
import inspect
import math
import os
from collections.abc import Callable
from importlib.metadata import entry_points

import numpy as np

from .braitenberg import Braitenberg
from .textfile import TextFileError, check_file

BUILTIN = {"braitenberg": Braitenberg}
# Controller files larger than this are refused before a loader reads them. The largest
# legitimate ones are a run's pareto.json or hall_of_fame.json (about 2 kB per member: a
# front of thousands is a few MB); a shipped genome file is 15 kB, a rule set 4 kB.
MAX_CONTROLLER_BYTES = 16 * 2**20


class ControllerError(ValueError):
    """A controller spec that names nothing loadable."""


def _name(spec: str) -> str:
    """The spec as messages show it: quoted if it holds a newline or another control
    character (the message must stay one line), cut short if long."""
    shown = spec if spec.isprintable() else repr(spec)
    return shown if len(shown) <= 200 else shown[:197] + "..."


def _first_line(exc: BaseException) -> str:
    """An exception's message, first line only (a RuleSyntaxError adds the source line)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _check_callable(obj: object, spec: str) -> Callable:
    """``obj`` if it behaves as a controller on one probe (zero readings), else an error.

    The probe runs the user's code once before the episode; a stateful controller gets its
    ``reset()`` afterwards (the simulation calls it again at the start anyway).
    """
    if not callable(obj):
        raise ControllerError(f"{_name(spec)}: expected a callable controller(readings (8,)) -> "
                              f"(v0, v1), got a {type(obj).__name__}")
    try:
        inspect.signature(obj).bind(np.zeros(8))
    except TypeError as exc:
        raise ControllerError(f"{_name(spec)}: expected a callable controller(readings (8,)) -> "
                              f"(v0, v1) taking one argument: {exc}") from None
    except ValueError:
        pass  # some builtins have no signature to check: the probe decides
    try:
        out = obj(np.zeros(8))
        v = np.asarray(out, dtype=float).reshape(-1)
    except Exception as exc:  # user code: any failure is the user's to see
        raise ControllerError(f"{_name(spec)}: calling it on readings (8,) failed: "
                              f"{type(exc).__name__}: {_first_line(exc)}") from None
    if v.shape != (2,) or not all(math.isfinite(x) for x in v):
        raise ControllerError(f"{_name(spec)}: expected it to return two finite wheel commands "
                              f"(v0, v1), got {_short(out)}")
    if callable(getattr(obj, "reset", None)):
        obj.reset()
    return obj


def _short(x: object) -> str:
    text = repr(x)
    return text if len(text) <= 60 else text[:57] + "..."


def _from_module(spec: str) -> Callable:
    """The controller of ``module:attr``: the attribute itself, or an instance of a class."""
    module, _, attr = spec.partition(":")
    if not module or not attr:
        raise ControllerError(f"{_name(spec)}: expected module:attribute, e.g. "
                              f"khepsim.braitenberg:Braitenberg")
    try:
        obj = getattr(importlib.import_module(module), attr)
    except Exception as exc:  # importing runs the module's code: anything
        raise ControllerError(f"{_name(spec)}: cannot import {attr!r} from {module!r}: "
                              f"{_first_line(exc)}") from None
    if isinstance(obj, type):
        try:
            obj = obj()
        except Exception as exc:  # the user's constructor
            raise ControllerError(f"{_name(spec)}: cannot create a {attr} without arguments: "
                                  f"{type(exc).__name__}: {_first_line(exc)}") from None
    return _check_callable(obj, spec)


def check_controller_file(spec: str) -> None:
    """Refuse a spec that names (as FILE or FILE#N) something on disk that is not a
    regular file, or a file over MAX_CONTROLLER_BYTES, before a loader reads it whole: a
    FIFO would block it, /dev/zero would never end.

    Raises:
        ControllerError: naming the file and what was expected.
    """
    base = spec.rpartition("#")[0]
    for candidate in dict.fromkeys(c for c in (spec, base) if c):
        try:
            present = os.path.lexists(candidate)
        except (OSError, ValueError):  # a name too long, or with a NUL: the loaders say so
            continue
        if present:
            try:
                check_file(candidate, what="a rule-set or genome file",
                           max_bytes=MAX_CONTROLLER_BYTES)
            except TextFileError as exc:
                raise ControllerError(str(exc)) from None
            return


def resolve_controller(spec: str) -> Callable:
    """A controller from ``spec``: "braitenberg", "module:attr", or anything a loader takes.

    Loaders are tried in name order; each returns a controller or raises
    FileNotFoundError (it knows no such thing) or ValueError (it found the file and it is
    bad: the message names the file and what was wrong).

    Raises:
        ControllerError: one line naming ``spec`` (and the file, line or field) and what
            was expected.
    """
    if not spec.strip():
        raise ControllerError(f"{spec!r}: expected a controller: "
                              f"{', '.join(sorted(BUILTIN))}, module:attr, a rule-set "
                              f"name or a rule-set or genome file")
    if spec in BUILTIN:
        return BUILTIN[spec]()
    if ":" in spec and not spec.startswith((".", "/")):
        return _from_module(spec)
    check_controller_file(spec)
    not_found, bad = [], []
    for ep in sorted(entry_points(group="khepsim.controllers"), key=lambda e: e.name):
        try:
            loader = ep.load()
        except Exception as exc:  # a broken plugin must not hide the others
            not_found.append(f"loader {ep.name!r} failed to load: {_first_line(exc)}")
            continue
        try:
            return loader(spec)
        except FileNotFoundError as exc:
            not_found.append(_first_line(exc))
        except (ValueError, RecursionError) as exc:
            bad.append(_first_line(exc))
    if bad:  # a loader recognised the file: its complaint is the one to act on
        raise ControllerError("; ".join(bad))
    known = ", ".join(sorted(BUILTIN))
    detail = f" ({'; '.join(not_found)})" if not_found else ""
    raise ControllerError(f"{_name(spec)}: not a known controller ({known}), module:attr, "
                          f"rule-set or genome file{detail}")
