"""The settings of one evolution run, checked before any work starts."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

import worlds
from controllers.engine import NO_RULE
from controllers.fitness import FitnessWeights

MUTATION_READINGS = ("per-bit", "per-individual")


class ConfigError(ValueError):
    """A setting that cannot work; the message names it and what was expected."""


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines a run's result (with the seed, everything).

    The defaults are the paper's experiment (section V, DESIGN.md).

    Attributes:
        world: world file the robots are evolved in.
        population, generations: GA sizes; generation 0 is the random population.
        steps: control steps (100 ms) per evaluation.
        cxpb: probability that a pair of parents is crossed over (two-point).
        mutpb: "mutation 0.05". With ``mutation="per-bit"`` (the default: it reached the
            goal sooner on every seed of the comparison in docs/results/mutation.md) every
            bit of every offspring flips with probability mutpb; with ``"per-individual"``
            it is the probability that an offspring is mutated, and a mutated one flips
            each bit with probability ``mut_bits / 350``.
        tournament: tournament size of the selection.
        elite: how many of the best survive unchanged into the next generation.
        seed: seeds the GA and, with generation and index, each evaluation's noise.
        noise: sensor and motor noise during evaluation.
        no_rule: a wheel command where no rule fires: "zero" (DESIGN.md's default) or
            "hold" (the controller's last command).
        weights: the fitness weights of eq. (18).
    """

    world: str = "worlds/training.json"
    population: int = 200
    generations: int = 100
    steps: int = 5000
    cxpb: float = 0.5
    mutpb: float = 0.05
    mutation: str = "per-bit"
    mut_bits: float = 5.0
    tournament: int = 2
    elite: int = 1
    seed: int = 0
    noise: bool = True
    no_rule: str = "zero"
    weights: FitnessWeights = field(default_factory=FitnessWeights)

    def validate(self) -> None:
        """Raise ConfigError naming the first setting that cannot work."""
        checks = [
            (self.population >= 2, "population", "at least 2"),
            (self.generations >= 0, "generations", "0 or more"),
            (self.steps >= 1, "steps", "at least 1"),
            (0.0 <= self.cxpb <= 1.0, "cxpb", "a probability in [0, 1]"),
            (0.0 <= self.mutpb <= 1.0, "mutpb", "a probability in [0, 1]"),
            (self.mutation in MUTATION_READINGS, "mutation", " or ".join(MUTATION_READINGS)),
            (0.0 < self.mut_bits <= 350, "mut_bits", "in (0, 350]"),
            (self.tournament >= 1, "tournament", "at least 1"),
            (0 <= self.elite < self.population, "elite", "in [0, population)"),
            (self.no_rule in NO_RULE, "no_rule", " or ".join(NO_RULE)),
        ]
        for ok, name, expected in checks:
            if not ok:
                raise ConfigError(f"{name}: expected {expected}, got {getattr(self, name)!r}")
        if not worlds.resolve(self.world).is_file():
            raise ConfigError(f"world: no such file or shipped world {self.world!r} "
                              f"(shipped: {', '.join(worlds.names())})")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> RunConfig:
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ConfigError(f"unknown settings {sorted(unknown)}")
        data = dict(data)
        if "weights" in data:
            data["weights"] = FitnessWeights(**data["weights"])
        return cls(**data)
