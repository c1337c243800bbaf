"""One evolution run: generations of evaluate -> validate -> log -> checkpoint -> breed.

`evolve(config, out)` is what ``python -m evolution.run`` calls. A run killed at any
moment resumes from its last checkpoint (``resume=True``) and ends with exactly the
logbook, best genome and archives of the uninterrupted run, whatever the number of
workers. With one objective every generation is bred anew and evaluated whole; with
NSGA-II (``config.objectives``) only the offspring are evaluated, and the survivors are
chosen from parents and offspring together (`ga.survivors`).
"""

from __future__ import annotations

import json
import random
import sys
import time
from dataclasses import asdict, fields
from pathlib import Path
from typing import TextIO

import numpy as np
from deap import tools

from controllers.genome import genome_to_str
from khepsim.atomic import remove_stale_temporaries, write_text_atomic

from . import ga
from .archive import Archives, write_archives
from .checkpoint import (
    FILENAME,
    RESTARTS_FILE,
    Checkpoint,
    random_state_from_json,
    random_state_to_json,
)
from .config import ConfigError, RunConfig
from .generation import WorldSet, load_world_set, score_generation, validate, validation_key
from .operators import ToolboxHook, apply_hook, check_resumed_toolbox
from .parallel import Backend, make_backend
from .report import write_report
from .result import RunResult, best_summary, logbook_csv, logbook_header


