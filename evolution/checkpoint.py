"""The state of a run after a generation, written atomically so a killed run resumes.

The checkpoint holds the evaluated population, the logbook, the best individual so
far (by training fitness and by validation), the GA's random state, the operators of
its toolbox and its archives (Pareto front, hall of fame), and the content hashes of
its world files; resuming continues with the next generation exactly as the
uninterrupted run would have, and every other file of the run can be rewritten from it.
Format 3 added the operators and archives; formats 2 and 1 are still read (their runs
had neither). ``world_files`` came later within format 3: a checkpoint without it
resumes without the check that its world files are unchanged.

The file is read strictly (`strict_json`): NaN, infinities and keys given twice, which
JSON readers accept but the run never writes, are refused by field.
"""

from __future__ import annotations

import json
import math
import random
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

from controllers.fitness import Evaluation
from khepsim.atomic import write_text_atomic

from . import strict_json
from .config import ConfigError, RunConfig
from .records import IndividualRecord, evaluation_from_json
from .result import VALIDATION_HEADER, logbook_header

FORMAT = "khepsim-evolution-checkpoint/3"
READABLE = (FORMAT, "khepsim-evolution-checkpoint/2", "khepsim-evolution-checkpoint/1")
FILENAME = "checkpoint.json"
#: The file that marks a folder as a restarted run (`evolution.restarts`): its settings.
RESTARTS_FILE = "restarts.json"


