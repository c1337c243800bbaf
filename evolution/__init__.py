"""evolution: the paper's genetic algorithm on DEAP, reproducible, resumable, parallel.

Public API:
    run(config, out, ...) -> RunResult      one evolution run (``python -m evolution.run``)
    evaluate(genomes, world, ...) -> list[Evaluation]
    RunConfig, FitnessWeights, Evaluation, RunResult, Checkpoint
"""

from controllers.fitness import Evaluation, FitnessWeights

from .checkpoint import Checkpoint
from .config import ConfigError, RunConfig
from .evaluate import Evaluator, evaluate, noise_seed
from .parallel import EvaluationError
from .runner import RunResult, run

__all__ = [
    "Checkpoint", "ConfigError", "Evaluation", "EvaluationError", "Evaluator",
    "FitnessWeights", "RunConfig", "RunResult", "evaluate", "noise_seed", "run",
]
