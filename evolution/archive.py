"""What a run keeps beyond its population: DEAP's ParetoFront of a multi-objective run
and a HallOfFame of the best K distinct controllers by eq. (18). Both are saved in every
checkpoint and rebuilt on resume, and written beside best.json: ``pareto.json`` (with
``pareto.md`` and ``pareto.png``) and ``hall_of_fame.json``.

The front holds one member per non-dominated point (objective values) of all the run's
evaluations: the first controller evaluated there. Many controllers share a point (every
rule base without a rule is at 0 rules, 0 collisions, 0 checkpoints; a measured run had
400 of them), and a front of copies shows no trade-off. Each member is one evaluation:
with noise, a controller evaluated twice may sit at two points.

The archives are offered a generation's `records.IndividualRecord`; each member holds
one with its DEAP fitness (`Member`). Two records are the same controller when their
genomes decode to the same rule base (genome bits that decoding ignores, such as an
inactive rule's, do not make a controller distinct).

A member's "evaluation" is its `Evaluation` by name: the terms of eq. (18), the fitness
and the smoothness means ``wheel_change`` and ``spin`` (speed units per step; files
written before them lack the two, and read them as 0).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from deap import base, tools

from controllers import decode_genome, encode_genome
from controllers.fitness import Evaluation
from controllers.genome import genome_to_str
from khepsim.atomic import write_text_atomic

from . import ga
from .config import RunConfig
from .limits import OBJECTIVES
from .records import IndividualRecord

PARETO_FORMAT = "khepsim-pareto/1"
HALL_OF_FAME_FORMAT = "khepsim-hall-of-fame/1"


@lru_cache(maxsize=1 << 13)  # about 7 MB of keys
def controller_key(genome: str) -> str:
    """The canonical genome (350 characters '0'/'1') of the rule base ``genome`` decodes
    to: equal for genomes that are the same controller."""
    return genome_to_str(encode_genome(decode_genome(genome)))


@dataclass
class Member:
    """An archive's entry: a record and its DEAP fitness (what HallOfFame and
    ParetoFront compare)."""

    record: IndividualRecord
    fitness: base.Fitness

    @classmethod
    def of(cls, record: IndividualRecord, objectives: tuple[str, ...]) -> Member:
        fitness = ga.fitness_class(objectives)(ga.objective_values(record.evaluation,
                                                                   objectives))
        return cls(record, fitness)


def same_controller(a: Member, b: Member) -> bool:
    """DEAP's ``similar`` for the archives: members ``a``, ``b`` decode to the same rule
    base."""
    return controller_key(a.record.genome) == controller_key(b.record.genome)


def same_point(a, b) -> bool:
    """DEAP's ``similar`` for the Pareto front, which asks it only about individuals of
    equal fitness: at one point, the member already there stays."""
    return True


class ControllerHallOfFame(tools.HallOfFame):
    """DEAP's HallOfFame of the ``maxsize`` fittest distinct controllers, where a
    controller evaluated again (the elite is, every generation, with fresh noise) keeps
    its best evaluation; DEAP's own keeps the first that entered."""

    def update(self, population: list) -> None:
        for ind in population:
            if len(self) >= self.maxsize and not ind.fitness > self[-1].fitness:
                continue  # every member is at least as fit: it cannot enter or beat a twin
            twin = next((k for k, m in enumerate(self) if self.similar(ind, m)), None)
            if twin is not None:
                if ind.fitness > self[twin].fitness:
                    self.remove(twin)
                    self.insert(ind)
                continue
            if len(self) >= self.maxsize:
                self.remove(-1)
            self.insert(ind)


class Archives:
    """The Pareto front (with ``config.objectives``) and the hall of fame (with
    ``config.hall_of_fame`` > 0) of a run; either may be absent (None)."""

    def __init__(self, config: RunConfig) -> None:
        self.objectives = config.objectives
        self.front = tools.ParetoFront(similar=same_point) if config.objectives else None
        self.hall = (ControllerHallOfFame(config.hall_of_fame, similar=same_controller)
                     if config.hall_of_fame else None)

    def update(self, records: list[IndividualRecord]) -> None:
        """Offer a generation's evaluated individuals' records."""
        if self.front is not None:
            self.front.update([Member.of(r, self.objectives) for r in records])
        if self.hall is not None:
            self.hall.update([Member.of(r, ()) for r in records])

    def pareto_records(self) -> list[IndividualRecord] | None:
        return None if self.front is None else [m.record for m in self.front]

    def hall_records(self) -> list[IndividualRecord]:
        return [] if self.hall is None else [m.record for m in self.hall]

    def restore(self, pareto: list[IndividualRecord] | None,
                hall: list[IndividualRecord]) -> None:
        """Refill the archives from a checkpoint's records, in their saved order.

        HallOfFame.insert puts an item before the equal ones already there, so inserting
        the saved (best-first) order backwards gives back exactly that order.
        """
        if self.front is not None:
            for record in reversed(pareto or []):
                self.front.insert(Member.of(record, self.objectives))
        if self.hall is not None:
            for record in reversed(hall):
                self.hall.insert(Member.of(record, ()))


def member_dict(k: int, record: IndividualRecord, objectives: tuple[str, ...]) -> dict:
    """One member of pareto.json or hall_of_fame.json: its rules, objectives and record."""
    rules = str(decode_genome(record.genome)).splitlines()
    entry: dict = {"member": k}
    if objectives:
        entry["objectives"] = dict(zip(objectives, ga.objective_values(record.evaluation,
                                                                       objectives),
                                       strict=True))
    saved = record.to_json()
    return {**entry, "genome": record.genome, "rules": rules,
            "evaluation": saved["evaluation"], "generation": record.generation,
            "index": record.index, "episodes": saved.get("episodes")}


def write_archives(out: Path, archives: Archives, config: RunConfig, operators: dict,
                   population_evaluations: list[Evaluation], evaluated: int) -> list[Path]:
    """Write hall_of_fame.json and pareto.json, pareto.md, pareto.png (those the run has).

    population_evaluations: the final population's evaluations (drawn behind the front);
    evaluated: how many evaluations the run made in all. Returns the paths written.
    """
    from .pareto import front_markdown, plot_front

    written = []
    common = {"no_rule": config.no_rule, "config": config.to_dict(), "operators": operators}
    if archives.hall is not None:
        members = [member_dict(k, r, ()) for k, r in enumerate(archives.hall_records())]
        doc = {"format": HALL_OF_FAME_FORMAT, "size": config.hall_of_fame,
               "ranked_by": "fitness, eq. (18); one entry per distinct controller, at its "
                            "best evaluation", "members": members, **common}
        written.append(write_text_atomic(out / "hall_of_fame.json", json.dumps(doc, indent=2)))
    if archives.front is not None:
        objectives = config.objectives
        members = [member_dict(k, r, objectives)
                   for k, r in enumerate(archives.pareto_records())]
        doc = {"format": PARETO_FORMAT,
               "objectives": [{"name": o, "sense": "max" if OBJECTIVES[o] > 0 else "min"}
                              for o in objectives],
               "evaluated": evaluated, "members": members, **common}
        written.append(write_text_atomic(out / "pareto.json", json.dumps(doc, indent=2)))
        written.append(write_text_atomic(out / "pareto.md", front_markdown(members, objectives,
                                                                           evaluated)))
        plot_front(members, population_evaluations, objectives, out / "pareto.png")
        written.append(out / "pareto.png")
    return written
