"""The state of a run after a generation, written atomically so a killed run resumes.

The checkpoint holds the evaluated population, the logbook, the best individual so
far and the GA's random state; resuming continues with the next generation exactly
as the uninterrupted run would have.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from khepsim.atomic import write_text_atomic

from .config import ConfigError, RunConfig

FORMAT = "khepsim-evolution-checkpoint/1"
FILENAME = "checkpoint.json"


@dataclass
class Checkpoint:
    """A run after ``generation`` was evaluated.

    population: genomes as strings of '0'/'1'; evaluations: one dict per genome (the
    Evaluation's fields); logbook: DEAP logbook records; best: the best individual
    ever evaluated (genome, evaluation, generation, index, noise seed);
    random_state: the GA's ``random.Random`` state after the generation.
    """

    config: RunConfig
    generation: int
    population: list[str]
    evaluations: list[dict]
    logbook: list[dict]
    best: dict
    first_goal_generation: int | None
    random_state: list
    elapsed_s: float

    def save(self, folder: Path) -> Path:
        data = {"format": FORMAT, **self.__dict__, "config": self.config.to_dict()}
        path = Path(folder) / FILENAME
        write_text_atomic(path, json.dumps(data))
        return path

    @classmethod
    def load(cls, folder: Path) -> Checkpoint:
        path = Path(folder) / FILENAME
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"resume: no checkpoint in {folder} ({path} is missing)") from None
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{path}: not a checkpoint ({exc})") from None
        if data.pop("format", None) != FORMAT:
            raise ConfigError(f"{path}: expected format {FORMAT!r}")
        data["config"] = RunConfig.from_dict(data["config"])
        return cls(**data)


def random_state_to_json(state: tuple) -> list:
    version, internal, gauss = state
    return [version, list(internal), gauss]


def random_state_from_json(data: list) -> tuple:
    version, internal, gauss = data
    return (version, tuple(internal), gauss)