@dataclass
class Checkpoint:
    """A run after ``generation`` was evaluated.

    population: individuals as strings of '0'/'1' (350 bits, or the 60 membership-function
    bits when the rules are fixed); evaluations: one per individual; logbook: DEAP
    logbook records; best: the best individual ever evaluated; random_state: the GA's
    ``random.Random`` state after the generation; best_validation: the best validated
    individual so far, with its validation (None without validation worlds);
    operators: `operators.apply_hook`'s record of the toolbox (None from formats 1 and 2);
    pareto: the Pareto front's records, best first (None unless the run has objectives);
    hall_of_fame: the hall of fame's records, best first (empty without one);
    world_files: the sha256 of every world file the run uses, by list and position
    (`worldset.world_files`; None in checkpoints written before it was recorded).
    pending_validation: the validation candidates of the generations not yet validated
    (``config.validate_every``), in order; their logbook records lack the validation
    columns until they are.
    With NSGA-II the population is the survivors and each evaluation the one it got when
    it was bred.
    """

    config: RunConfig
    generation: int
    population: list[str]
    evaluations: list[Evaluation]
    logbook: list[dict]
    best: IndividualRecord
    first_goal_generation: int | None
    random_state: list
    elapsed_s: float
    best_validation: IndividualRecord | None = None
    operators: dict | None = None
    pareto: list[IndividualRecord] | None = None
    hall_of_fame: list[IndividualRecord] = field(default_factory=list)
    world_files: dict | None = None
    pending_validation: list[IndividualRecord] = field(default_factory=list)

    def to_json(self) -> dict:
        """The checkpoint's JSON document (format `FORMAT`)."""
        return {"format": FORMAT, "config": self.config.to_dict(),
                "generation": self.generation, "population": self.population,
                "evaluations": [asdict(e) for e in self.evaluations],
                "logbook": self.logbook, "best": self.best.to_json(),
                "first_goal_generation": self.first_goal_generation,
                "random_state": self.random_state, "elapsed_s": self.elapsed_s,
                "best_validation": _json_or_none(self.best_validation),
                "operators": self.operators,
                "pareto": None if self.pareto is None else [r.to_json() for r in self.pareto],
                "hall_of_fame": [r.to_json() for r in self.hall_of_fame],
                "world_files": self.world_files,
                "pending_validation": [r.to_json() for r in self.pending_validation]}

    def save(self, folder: Path) -> Path:
        path = Path(folder) / FILENAME
        write_text_atomic(path, json.dumps(self.to_json()))
        return path

    @classmethod
    def load(cls, folder: Path) -> Checkpoint:
        """Read and check the checkpoint in ``folder``; ConfigError names what is wrong."""
        folder = Path(folder)
        if folder.exists() and not folder.is_dir():
            raise ConfigError(f"resume: {folder} is a file, expected a run's folder")
        path = folder / FILENAME
        if path.exists() and not path.is_file():  # a FIFO would block the read forever
            raise ConfigError(f"{path}: expected a checkpoint file, got something else "
                              f"(a directory, FIFO or device)")
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ConfigError(f"resume: no checkpoint in {folder} ({path} is missing)") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{path}: cannot be read ({exc})") from None
        data = strict_json.parse_run_file(text, path, "not a checkpoint")
        try:
            return cls._from_json(data)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None

    @classmethod
    def _from_json(cls, data: object) -> Checkpoint:
        if not isinstance(data, dict):
            raise ConfigError(f"expected a JSON object, got {type(data).__name__}")
        if data.get("format") not in READABLE:
            raise ConfigError(f"format: expected {FORMAT!r}, got {data.get('format')!r}")
        data = dict(data)
        data.setdefault("best_validation", None)
        data.setdefault("world_files", None)
        data.setdefault("pending_validation", [])
        if data["format"] != FORMAT:  # older runs had no operators to choose, no archives
            for name, value in (("operators", None), ("pareto", None), ("hall_of_fame", [])):
                data.setdefault(name, value)
        kinds = {"config": dict, "generation": int, "population": list, "evaluations": list,
                 "logbook": list, "best": dict, "random_state": list,
                 "elapsed_s": (int, float), "first_goal_generation": (int, type(None)),
                 "best_validation": (dict, type(None)), "operators": (dict, type(None)),
                 "pareto": (list, type(None)), "hall_of_fame": list,
                 "world_files": (dict, type(None)), "pending_validation": list}
        missing = sorted(set(kinds) - set(data))
        if missing:
            raise ConfigError(f"missing field {missing[0]!r}")
        unknown = sorted(set(data) - set(kinds) - {"format"})
        if unknown:
            raise ConfigError(f"unknown field {unknown[0]!r}")
        for name, kind in kinds.items():
            if not isinstance(data[name], kind) or isinstance(data[name], bool):
                raise ConfigError(f"{name}: expected {_kind_name(kind)}, "
                                  f"got {type(data[name]).__name__}")
        try:
            config = RunConfig.from_dict(data["config"])
        except ConfigError:
            raise
        except (TypeError, ValueError) as exc:  # a fitness weight that is no number
            raise ConfigError(f"config: {exc}") from None
        n_bits = 60 if config.fix_rules else 350
        pop, evals = data["population"], data["evaluations"]
        if len(pop) != config.population or len(evals) != config.population:
            raise ConfigError(f"population: expected {config.population} individuals and "
                              f"evaluations, got {len(pop)} and {len(evals)}")
        for k, bits in enumerate(pop):
            if not (isinstance(bits, str) and len(bits) == n_bits and set(bits) <= {"0", "1"}):
                raise ConfigError(f"population[{k}]: expected {n_bits} characters '0'/'1'")
        for k, ev in enumerate(evals):
            _check_evaluation(ev, f"evaluations[{k}]")
        if not 0 <= data["generation"] <= config.generations:
            raise ConfigError(f"generation: expected 0..{config.generations}, "
                              f"got {data['generation']}")
        if len(data["logbook"]) != data["generation"] + 1 or not all(
                isinstance(r, dict) for r in data["logbook"]):
            raise ConfigError(f"logbook: expected {data['generation'] + 1} records")
        if not ({"genome", "evaluation", "generation"} <= set(data["best"])):
            raise ConfigError("best: expected genome, evaluation and generation")

        episodes = data["format"] != READABLE[-1]  # version 1 kept no episodes
        unvalidated = _check_pending(data["pending_validation"], data["generation"], episodes)
        columns = logbook_header(config)
        for k, rec in enumerate(data["logbook"]):
            wanted = [c for c in columns if c not in VALIDATION_HEADER] if k in unvalidated \
                else columns
            if not all(_is_number(rec.get(c)) for c in wanted):
                raise ConfigError(f"logbook[{k}]: expected a number for each of "
                                  f"{', '.join(wanted)}")
        _check_record(data["best"], "best", episodes)
        if data["best_validation"] is not None:
            _check_record(data["best_validation"], "best_validation", episodes)
            if "validation" not in data["best_validation"]:
                _check_validation(None, "best_validation.validation")
        _check_archives(data, config, episodes)
        if data["operators"] is not None:
            _check_operators(data["operators"])
        check_world_files_record(data["world_files"])
        try:
            random_state_from_json(data["random_state"])
        except (TypeError, ValueError, OverflowError):
            raise ConfigError("random_state: expected [version, [625 integers], gauss]") from None
        data["config"] = config
        data.pop("format")
        data["evaluations"] = [evaluation_from_json(ev) for ev in data["evaluations"]]
        data["best"] = IndividualRecord.from_json(data["best"])
        if data["best_validation"] is not None:
            data["best_validation"] = IndividualRecord.from_json(data["best_validation"])
        if data["pareto"] is not None:
            data["pareto"] = [IndividualRecord.from_json(r) for r in data["pareto"]]
        data["hall_of_fame"] = [IndividualRecord.from_json(r) for r in data["hall_of_fame"]]
        data["pending_validation"] = [IndividualRecord.from_json(r)
                                      for r in data["pending_validation"]]
        return cls(**data)


