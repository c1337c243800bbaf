"""evolution: the paper's genetic algorithm on DEAP, reproducible, resumable, parallel.

Public API:
    evolve(config, out, ..., toolbox_hook=None) -> RunResult
        one evolution run: what the command ``python -m evolution.run`` does (`evolution.run`
        is that command's module); a hook(toolbox) registers your own DEAP operators
    evaluate(genomes, world, ...) -> list[Evaluation]   (a function: its module is
        `evolution.evaluator`, so that no submodule shadows it)
    Evaluator(world, settings, weights, no_rule)   scores batches; ``settings`` is a
        `khepsim.SimulationSettings`
    RunConfig, preset(name, **overrides), PRESETS ("paper", "robust", "robust-full",
        "robust-randomized")
    FitnessWeights, Evaluation, RunResult, Checkpoint
    IndividualRecord, ValidationResult: what RunResult.best and the checkpoint hold
A run trains in one or many worlds (files, shipped names, `khepsim.mazes` suites) and
may validate each generation's best in validation worlds (docs/generalization.md). Its
operators are settings (`RunConfig.crossover`, ``selection``, ``mutation``); with
``objectives`` it evolves by NSGA-II and keeps a Pareto front (docs/operators.md).
"""

from controllers.fitness import Evaluation, FitnessWeights

from .checkpoint import Checkpoint
from .config import ConfigError, RunConfig
from .evaluator import Evaluator, evaluate, noise_seed
from .launch import evolve
from .parallel import EvaluationError
from .presets import PRESETS, preset
from .records import IndividualRecord, ValidationResult
from .result import RunResult

__all__ = [
    "PRESETS", "Checkpoint", "ConfigError", "Evaluation", "EvaluationError", "Evaluator",
    "FitnessWeights", "IndividualRecord", "RunConfig", "RunResult", "ValidationResult",
    "evaluate", "evolve", "noise_seed", "preset",
]
