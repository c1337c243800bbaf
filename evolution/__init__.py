"""evolution: the paper's genetic algorithm on DEAP, reproducible, resumable, parallel.

Public API:
    run(config, out, ..., toolbox_hook=None) -> RunResult
                                            one evolution run (``python -m evolution.run``);
                                            a hook(toolbox) registers your own operators
    evaluate(genomes, world, ...) -> list[Evaluation]
    RunConfig, preset(name, **overrides), PRESETS ("paper", "robust")
    FitnessWeights, Evaluation, RunResult, Checkpoint
A run trains in one or many worlds (files, shipped names, `khepsim.mazes` suites) and
may validate each generation's best in held-out worlds (docs/generalization.md). Its
operators are settings (`RunConfig.crossover`, ``selection``, ``mutation``); with
``objectives`` it evolves by NSGA-II and keeps a Pareto front (docs/operators.md).
"""

from controllers.fitness import Evaluation, FitnessWeights

from .checkpoint import Checkpoint
from .config import PRESETS, ConfigError, RunConfig, preset
from .evaluate import Evaluator, evaluate, noise_seed
from .parallel import EvaluationError
from .runner import RunResult, run

__all__ = [
    "PRESETS", "Checkpoint", "ConfigError", "Evaluation", "EvaluationError", "Evaluator",
    "FitnessWeights", "RunConfig", "RunResult", "evaluate", "noise_seed", "preset", "run",
]
