"""JSON as the run's own files hold it: no NaN or infinity, no key given twice.

Python's json module reads ``NaN``, ``Infinity`` and ``1e400`` (as a float infinity) and
keeps the last of two equal keys. None of these is in a file the run writes, and each
would resume a run on a value nobody chose (a NaN fitness compares false with every
other, so it is never the best nor ever beaten). `loads` refuses them and names the
field, as the checkpoint's other checks do (``evaluations[3].fitness``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from .config import ConfigError


class StrictJSONError(ValueError):
    """A value JSON allows but the run's files never hold; the message names the field."""


class _NotFinite:
    """Stands in for a non-finite number until the walk can say where it was."""

    def __init__(self, text: str) -> None:
        self.text = text


class _Object(dict):
    """A JSON object that remembers the first key it was given twice."""

    twice: str | None = None


def _pairs(pairs: list[tuple[str, object]]) -> dict:
    obj = _Object()
    for key, value in pairs:
        if key in obj and obj.twice is None:
            obj.twice = key
        obj[key] = value
    return obj


def _number(text: str) -> float | _NotFinite:
    value = float(text)
    return value if math.isfinite(value) else _NotFinite(text)


def loads(text: str) -> object:
    """Parse ``text`` like `json.loads`, refusing what the run's files never hold.

    Raises:
        StrictJSONError: a NaN, an infinity (written as such or too large for a float)
            or a key given twice, naming the field ("$" for the whole document).
        json.JSONDecodeError, RecursionError, ValueError: as `json.loads`.
    """
    data = json.loads(text, object_pairs_hook=_pairs, parse_constant=_NotFinite,
                      parse_float=_number)
    _check(data)
    return data


def _where(path: tuple) -> str:
    out = ""
    for key in path:
        out += f"[{key}]" if isinstance(key, int) else (f".{key}" if out else str(key))
    return out or "$"


def _check(data: object) -> None:
    """Walk ``data`` without recursion (a deep document must not overflow the stack)."""
    stack: list[tuple[tuple, object]] = [((), data)]
    while stack:
        path, node = stack.pop()
        if isinstance(node, _NotFinite):
            raise StrictJSONError(f"{_where(path)}: expected a finite number, got {node.text}")
        if isinstance(node, _Object):
            if node.twice is not None:
                raise StrictJSONError(f"{_where(path + (node.twice,))}: given twice; expected "
                                      f"each key once")
            stack.extend((path + (k,), v) for k, v in reversed(node.items()))
        elif isinstance(node, list):
            stack.extend((path + (i,), v) for i, v in reversed(list(enumerate(node))))


def parse_run_file(text: str, path: Path, bad: str) -> object:
    """`loads` of the text of a run's file ``path`` (a checkpoint, restarts.json), its
    errors as one ConfigError naming the file: ``bad`` says what the file should have
    been ("not a checkpoint") for text that is not such JSON at all."""
    try:
        return loads(text)
    except StrictJSONError as exc:  # NaN, Infinity, a key given twice: the field is named
        raise ConfigError(f"{path}: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: {bad} (JSON nested too deep)") from None
    except ValueError as exc:  # a syntax error, an integer of more than 4300 digits
        raise ConfigError(f"{path}: {bad} ({exc})") from None