def prepare_out(out: Path, resume: bool) -> None:
    """Make ``out`` ready for a run (a plain or a restarted one): on resume, remove what a
    killed write left; else refuse a folder that holds another run, and create it."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{'resume' if resume else 'out'}: {out} is a file, expected a folder")
    if resume:
        for path in remove_stale_temporaries(out):
            print(f"removed {path.name}, left by a killed write", file=sys.stderr)
        return
    for marker in (FILENAME, RESTARTS_FILE):
        if (out / marker).exists():
            raise ConfigError(f"out: {out} holds another run ({marker}); resume it with "
                              f"--resume {out}, or choose another --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"out: cannot create the folder {out} ({exc.strerror})") from None


def resumed_config(saved: RunConfig, asked: RunConfig | None, generation: int) -> RunConfig:
    """The settings a resumed run continues with: its own, or an explicit extension to at
    least ``generation`` generations."""
    if asked is None:
        return saved
    changed = [f.name for f in fields(RunConfig) if f.name != "generations"
               and getattr(asked, f.name) != getattr(saved, f.name)]
    if changed:
        name = changed[0]
        raise ConfigError(f"resume: a resumed run keeps the settings it was started with; "
                          f"{name} was {getattr(saved, name)!r}, got {getattr(asked, name)!r} "
                          f"(start a new run with another --out to change it)")
    if asked.generations < generation:
        raise ConfigError(f"generations: the run already has {generation} generations; "
                          f"expected at least that, got {asked.generations}")
    return asked


def _check_episodes(ckpt: Checkpoint, worlds: WorldSet, path: Path) -> None:
    """Check the checkpoint's best records against the run's worlds, which only now are
    loaded; a version-1 record (one world, no episodes) gets its one episode."""
    for name, rec in (("best", ckpt.best), ("best_validation", ckpt.best_validation)):
        if not rec:
            continue
        if "episodes" not in rec:
            if not isinstance(rec.get("noise_seed"), int):
                raise ConfigError(f"{path}: {name}: expected 'episodes' or 'noise_seed'")
            s = worlds.train[0].start
            rec["episodes"] = [{"world": worlds.train[0].name, "world_index": 0,
                                "noise_seed": rec["noise_seed"],
                                "start": [s.x_mm, s.y_mm, s.heading_deg],
                                "evaluation": rec["evaluation"]}]
        for k, ep in enumerate(rec["episodes"]):
            where = f"{path}: {name}.episodes[{k}]"
            w = ep["world_index"]
            if not 0 <= w < len(worlds.train):
                raise ConfigError(f"{where}.world_index: expected 0..{len(worlds.train) - 1} "
                                  f"(the run's training worlds), got {w}")
            clear = worlds.grids[w].clearance_mm(np.array(ep["start"][:2], dtype=float)[None])
            if clear[0] < worlds.robot.radius_mm:
                raise ConfigError(f"{where}.start: expected a pose clear of the walls of "
                                  f"{worlds.train[w].name!r}, got {ep['start']}")


def _record(scored, genomes, i: int, generation: int) -> dict:
    """What the run keeps of individual ``i`` of a generation (checkpoint, best.json)."""
    return {"genome": genome_to_str(genomes[i]), "evaluation": asdict(scored.evaluations[i]),
            "generation": generation, "index": i, "episodes": scored.episodes[i]}


def _restore_population(ckpt: Checkpoint, config: RunConfig) -> list:
    cls = ga.individual_class(config.objectives)
    population = [ga.from_bitstring(b, cls) for b in ckpt.population]
    for ind, ev in zip(population, ckpt.evaluations, strict=True):
        ind.fitness.values = ga.objective_values(ev, config.objectives)
        ind.record = {"evaluation": ev}  # a survivor's own; NSGA-II saves it again
    return population


def evolve(config: RunConfig | None, out: str | Path = "runs/latest", *,
        workers: int | None = None, dask: str | None = None, resume: bool = False,
        log: TextIO | None = sys.stdout, backend: Backend | None = None,
        toolbox_hook: ToolboxHook | None = None) -> RunResult:
    """Evolve controllers with ``config``, writing logbook, checkpoint and best to ``out``.

    Args:
        config: the run's settings. With ``resume``, None continues the run as it was
            started; a config must then equal the saved one but for ``generations``,
            which extends the run.
        workers: local processes (None: one per core; 1: in this process).
        dask: address of a Dask scheduler to evaluate on instead.
        resume: continue the run whose checkpoint is in ``out``.
        log: where the per-generation lines go (None: silent).
        backend: an evaluation backend to use instead of workers/dask (left open).
        toolbox_hook: ``hook(toolbox)``, called once after the operators of ``config`` are
            registered, to register your own (e.g. ``toolbox.register("mate",
            tools.cxUniform, indpb=0.1)``). What the toolbox then holds is recorded in the
            checkpoint and best.json; a run started with a hook resumes only with a hook
            that registers the same (`operators.check_resumed_toolbox`).
    """
    out = Path(out)
    if (isinstance(config, RunConfig) and config.restarts != 1) or (
            resume and (out / RESTARTS_FILE).exists()):
        from .restarts import evolve_restarts  # it runs each restart with this function

        return evolve_restarts(config, out, resume=resume, log=log, workers=workers,
                               dask=dask, backend=backend, toolbox_hook=toolbox_hook)
    ckpt = Checkpoint.load(out) if resume else None
    if ckpt is not None:
        config = resumed_config(ckpt.config, config, ckpt.generation)
    if not isinstance(config, RunConfig):
        raise ConfigError("config: expected a RunConfig (None only with resume=True)")
    config.validate_settings()
    tb = ga.make_toolbox(config)
    ops = apply_hook(tb, config, toolbox_hook)
    if ckpt is not None:
        check_resumed_toolbox(ckpt.operators, ops, f"the run in {out}")
        if config.generations != ckpt.config.generations and log is not None:
            print(f"resume: generations {ckpt.config.generations} -> {config.generations} "
                  f"(the run is extended)", file=log, flush=True)
    worlds = load_world_set(config, out / FILENAME if ckpt is not None else None)
    if ckpt is not None:
        _check_episodes(ckpt, worlds, out / FILENAME)
    prepare_out(out, resume)
    stats = ga.statistics()
    logbook = tools.Logbook()
    logbook.header = logbook_header(config)
    archives = Archives(config)

    if ckpt is not None:
        population = _restore_population(ckpt, config)
        archives.restore(ckpt.pareto, ckpt.hall_of_fame)
        for rec in ckpt.logbook:
            logbook.record(**rec)
        best, best_val, first_goal = ckpt.best, ckpt.best_validation, ckpt.first_goal_generation
        rng = random.Random()
        rng.setstate(random_state_from_json(ckpt.random_state))
        start_gen, elapsed0 = ckpt.generation + 1, ckpt.elapsed_s
        # Every file is rewritten from the checkpoint: a kill between the checkpoint's
        # write and the logbook's must not leave the logbook a row short.
        write_text_atomic(out / "logbook.csv", logbook_csv(logbook))
    else:
        rng = random.Random(config.seed)
        with ga.ga_random(rng):
            population = tb.population(n=config.population)
        best, best_val, first_goal, start_gen, elapsed0 = {}, None, None, 0, 0.0

    own_backend = backend is None
    backend = backend or make_backend(workers, dask)
    t0 = time.perf_counter()
    try:
        for gen in range(start_gen, config.generations + 1):
            # One objective: the population is bred anew and all of it evaluated.
            # NSGA-II: only the offspring are, and the survivors chosen from both.
            parents = population if gen > 0 else []
            if gen > 0:
                with ga.ga_random(rng):
                    population = ga.next_generation(tb, population, config)
            genomes = ga.genomes_array(population, config)
            scored = score_generation(backend, worlds, config, genomes, gen)
            evals = scored.evaluations
            for i, ind in enumerate(population):
                ind.record = _record(scored, genomes, i, gen)
                ind.fitness.values = ga.objective_values(ind.record["evaluation"],
                                                         config.objectives)
            archives.update(population)
            evaluated = population
            with ga.ga_random(rng):
                population = ga.survivors(tb, parents, evaluated, config)
            ranked = sorted(range(len(evals)), key=lambda i: -evals[i].fitness)
            top = evals[ranked[0]]
            if not best or top.fitness > best["evaluation"]["fitness"]:
                best = evaluated[ranked[0]].record
            if first_goal is None and any(e.reached_goal for e in evals):
                first_goal = gen
            extra = {}
            if config.validate:
                chosen = ranked[:config.validate_top]
                results = validate(backend, worlds, config, genomes[chosen])
                j = max(range(len(chosen)), key=lambda j: validation_key(results[j]))
                extra = {"val_fitness": results[j]["fitness"],
                         "val_goal": results[j]["goal_share"],
                         "val_collisions": results[j]["collisions"]}
                if best_val is None or validation_key(results[j]) > validation_key(
                        best_val["validation"]):
                    best_val = {**evaluated[chosen[j]].record, "validation": results[j]}
            if archives.front is not None:
                extra["front"] = len(archives.front)
            logbook.record(gen=gen, evals=len(evals), **stats.compile(evals),
                           rules=top.rules, collisions=top.collisions,
                           checkpoints=top.checkpoints, goal=top.reached_goal, **extra)
            elapsed = elapsed0 + time.perf_counter() - t0
            Checkpoint(config, gen, [ga.to_bitstring(i) for i in population],
                       [i.record["evaluation"] for i in population], list(logbook), best,
                       first_goal, random_state_to_json(rng.getstate()), elapsed, best_val,
                       ops, archives.pareto_records(), archives.hall_records()).save(out)
            write_text_atomic(out / "logbook.csv", logbook_csv(logbook))
            if log is not None:
                done = gen - start_gen + 1
                eta = (time.perf_counter() - t0) / done * (config.generations - gen)
                print(f"{logbook.stream}   [{elapsed:6.0f} s, ETA {eta:5.0f} s]",
                      file=log, flush=True)
    finally:
        if own_backend:
            backend.close()

    final = best_val if config.select_by == "validation" and best_val else best
    result = RunResult(config, out, final, best, first_goal, logbook,
                       elapsed0 + time.perf_counter() - t0, ops, archives.pareto_records(),
                       archives.hall_records())
    write_text_atomic(out / "best.json", json.dumps(best_summary(result), indent=2))
    write_archives(out, archives, config, ops, [i.record["evaluation"] for i in population],
                   config.population * (config.generations + 1))
    write_report(result, worlds.train)
    return result
