"""World data against the JSON Schema, and the values a schema cannot see, as problems.

`WorldProblem` is one problem (file, JSON path, what was expected, what was found);
`value_problems` finds non-finite or absurd numbers, duplicate keys and lone surrogate
escapes; `schema_problems` words jsonschema's errors. `khepsim.worldcheck` runs both
before its geometric checks.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import jsonschema

SCHEMA_PATH = Path(__file__).resolve().parent / "schema" / "world.schema.json"
_BIG = 1e9  # mm or degrees; anything larger is a typo, and 1e308 would overflow distances
_SURROGATE = re.compile("[\ud800-\udfff]")  # lone JSON \ud800 escapes: not text


@dataclass(frozen=True)
class WorldProblem:
    """One problem found in a world file.

    ``line``/``column`` are set only for JSON syntax errors (1-based).
    """

    file: str
    json_path: str
    expected: str
    got: str
    line: int | None = None
    column: int | None = None

    def __str__(self) -> str:
        if self.line is not None:
            where = f":{self.line}:{self.column}"
        else:  # "$", the whole document (a missing file, not an object), goes unsaid
            where = f": {self.json_path}" if self.json_path != "$" else ""
        return f"{self.file}{where}: expected {self.expected}, got {self.got}"



# ---------------------------------------------------------------- small helpers
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_$]*$")


def json_path(parts: Any) -> str:
    out = "$"
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        elif isinstance(p, str) and _IDENT.fullmatch(p):
            out += f".{p}"
        else:
            out += f"[{json.dumps(str(p))}]"
    return out


def describe(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN"
        return ("Infinity" if v > 0 else "-Infinity") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v) if abs(v) < 10**30 else f"an integer of {v.bit_length()} bits"
    if isinstance(v, str):
        s = v if len(v) <= 30 else v[:27] + "..."
        return f"a string {json.dumps(s)}"
    if isinstance(v, list):
        return f"an array of {len(v)} item{'s' if len(v) != 1 else ''}"
    if isinstance(v, dict):
        # keys are file text: quote any that is not a plain name (a newline would split
        # the message, a long one would drown it)
        keys = [k if _IDENT.fullmatch(k) and len(k) <= 30
                else json.dumps(k if len(k) <= 30 else k[:27] + "...")
                for k in map(str, list(v)[:5])]
        more = ", ..." if len(v) > 5 else ""
        return "an empty object" if not v else f"an object with fields {', '.join(keys)}{more}"
    return f"a {type(v).__name__}"


_TYPE_WORDS = {"number": "a number", "integer": "an integer", "string": "a string",
               "array": "an array", "object": "an object", "boolean": "true or false",
               "null": "null"}



@lru_cache(maxsize=1)
def _validator() -> jsonschema.protocols.Validator:
    schema = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)


# ---------------------------------------------------------------- checking passes
def value_problems(data: Any, file: str, order: dict[str, int]) -> list[WorldProblem]:
    """Non-finite or overflowing numbers and duplicate keys (the schema cannot see them).

    Fills ``order`` with each JSON path's position in the document, to sort problems by.
    """
    out: list[WorldProblem] = []
    stack: list[tuple[Any, tuple]] = [(data, ())]
    while stack:
        v, parts = stack.pop()
        order.setdefault(json_path(parts), len(order))
        if isinstance(v, bool):
            continue
        if isinstance(v, float) and not math.isfinite(v):
            out.append(WorldProblem(file, json_path(parts), "a finite number", describe(v)))
        elif isinstance(v, (int, float)) and abs(v) > _BIG:
            out.append(WorldProblem(file, json_path(parts), f"a number of sensible size "
                                    f"(at most {_BIG:g} in magnitude)", describe(v)))
        elif isinstance(v, str) and _SURROGATE.search(v):
            # json.loads accepts a lone \udXXX escape, but no font, terminal or UTF-8
            # file can show it
            out.append(WorldProblem(file, json_path(parts), "text (a lone \\ud800-\\udfff "
                                    "surrogate escape is not a character)", describe(v)))
        elif isinstance(v, dict):
            for k in getattr(v, "dups", ()):
                out.append(WorldProblem(file, json_path(parts + (k,)), "each field once",
                                        "a field given more than once"))
            stack.extend((x, parts + (k,)) for k, x in reversed(list(v.items())))
        elif isinstance(v, (list, tuple)):
            stack.extend((x, parts + (i,)) for i, x in reversed(list(enumerate(v))))
    return out


def schema_problems(data: Any, file: str) -> list[WorldProblem]:
    out: list[WorldProblem] = []
    seen: set[tuple[str, str]] = set()

    def add(kind: str, parts: tuple, expected: str, got: str) -> None:
        # nested if/then schemas can report one type error twice: keep the first
        if (json_path(parts), kind) not in seen:
            seen.add((json_path(parts), kind))
            out.append(WorldProblem(file, json_path(parts), expected, got))

    for e in _validator().iter_errors(data):
        parts = tuple(e.absolute_path)
        schema = e.schema if isinstance(e.schema, dict) else {}
        inst, kind = e.instance, str(e.validator)
        if e.validator == "required":
            props = schema.get("properties", {})
            for name in e.validator_value:
                if isinstance(inst, dict) and name not in inst:
                    desc = props.get(name, {}).get("description")
                    what = f"a field '{name}'" + (f" ({desc})" if desc else "")
                    add(kind, parts + (name,), what, "nothing (the field is missing)")
        elif e.validator == "additionalProperties":
            allowed = list(schema.get("properties", {}))
            for k in inst:
                if k not in allowed:
                    add(kind, parts + (k,), f"only the fields {', '.join(allowed)}",
                        "an unknown field")
        elif e.validator == "type":
            types = e.validator_value
            types = types if isinstance(types, list) else [types]
            what = " or ".join(_TYPE_WORDS.get(t, t) for t in types)
            if "description" in schema:
                what += f" ({schema['description']})"
            add(kind, parts, what, describe(inst))
        elif e.validator in ("minItems", "maxItems"):
            word = "at least" if e.validator == "minItems" else "at most"
            what = schema.get("description", "an array")
            add(kind, parts, f"{what}: {word} {e.validator_value} items", describe(inst))
        elif e.validator == "exclusiveMinimum":
            add(kind, parts, f"a number > {e.validator_value}", describe(inst))
        elif e.validator == "minLength":
            add(kind, parts, schema.get("description", "a string"), "an empty string")
        elif e.schema is False:
            add(kind, parts, "a wall: an object with exactly one of the fields 'segment', "
                "'polyline' or 'box'", describe(inst))
        else:  # a rule this formatter does not know: fall back on jsonschema's wording
            add(kind, parts, schema.get("description", "a valid value"), e.message)
    return out
