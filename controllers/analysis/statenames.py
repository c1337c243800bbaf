"""Names for behaviour states: a small JSON mapping from rule sets to the user's words.

``{"2": "Corridor Passing", "2+7": "Wall Following", "5+*": "Collision Avoidance"}``:
a key is the rules firing ("2+7" exactly those, "5+*" at least those, "none" no rule),
optionally with a motion ("2 / turn left"); the most specific matching key wins. Bad
entries raise StateNamesError naming the file and the key.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from khepsim.textfile import TextFileError, read_text

#: A names file maps a few dozen states to names: far below this, which still stops a
#: mistaken argument (a device, a data file) before it is read whole.
MAX_NAMES_BYTES = 2**20

MOTIONS: tuple[str, ...] = ("forward", "turn left", "turn right", "backward", "spin", "stop")

class StateNamesError(ValueError):
    """A bad state-names file or entry; the message names the file and the key."""


@dataclass(frozen=True)
class NameEntry:
    """One entry of a names file: key -> name.

    Key grammar: ``RULES [/ MOTION]``. RULES is ``2+7`` (exactly rules 2 and 7 fire),
    ``2+7+*`` (at least rules 2 and 7 fire), ``none`` (no rule fires) or ``*`` (any);
    MOTION, if given, is one of MOTIONS and restricts the entry to that primitive.
    """

    key: str
    rules: frozenset[int]
    superset: bool
    motion: str | None
    name: str

    def matches(self, rules: frozenset[int], motion: str) -> bool:
        if self.motion is not None and self.motion != motion:
            return False
        return self.rules <= rules if self.superset else self.rules == rules

    def rank(self) -> tuple[int, int, int]:
        """Higher is more specific: exact beats '+*', a motion beats none, more rules."""
        return (not self.superset, self.motion is not None, len(self.rules))


def _parse_key(key: str, name: object, source: str) -> NameEntry:
    def bad(problem: str) -> StateNamesError:
        return StateNamesError(f"{source}: key {key!r}: {problem}")

    if not isinstance(name, str) or not name.strip():
        raise bad(f"the name must be a non-empty string, got {name!r}")
    rules_part, slash, motion_part = key.partition("/")
    motion = None
    if slash:
        motion = " ".join(motion_part.split()).lower()
        if motion not in MOTIONS:
            raise bad(f"motion {motion_part.strip()!r} is not one of {', '.join(MOTIONS)}")
    spec = "".join(rules_part.split()).lower()
    if spec == "none":
        return NameEntry(key, frozenset(), False, motion, name.strip())
    if spec == "*":
        return NameEntry(key, frozenset(), True, motion, name.strip())
    items = spec.split("+")
    superset = items[-1] == "*"
    if superset:
        items = items[:-1]
    rules = []
    for item in items:
        if not (item.isascii() and item.isdigit()) or int(item) < 1:
            raise bad(f"{item!r} is not a rule number (rules count from 1); expected e.g. "
                      f"'2', '2+7', '5+*', 'none' or '2 / turn left'")
        rules.append(int(item))
    if len(set(rules)) != len(rules):
        raise bad("a rule is listed twice")
    return NameEntry(key, frozenset(rules), superset, motion, name.strip())


def _unique_keys(pairs: list[tuple[str, object]]) -> dict[str, object]:
    """A JSON object's pairs as a dict; ValueError if a key is given twice (json.loads
    would keep the last silently)."""
    out: dict[str, object] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"key {k!r}: given twice, expected each key once")
        out[k] = v
    return out


class StateNames:
    """User names for states, from a JSON object {key: name} (keys: see NameEntry).

    Keys starting with '_' are comments. The most specific matching entry wins
    (exact rule set over '+*', with a motion over without, more rules over fewer); among
    equally specific entries the first in the file wins.
    """

    def __init__(self, entries: Sequence[NameEntry], source: str = "<names>") -> None:
        self.entries = tuple(entries)
        self.source = source

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, object], source: str = "<names>"
                     ) -> StateNames:
        if not isinstance(mapping, Mapping):
            raise StateNamesError(f"{source}: expected a JSON object {{\"2+7\": \"name\"}}, "
                                  f"got {type(mapping).__name__}")
        entries = [_parse_key(str(k), v, source) for k, v in mapping.items()
                   if not str(k).startswith("_")]
        return cls(entries, source)

    @classmethod
    def load(cls, path: str | Path) -> StateNames:
        """Read a names file; StateNamesError (naming the file) if unreadable or bad."""
        p = Path(path)
        try:  # bounded, regular files only: a FIFO would block, /dev/zero never end
            text = read_text(p, what="a state-names JSON file", max_bytes=MAX_NAMES_BYTES)
        except TextFileError as exc:
            raise StateNamesError(str(exc)) from None
        try:
            data = json.loads(text, object_pairs_hook=_unique_keys)
        except json.JSONDecodeError as exc:
            raise StateNamesError(f"{p}: not valid JSON: {exc.msg} at line {exc.lineno}"
                                  ) from exc
        except RecursionError:
            raise StateNamesError(f"{p}: not valid JSON: nested too deeply") from None
        except ValueError as exc:  # a key given twice, or an integer too long to convert
            raise StateNamesError(f"{p}: {exc}") from None
        return cls.from_mapping(data, str(p))

    def check(self, n_rules: int) -> None:
        """Raise StateNamesError if an entry names a rule the controller does not have."""
        for e in self.entries:
            missing = sorted(r for r in e.rules if r > n_rules)
            if missing:
                raise StateNamesError(f"{self.source}: key {e.key!r}: rule {missing[0]} does "
                                      f"not exist (the controller has {n_rules} rules)")

    def lookup(self, rules: frozenset[int], motion: str) -> NameEntry | None:
        """The entry naming this (rule set, motion), or None."""
        best: NameEntry | None = None
        for e in self.entries:
            if e.matches(rules, motion) and (best is None or e.rank() > best.rank()):
                best = e
        return best


NamesLike = StateNames | Mapping[str, str] | str | Path | None


def as_state_names(names: NamesLike) -> StateNames | None:
    """Accept a StateNames, a {key: name} mapping, a path to a JSON file, or None."""
    if names is None or isinstance(names, StateNames):
        return names
    if isinstance(names, Mapping):
        return StateNames.from_mapping(names)
    return StateNames.load(names)