def saved_generation(folder: Path) -> int | None:
    """The generation the checkpoint in ``folder`` holds, read cheaply and never raising;
    None if it has none it can tell (its resume then reports what is wrong with it).
    The checkpoint is replaced atomically, so at any moment this is the generation before
    or after a save, never a half-written one."""
    try:
        generation = json.loads((Path(folder) / FILENAME).read_text(encoding="utf-8")).get(
            "generation")
    except (OSError, ValueError, RecursionError, AttributeError):
        return None
    return generation if isinstance(generation, int) else None


def _json_or_none(record: IndividualRecord | None) -> dict | None:
    return None if record is None else record.to_json()


#: A start pose is a world's start (within MAX_COORD_MM) moved by at most the largest
#: jitter_mm; a heading beyond this overflows Box2D's float32 angle.
MAX_JITTER_MM = 1000.0
MAX_HEADING_DEG = 1e30
_EVALUATION = ("fitness", "collisions", "distance_cm", "rules", "fuzzy_sets", "checkpoints",
               "goal_step")
#: The smoothness means (speed units per step), written since the revised fitness; a
#: record written before has neither and reads them as 0.
_OPTIONAL_EVALUATION = ("wheel_change", "spin")


def _is_number(value) -> bool:
    return isinstance(value, (int, float))


def _is_int(value, low: int = 0, high: int | None = None) -> bool:
    return (isinstance(value, int) and not isinstance(value, bool) and low <= value
            and (high is None or value <= high))


def _check_pending(pending: list, generation: int, episodes: bool) -> set[int]:
    """The records waiting for validation: each an individual's record of a generation
    up to the checkpoint's, in order; returns their generations."""
    gens, last = set(), 0
    for k, record in enumerate(pending):
        _check_record(record, f"pending_validation[{k}]", episodes)
        gen = record["generation"]
        if not last <= gen <= generation:
            raise ConfigError(f"pending_validation[{k}].generation: expected generations in "
                              f"order, up to {generation}, got {gen}")
        gens.add(gen)
        last = gen
    return gens


