"""What a finished run leaves: its RunResult, best.json and logbook.csv."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from deap import tools

from controllers.fitness import Evaluation

from .config import RunConfig
from .records import IndividualRecord

HEADER = ["gen", "evals", "avg", "std", "min", "max", "rules", "collisions", "checkpoints",
          "goal"]
VALIDATION_HEADER = ["val_fitness", "val_goal", "val_collisions"]
PARETO_HEADER = ["front"]  # members of the Pareto front so far


@dataclass
class RunResult:
    """What a run found: its final controller, the logbook and where it was written.

    ``best`` is the final controller's record (with its validation, if validated);
    ``best_training`` the best training fitness ever evaluated (the same record unless
    ``select_by="validation"``); ``operators`` what the toolbox held
    (`operators.apply_hook`); ``pareto`` the Pareto front's records, best first (None
    without objectives); ``hall_of_fame`` the hall of fame's records, best first;
    ``restart`` the chosen restart of a restarted run (`evolution.restarts`), else None.
    """

    config: RunConfig
    out: Path
    best: IndividualRecord
    best_training: IndividualRecord
    first_goal_generation: int | None
    logbook: tools.Logbook
    elapsed_s: float
    operators: dict = field(default_factory=dict)
    pareto: list[IndividualRecord] | None = None
    hall_of_fame: list[IndividualRecord] = field(default_factory=list)
    restart: int | None = None

    @property
    def best_genome(self) -> str:
        return self.best.genome

    @property
    def best_evaluation(self) -> Evaluation:
        return self.best.evaluation

    @property
    def best_generation(self) -> int:
        return self.best.generation


def logbook_header(config: RunConfig) -> list[str]:
    """The logbook's columns for ``config``: validation and Pareto-front size if it has them."""
    return (HEADER + (VALIDATION_HEADER if config.validate else [])
            + (PARETO_HEADER if config.objectives else []))


def best_summary(result: RunResult) -> dict:
    """The content of best.json."""
    from controllers import decode_genome

    rb = decode_genome(result.best_genome)
    best = result.best.to_json()
    summary = {
        "genome": result.best_genome,
        "rules": str(rb).splitlines(),
        "evaluation": best["evaluation"],
        "generation_found": best["generation"],
        "selected_by": result.config.select_by,
        "first_goal_generation": result.first_goal_generation,
        "episodes": best["episodes"],
        "no_rule": result.config.no_rule,  # so that load_controller drives it as evolved
        "config": result.config.to_dict(),
        "operators": result.operators,
        "elapsed_s": round(result.elapsed_s, 1),
    }
    if "validation" in best:
        summary["validation"] = best["validation"]
    if result.best_training is not result.best:
        training = result.best_training.to_json()
        summary["best_training"] = {k: training[k] for k in ("genome", "evaluation",
                                                             "generation")}
    return summary


def logbook_csv(logbook: tools.Logbook) -> str:
    cols = logbook.header
    rows = [",".join(cols)]
    for rec in logbook:
        rows.append(",".join(
            f"{rec[c]:.6g}" if isinstance(rec.get(c), float) else str(rec.get(c, ""))
            for c in cols))  # a generation not yet validated has no validation columns
    return "\n".join(rows) + "\n"
