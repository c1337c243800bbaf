"""What a run keeps of an evaluated individual: typed records and their JSON.

An `IndividualRecord` is one individual of one generation: its genome, its aggregated
`Evaluation`, where it was found and the `Episode` behind each training world it was
driven in; a validated one also holds its `ValidationResult`. These are what a
checkpoint's ``best``, ``best_validation``, ``pareto`` and ``hall_of_fame`` hold, and what
best.json, pareto.json and hall_of_fame.json show. ``to_json``/``from_json`` write and
read exactly the JSON the run has always written (`checkpoint` checks a document before
``from_json`` reads it).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from controllers.fitness import Evaluation


def evaluation_from_json(data: dict) -> Evaluation:
    """An `Evaluation` from its JSON object (its fields by name). A record written before
    the smoothness terms (no ``wheel_change``, ``spin``) reads them as 0.0."""
    return Evaluation(**data)


@dataclass(frozen=True)
class Episode:
    """One training episode of an individual: world ``world_index`` (0-based, in the run's
    training list) named ``world``, driven with noise seed ``noise_seed`` from ``start``
    (x mm, y mm, heading deg)."""

    world: str
    world_index: int
    noise_seed: int
    start: tuple[float, float, float]
    evaluation: Evaluation

    def to_json(self) -> dict:
        return {"world": self.world, "world_index": self.world_index,
                "noise_seed": self.noise_seed, "start": list(self.start),
                "evaluation": asdict(self.evaluation)}

    @classmethod
    def from_json(cls, data: dict) -> Episode:
        return cls(data["world"], data["world_index"], data["noise_seed"],
                   tuple(data["start"]), evaluation_from_json(data["evaluation"]))


@dataclass(frozen=True)
class ValidationEpisode:
    """One validation episode: world ``world`` driven with noise seed ``noise_seed``."""

    world: str
    noise_seed: int
    evaluation: Evaluation

    def to_json(self) -> dict:
        return {"world": self.world, "noise_seed": self.noise_seed, **asdict(self.evaluation)}

    @classmethod
    def from_json(cls, data: dict) -> ValidationEpisode:
        fields = {k: v for k, v in data.items() if k not in ("world", "noise_seed")}
        return cls(data["world"], data["noise_seed"], evaluation_from_json(fields))


@dataclass(frozen=True)
class ValidationResult:
    """A genome driven in every validation world (`generation.score_validation`):
    goal_share (episodes that reached their goal / episodes, 0..1), collisions (mean
    collision steps per episode), fitness (mean, with the validation weights) and the
    episodes, world by world."""

    goal_share: float
    collisions: float
    fitness: float
    per_world: tuple[ValidationEpisode, ...]

    def to_json(self) -> dict:
        return {"goal_share": self.goal_share, "collisions": self.collisions,
                "fitness": self.fitness, "per_world": [e.to_json() for e in self.per_world]}

    @classmethod
    def of_episodes(cls, episodes: tuple[ValidationEpisode, ...]) -> ValidationResult:
        """The result of a genome's (or any controller's) validation episodes: goal share,
        mean collision steps and mean fitness over them."""
        evs = [e.evaluation for e in episodes]
        return cls(goal_share=float(np.mean([e.reached_goal for e in evs])),
                   collisions=float(np.mean([e.collisions for e in evs])),
                   fitness=float(np.mean([e.fitness for e in evs])), per_world=episodes)

    @classmethod
    def from_json(cls, data: dict) -> ValidationResult:
        return cls(data["goal_share"], data["collisions"], data["fitness"],
                   tuple(ValidationEpisode.from_json(e) for e in data["per_world"]))

    def summary(self) -> dict:
        """The logbook's validation columns."""
        return {"val_fitness": self.fitness, "val_goal": self.goal_share,
                "val_collisions": self.collisions}

    @classmethod
    def from_summary(cls, row: dict) -> ValidationResult:
        """The result a logbook row's validation columns tell (`summary`), no episodes."""
        return cls(row["val_goal"], row["val_collisions"], row["val_fitness"], ())


@dataclass(frozen=True)
class IndividualRecord:
    """Individual ``index`` of generation ``generation``: its genome (350 characters
    '0'/'1'), its Evaluation over its episodes, and its validation if it was validated.

    ``index`` is None and ``episodes`` empty only in a version-1 checkpoint's records,
    which kept the one episode's ``noise_seed`` instead (`runner` gives them their
    episode once the worlds are loaded; the seed is written back as it was read).
    """

    genome: str
    evaluation: Evaluation
    generation: int
    index: int | None
    episodes: tuple[Episode, ...]
    validation: ValidationResult | None = None
    noise_seed: int | None = None

    def to_json(self) -> dict:
        data: dict = {"genome": self.genome, "evaluation": asdict(self.evaluation),
                      "generation": self.generation}
        if self.index is not None:
            data["index"] = self.index
        if self.noise_seed is not None:
            data["noise_seed"] = self.noise_seed
        if self.episodes:
            data["episodes"] = [e.to_json() for e in self.episodes]
        if self.validation is not None:
            data["validation"] = self.validation.to_json()
        return data

    @classmethod
    def from_json(cls, data: dict) -> IndividualRecord:
        validation = data.get("validation")
        return cls(data["genome"], evaluation_from_json(data["evaluation"]),
                   data["generation"], data.get("index"),
                   tuple(Episode.from_json(e) for e in data.get("episodes", ())),
                   None if validation is None else ValidationResult.from_json(validation),
                   data.get("noise_seed"))
