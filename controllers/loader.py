"""Controllers from files: shipped rule-set names, .rules files and genome files."""

from __future__ import annotations

import json
from pathlib import Path

from .engine import FuzzyController
from .fll_read import load_fll
from .genome import decode_genome
from .rulebase import NO_RULE, RuleBase
from .ruletext import load_rules, parse_rules, read_text

RULESETS_DIR = Path(__file__).resolve().parent / "rulesets"


def rulesets() -> tuple[str, ...]:
    """Names of the shipped rule sets (files controllers/rulesets/NAME.rules)."""
    return tuple(sorted(p.stem for p in RULESETS_DIR.glob("*.rules")))


def _genome_text(text: str) -> str | None:
    """The bits of a plain genome file: only 0/1 and whitespace (a rule file never is)."""
    bits = "".join(text.split())
    return bits if bits and set(bits) <= {"0", "1"} else None


def _json_object(text: str, path: Path | str) -> object:
    """The JSON document of a genome file; errors name the file."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}:{exc.lineno}:{exc.colno}: expected valid JSON, got "
                         f"{exc.msg}") from None
    except RecursionError:  # arrays nested thousands deep
        raise ValueError(f"{path}: expected a JSON object with a string field 'genome', "
                         f"got JSON nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise ValueError(f"{path}: expected valid JSON, got {exc}") from None


def _genome_of(data: object, where: str, path: str) -> RuleBase:
    """The rule base of ``data``'s string field "genome" (``where`` is its JSON path)."""
    genome = data.get("genome") if isinstance(data, dict) else None
    if not isinstance(genome, str):
        raise ValueError(f"{path}: expected a JSON object with a string field 'genome'"
                         + (f" at {where}" if where != "$" else ""))
    try:
        return decode_genome(genome.strip())
    except ValueError as exc:
        raise ValueError(f"{path}: {where}.genome: {exc}") from None


def _genome_json(text: str, path: Path) -> tuple[RuleBase, dict]:
    """The rule base of a JSON genome file {"genome": "0101..."} and the file's object;
    errors name the file."""
    data = _json_object(text, path)
    return _genome_of(data, "$", str(path)), data


def _read(path: Path) -> str:
    """`read_text`: a directory, FIFO, device or a file too large is a ValueError naming
    the file (khepsim.TextFileError)."""
    return read_text(path)


def _member(path: Path, index: str) -> tuple[RuleBase, dict]:
    """Member ``index`` of a file with a list "members" (an evolution run's pareto.json
    or hall_of_fame.json), spec ``FILE.json#N``; what it records of no_rule (the member's
    own, else the file's)."""
    spec = f"{path}#{index}"
    data = _json_object(_read(path), path)
    members = data.get("members") if isinstance(data, dict) else None
    if not isinstance(members, list):
        raise ValueError(f"{spec}: expected a JSON object with a list 'members' (a run's "
                         f"pareto.json or hall_of_fame.json)")
    if not members:
        raise ValueError(f"{spec}: expected members, got an empty list")
    if not (index.isascii() and index.isdigit() and len(index) <= 9
            and int(index) < len(members)):
        raise ValueError(f"{spec}: expected a member number from 0 to {len(members) - 1}, "
                         f"got {index!r:.20}")
    member = members[int(index)]
    rulebase = _genome_of(member, f"$.members[{int(index)}]", str(path))
    recorded = {}
    for source in (data, member):
        if isinstance(source, dict) and "no_rule" in source:
            recorded["no_rule"] = source["no_rule"]
    return rulebase, recorded


def load_rulebase(path_or_name: str | Path) -> RuleBase:
    """A RuleBase from a shipped rule-set name ("table2"), a .rules file, an FLL file
    (.fll, fuzzylite's language), a JSON genome file {"genome": "0101..."}, a text file
    holding the 350 characters 0/1, or
    ``FILE.json#N``: member N of an evolution run's pareto.json or hall_of_fame.json.
    Its ``no_rule`` is what the file states (a JSON file's field "no_rule", a rule-set
    file's ``no_rule:`` line), else "zero".

    Raises:
        FileNotFoundError: if it names neither a file nor a shipped rule set.
        ValueError: a message naming the file and what was wrong (`RuleSyntaxError` with
            line and column for rule text and bytes that are not UTF-8).
    """
    rulebase, recorded = _load(path_or_name)
    if "no_rule" not in recorded:
        return rulebase
    if recorded["no_rule"] not in NO_RULE:
        raise ValueError(f"{path_or_name}: $.no_rule: expected one of {NO_RULE}, "
                         f"got {recorded['no_rule']!r:.40}")
    return rulebase.with_no_rule(recorded["no_rule"])


def _load(path_or_name: str | Path) -> tuple[RuleBase, dict]:
    """The rule base of `load_rulebase`, and what a JSON file records beside the genome
    ({} for other sources, whose rule base carries its own ``no_rule``)."""
    name = str(path_or_name)
    if not name.strip() or "\0" in name:
        # Path("") is the working folder; a NUL cannot be in any file name
        raise ValueError(f"{name!r}: expected a rule-set name or a rule-set or genome file")
    shipped = RULESETS_DIR / f"{name}.rules"
    path = Path(path_or_name)
    base, hash_, index = name.rpartition("#")
    try:
        exists = path.exists()
        if not exists and "/" not in name and shipped.exists():
            return load_rules(shipped), {}
        member = not exists and hash_ and base.lower().endswith(".json")
        member_exists = member and Path(base).exists()
    except OSError as exc:  # e.g. a name too long for the file system
        raise ValueError(f"{name!r:.100}: cannot be a file: {exc.strerror or exc}") from None
    if member and not member_exists:
        raise FileNotFoundError(f"{name!r}: {base} is not a file")
    if member:
        return _member(Path(base), index)
    if not exists:
        raise FileNotFoundError(
            f"{name!r} is neither a file nor a shipped rule set ({', '.join(rulesets())})"
        )
    if path.suffix.lower() == ".fll":  # what save_rules(..., format="fll") writes
        return load_fll(path), {}
    text = _read(path)
    if path.suffix.lower() == ".json":
        return _genome_json(text, path)
    bits = _genome_text(text)
    if bits is not None:
        try:
            return decode_genome(bits), {}
        except ValueError as exc:  # e.g. 349 bits
            raise ValueError(f"{path}: {exc}") from None
    return parse_rules(text, source=str(path)), {}


def load_controller(path_or_name: str | Path, no_rule: str | None = None) -> FuzzyController:
    """A FuzzyController from anything ``load_rulebase`` accepts.

    ``no_rule`` (what a wheel gets where no rule fires, see `FuzzyController`): by default
    the one the file states (`RuleBase.no_rule`: a rule-set file's ``no_rule:`` line, a
    JSON genome file's field "no_rule"; a run evolved with ``--no-rule hold`` ships so),
    else "zero".
    """
    return FuzzyController(load_rulebase(path_or_name), no_rule=no_rule)
