"""One evolution run: generations of evaluate -> log -> checkpoint -> breed.

`run(config, out)` is what ``python -m evolution.run`` calls. A run killed at any
moment resumes from its last checkpoint (``resume=True``) and ends with exactly the
logbook and best genome of the uninterrupted run, whatever the number of workers.
"""

from __future__ import annotations

import json
import random
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TextIO

from deap import tools

from controllers.fitness import Evaluation
from controllers.genome import genome_to_str
from khepsim import load_world
from khepsim.atomic import write_text_atomic

from . import ga
from .checkpoint import (
    FILENAME,
    Checkpoint,
    random_state_from_json,
    random_state_to_json,
)
from .config import ConfigError, RunConfig
from .evaluate import noise_seed
from .parallel import Backend, EvalTask, make_backend, split
from .report import write_report


@dataclass
class RunResult:
    """What a run found: the best individual ever evaluated and the logbook."""

    config: RunConfig
    out: Path
    best_genome: str
    best_evaluation: Evaluation
    best_generation: int
    best_noise_seed: int
    first_goal_generation: int | None
    logbook: tools.Logbook
    elapsed_s: float


def _evaluate_generation(backend: Backend, world, config: RunConfig, population: list,
                         generation: int) -> list[Evaluation]:
    genomes = ga.genomes_array(population)
    seeds = [noise_seed(config.seed, generation, i) for i in range(len(population))]
    tasks = [EvalTask(world, config.steps, config.weights, config.noise, genomes[s],
                      tuple(seeds[s]), config.no_rule)
             for s in split(len(population), backend.workers * 2)]
    return [ev for chunk in backend.run(tasks) for ev in chunk]


def _prepare_out(out: Path, resume: bool) -> None:
    if resume:
        return
    if (out / FILENAME).exists():
        raise ConfigError(f"out: {out} holds another run's checkpoint; resume it with "
                          f"--resume {out}, or choose another --out")
    out.mkdir(parents=True, exist_ok=True)


def run(config: RunConfig, out: str | Path = "runs/latest", *, workers: int | None = None,
        dask: str | None = None, resume: bool = False, log: TextIO | None = sys.stdout,
        backend: Backend | None = None) -> RunResult:
    """Evolve controllers with ``config``, writing logbook, checkpoint and best to ``out``.

    Args:
        workers: local processes (None: one per core; 1: in this process).
        dask: address of a Dask scheduler to evaluate on instead.
        resume: continue the run whose checkpoint is in ``out``; ``config`` then only
            says how many generations to run in all.
        log: where the per-generation lines go (None: silent).
        backend: an evaluation backend to use instead of workers/dask.
    """
    out = Path(out)
    if resume:
        ckpt = Checkpoint.load(out)
        config = replace(ckpt.config, generations=config.generations)
    config.validate()
    _prepare_out(out, resume)
    world = load_world(config.world)
    tb = ga.make_toolbox(config)
    stats = ga.statistics()
    logbook = tools.Logbook()
    logbook.header = ["gen", "evals", "avg", "std", "min", "max", "rules", "collisions",
                      "checkpoints", "goal"]

    if resume:
        population = [ga.from_bitstring(b) for b in ckpt.population]
        for ind, ev in zip(population, ckpt.evaluations, strict=True):
            ind.fitness.values = (ev["fitness"],)
        for rec in ckpt.logbook:
            logbook.record(**rec)
        best, first_goal = ckpt.best, ckpt.first_goal_generation
        rng = random.Random()
        rng.setstate(random_state_from_json(ckpt.random_state))
        start_gen, elapsed0 = ckpt.generation + 1, ckpt.elapsed_s
    else:
        rng = random.Random(config.seed)
        with ga.ga_random(rng):
            population = tb.population(n=config.population)
        best, first_goal, start_gen, elapsed0 = {}, None, 0, 0.0

    backend = backend or make_backend(workers, dask)
    t0 = time.perf_counter()
    try:
        for gen in range(start_gen, config.generations + 1):
            if gen > 0:
                with ga.ga_random(rng):
                    population = ga.next_generation(tb, population, config)
            evals = _evaluate_generation(backend, world, config, population, gen)
            for ind, ev in zip(population, evals, strict=True):
                ind.fitness.values = (ev.fitness,)
            i_best = max(range(len(evals)), key=lambda i: evals[i].fitness)
            top = evals[i_best]
            if not best or top.fitness > best["evaluation"]["fitness"]:
                best = {"genome": genome_to_str(population[i_best]), "evaluation": asdict(top),
                        "generation": gen, "index": i_best,
                        "noise_seed": noise_seed(config.seed, gen, i_best)}
            if first_goal is None and any(e.reached_goal for e in evals):
                first_goal = gen
            logbook.record(gen=gen, evals=len(evals), **stats.compile(population),
                           rules=top.rules, collisions=top.collisions,
                           checkpoints=top.checkpoints, goal=top.reached_goal)
            elapsed = elapsed0 + time.perf_counter() - t0
            Checkpoint(config, gen, [genome_to_str(i) for i in population],
                       [asdict(e) for e in evals], list(logbook), best, first_goal,
                       random_state_to_json(rng.getstate()),
                       elapsed).save(out)
            write_text_atomic(out / "logbook.csv", logbook_csv(logbook))
            if log is not None:
                done = gen - start_gen + 1
                left = config.generations - gen
                eta = (time.perf_counter() - t0) / done * left
                print(f"{logbook.stream}   [{elapsed:6.0f} s, ETA {eta:5.0f} s]",
                      file=log, flush=True)
    finally:
        backend.close()

    result = RunResult(config, out, best["genome"], Evaluation(**best["evaluation"]),
                       best["generation"], best["noise_seed"], first_goal, logbook,
                       elapsed0 + time.perf_counter() - t0)
    write_text_atomic(out / "best.json", json.dumps(best_summary(result), indent=2))
    write_report(result, world)
    return result


def best_summary(result: RunResult) -> dict:
    """The content of best.json."""
    from controllers import decode_genome

    rb = decode_genome([int(c) for c in result.best_genome])
    return {
        "genome": result.best_genome,
        "rules": str(rb).splitlines(),
        "evaluation": asdict(result.best_evaluation),
        "generation_found": result.best_generation,
        "first_goal_generation": result.first_goal_generation,
        "config": result.config.to_dict(),
        "elapsed_s": round(result.elapsed_s, 1),
    }


def logbook_csv(logbook: tools.Logbook) -> str:
    cols = logbook.header
    rows = [",".join(cols)]
    for rec in logbook:
        rows.append(",".join(
            f"{rec[c]:.6g}" if isinstance(rec[c], float) else str(rec[c]) for c in cols))
    return "\n".join(rows) + "\n"
