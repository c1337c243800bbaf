"""evolution: the paper's genetic algorithm on DEAP, reproducible, resumable, parallel.

Public API:
    evolve(config, out, ...) -> RunResult   one evolution run (what ``python -m evolution.run``
                                            does; `evolution.run` is that command's module)
    evaluate(genomes, world, ...) -> list[Evaluation]
    RunConfig, preset(name, **overrides), PRESETS ("paper", "robust")
    FitnessWeights, Evaluation, RunResult, Checkpoint
A run trains in one or many worlds (files, shipped names, `khepsim.mazes` suites) and
may validate each generation's best in held-out worlds (docs/generalization.md).
"""

from controllers.fitness import Evaluation, FitnessWeights

from .checkpoint import Checkpoint
from .config import PRESETS, ConfigError, RunConfig, preset
from .evaluate import Evaluator, evaluate, noise_seed
from .parallel import EvaluationError
from .result import RunResult
from .runner import evolve

__all__ = [
    "PRESETS", "Checkpoint", "ConfigError", "Evaluation", "EvaluationError", "Evaluator",
    "FitnessWeights", "RunConfig", "RunResult", "evaluate", "evolve", "noise_seed", "preset",
]