def _check_record(record: dict, name: str, episodes: bool) -> None:
    """An individual's record (`records.IndividualRecord`'s JSON): what resuming and the
    report read."""
    from khepsim.options import MAX_SEED
    from khepsim.worldcheck import MAX_COORD_MM

    if not isinstance(record, dict):
        raise ConfigError(f"{name}: expected an object")
    genome = record.get("genome")
    if not (isinstance(genome, str) and len(genome) == 350 and set(genome) <= {"0", "1"}):
        raise ConfigError(f"{name}.genome: expected 350 characters '0'/'1'")
    _check_evaluation(record.get("evaluation"), f"{name}.evaluation")
    if not _is_int(record.get("generation")):
        raise ConfigError(f"{name}.generation: expected a generation number")
    if not (record.get("index") is None or _is_int(record["index"])):
        raise ConfigError(f"{name}.index: expected the individual's position")
    if "validation" in record:
        _check_validation(record["validation"], f"{name}.validation")
    if not episodes:
        return
    eps = record.get("episodes")
    if not (isinstance(eps, list) and eps):
        raise ConfigError(f"{name}.episodes: expected a list of episodes")
    for k, ep in enumerate(eps):
        start = ep.get("start") if isinstance(ep, dict) else None
        if not (isinstance(ep, dict) and _is_int(ep.get("world_index"))
                and isinstance(ep.get("world"), str)
                and _is_int(ep.get("noise_seed"), 0, MAX_SEED)
                and isinstance(start, list) and len(start) == 3
                and all(_is_number(v) and not isinstance(v, bool) and math.isfinite(v)
                        for v in start)
                and max(abs(start[0]), abs(start[1])) <= MAX_COORD_MM + MAX_JITTER_MM
                and abs(start[2]) <= MAX_HEADING_DEG):
            raise ConfigError(f"{name}.episodes[{k}]: expected an object with world, "
                              f"world_index, noise_seed and start [x mm, y mm, heading deg] "
                              f"within {MAX_COORD_MM + MAX_JITTER_MM:g} mm and "
                              f"{MAX_HEADING_DEG:g} deg")
        _check_evaluation(ep.get("evaluation"), f"{name}.episodes[{k}].evaluation")


def _check_validation(val, name: str) -> None:
    """A validation result (`records.ValidationResult`)."""
    if not (isinstance(val, dict) and set(val) == {"fitness", "goal_share", "collisions",
                                                   "per_world"}
            and all(_is_number(val[k]) and not isinstance(val[k], bool)
                    for k in ("fitness", "goal_share", "collisions"))
            and isinstance(val["per_world"], list)):
        raise ConfigError(f"{name}: expected an object with numbers fitness, goal_share and "
                          f"collisions and a list per_world")
    for k, ep in enumerate(val["per_world"]):
        if not (isinstance(ep, dict) and isinstance(ep.get("world"), str)
                and _is_int(ep.get("noise_seed"))):
            raise ConfigError(f"{name}.per_world[{k}]: expected an object with world, "
                              f"noise_seed and the evaluation's fields")
        _check_evaluation({f: v for f, v in ep.items() if f not in ("world", "noise_seed")},
                          f"{name}.per_world[{k}]")


def _check_evaluation(ev, name: str) -> None:
    """An `Evaluation`'s JSON: every field of `_EVALUATION`, and those of
    `_OPTIONAL_EVALUATION` that it has (finite and not negative)."""
    if not (isinstance(ev, dict) and set(_EVALUATION) <= set(ev)
            <= set(_EVALUATION) | set(_OPTIONAL_EVALUATION)
            and all(_is_number(ev[k]) and not isinstance(ev[k], bool)
                    and math.isfinite(ev[k]) for k in ev if k != "goal_step")
            and all(ev[k] >= 0 for k in _OPTIONAL_EVALUATION if k in ev)
            and (ev["goal_step"] is None or _is_int(ev["goal_step"]))):
        raise ConfigError(f"{name}: expected an object of the finite numbers "
                          f"{', '.join(_EVALUATION)} (goal_step: null or a step), and "
                          f"optionally {' and '.join(_OPTIONAL_EVALUATION)} (not negative)")


def _check_archives(data: dict, config: RunConfig, episodes: bool) -> None:
    """The Pareto front's and hall of fame's records (`archive.Archives`)."""
    pareto, hall = data["pareto"], data["hall_of_fame"]
    if config.objectives and pareto is None:
        raise ConfigError("pareto: expected the Pareto front's records (the run has "
                          "objectives)")
    if not config.objectives and pareto is not None:
        raise ConfigError("pareto: expected null (the run has no objectives)")
    if pareto is not None and not pareto:
        raise ConfigError("pareto: expected at least one member")
    if not len(hall) <= config.hall_of_fame or (config.hall_of_fame and not hall):
        raise ConfigError(f"hall_of_fame: expected 1 to {config.hall_of_fame} records, "
                          f"got {len(hall)}" if config.hall_of_fame else
                          "hall_of_fame: expected no records (the run keeps none)")
    for name, records in (("pareto", pareto or []), ("hall_of_fame", hall)):
        for k, record in enumerate(records):
            _check_record(record, f"{name}[{k}]", episodes)


def _check_operators(ops: dict) -> None:
    """`operators.apply_hook`'s record: {"toolbox": {alias: entry}, "hook": null or
    {"name", "registered", "unregistered"}}."""
    toolbox, hook = ops.get("toolbox"), ops.get("hook", 0)

    def entry_ok(e) -> bool:
        return (isinstance(e, dict) and set(e) == {"function", "module", "args", "keywords"}
                and isinstance(e["function"], str) and isinstance(e["module"], str)
                and isinstance(e["args"], list) and isinstance(e["keywords"], dict))

    if not (set(ops) == {"toolbox", "hook"} and isinstance(toolbox, dict)
            and all(isinstance(a, str) and entry_ok(e) for a, e in toolbox.items())):
        raise ConfigError("operators: expected {\"toolbox\": {alias: {function, module, "
                          "args, keywords}}, \"hook\": null or an object}")
    if hook is not None and not (
            isinstance(hook, dict) and set(hook) == {"name", "registered", "unregistered"}
            and isinstance(hook["name"], str)
            and all(isinstance(hook[k], list) and all(isinstance(a, str) for a in hook[k])
                    for k in ("registered", "unregistered"))):
        raise ConfigError("operators.hook: expected null or {name, registered, unregistered}")


_SHA256 = re.compile(r"[0-9a-f]{64}")


def check_world_files_record(record) -> None:
    """`worldset.world_files`' record: None, or {"worlds": [...], "validate": [...]} of
    {"index": position in the list, "file": path, "sha256": 64 hex digits}."""
    if record is None:
        return
    if not (isinstance(record, dict) and set(record) == {"worlds", "validate"}):
        raise ConfigError('world_files: expected null or {"worlds": [...], "validate": [...]}')
    for name, entries in record.items():
        if not isinstance(entries, list):
            raise ConfigError(f"world_files.{name}: expected a list")
        for k, e in enumerate(entries):
            if not (isinstance(e, dict) and set(e) == {"index", "file", "sha256"}
                    and _is_int(e["index"]) and isinstance(e["file"], str)
                    and isinstance(e["sha256"], str) and _SHA256.fullmatch(e["sha256"])):
                raise ConfigError(f"world_files.{name}[{k}]: expected {{index, file, "
                                  f"sha256 (64 hex digits)}}")


def _kind_name(kind) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    names = {dict: "an object", list: "a list", int: "an integer", float: "a number",
             type(None): "null"}
    return " or ".join(names[k] for k in kinds)


def random_state_to_json(state: tuple) -> list:
    version, internal, gauss = state
    return [version, list(internal), gauss]


def random_state_from_json(data: list) -> tuple:
    version, internal, gauss = data
    if not (isinstance(version, int) and len(internal) == 625
            and all(isinstance(x, int) and not isinstance(x, bool) for x in internal)
            and (gauss is None or isinstance(gauss, float))):
        raise ValueError("not a random.Random state")
    state = (version, tuple(internal), gauss)
    random.Random().setstate(state)  # ValueError/OverflowError: a state it cannot take
    return state
