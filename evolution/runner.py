"""One evolution run: generations of evaluate -> validate -> log -> checkpoint -> breed.

`evolve(config, out)` is what ``python -m evolution.run`` calls. A run killed at any
moment resumes from its last checkpoint (``resume=True``) and ends with exactly the
logbook, best genome and archives of the uninterrupted run, whatever the number of
workers. With one objective every generation is bred anew and evaluated whole; with
NSGA-II (``config.objectives``) only the offspring are evaluated, and the survivors are
chosen from parents and offspring together (`ga.survivors`).

The run holds its folder from start to end (`runfolder.claim`); Ctrl-C ends it in a
`progress.RunInterrupted` that says where, with the checkpoint intact and the workers
gone.
"""

from __future__ import annotations

import json
import random
import sys
import time
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TextIO

import numpy as np
from deap import base, tools

from controllers.genome import genome_to_str
from khepsim.atomic import write_text_atomic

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
from .generation import (
    WorldSet,
    capped_workers,
    load_world_set,
    score_generation,
    validate,
    validation_key,
)
from .operators import ToolboxHook, apply_hook, check_resumed_toolbox
from .parallel import Backend, owned_backend
from .progress import Eta, Interruption, RunInterrupted, RunStart
from .report import write_report
from .result import RunResult, best_summary, logbook_csv, logbook_header
from .runfolder import claim, out_path, resumed_config

#: ``on_start(RunStart)``: called once the run's folder is claimed, before any worker starts.
OnStart = Callable[[RunStart], None]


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


@dataclass
class _Setup:
    """A run's checked settings and what they build, before its folder is written."""

    config: RunConfig
    toolbox: base.Toolbox
    operators: dict
    worlds: WorldSet
    checkpoint: Checkpoint | None


def _set_up(config: RunConfig | None, out: Path | None, resume: bool,
            hook: ToolboxHook | None) -> _Setup:
    """Check everything a run needs (the checkpoint, settings, operators, worlds), so that
    bad input fails before a new run's folder is made."""
    ckpt = Checkpoint.load(out) if resume else None
    if ckpt is not None:
        config = resumed_config(ckpt.config, config, ckpt.generation)
    if not isinstance(config, RunConfig):
        raise ConfigError("config: expected a RunConfig (None only with resume=True)")
    config.validate_settings()
    tb = ga.make_toolbox(config)
    ops = apply_hook(tb, config, hook)
    if ckpt is not None:
        check_resumed_toolbox(ckpt.operators, ops, f"the run in {out}")
    saved_in = out / FILENAME if ckpt is not None else None
    worlds = load_world_set(config, saved_in, ckpt.world_files if ckpt else None)
    if ckpt is not None:
        _check_episodes(ckpt, worlds, saved_in)
    return _Setup(config, tb, ops, worlds, ckpt)


@dataclass
class _State:
    """What the generation loop carries from one generation to the next."""

    population: list
    logbook: tools.Logbook
    archives: Archives
    best: dict
    best_val: dict | None
    first_goal: int | None
    rng: random.Random
    next_gen: int
    elapsed0: float


def _initial_state(s: _Setup, out: Path) -> _State:
    """Generation 0's random population, or everything a resumed run had."""
    config, ckpt = s.config, s.checkpoint
    logbook = tools.Logbook()
    logbook.header = logbook_header(config)
    archives = Archives(config)
    if ckpt is None:
        rng = random.Random(config.seed)
        with ga.ga_random(rng):
            population = s.toolbox.population(n=config.population)
        return _State(population, logbook, archives, {}, None, None, rng, 0, 0.0)
    archives.restore(ckpt.pareto, ckpt.hall_of_fame)
    for rec in ckpt.logbook:
        logbook.record(**rec)
    rng = random.Random()
    rng.setstate(random_state_from_json(ckpt.random_state))
    # Every file is rewritten from the checkpoint: a kill between the checkpoint's
    # write and the logbook's must not leave the logbook a row short.
    write_text_atomic(out / "logbook.csv", logbook_csv(logbook))
    return _State(_restore_population(ckpt, config), logbook, archives, ckpt.best,
                  ckpt.best_validation, ckpt.first_goal_generation, rng,
                  ckpt.generation + 1, ckpt.elapsed_s)


def _generation(st: _State, gen: int, s: _Setup, backend: Backend) -> None:
    """Breed (after generation 0), evaluate, validate and log generation ``gen``."""
    config, worlds, tb = s.config, s.worlds, s.toolbox
    # One objective: the population is bred anew and all of it evaluated.
    # NSGA-II: only the offspring are, and the survivors chosen from both.
    parents = st.population if gen > 0 else []
    if gen > 0:
        with ga.ga_random(st.rng):
            st.population = ga.next_generation(tb, st.population, config)
    genomes = ga.genomes_array(st.population, config)
    scored = score_generation(backend, worlds, config, genomes, gen)
    evals = scored.evaluations
    for i, ind in enumerate(st.population):
        ind.record = _record(scored, genomes, i, gen)
        ind.fitness.values = ga.objective_values(ind.record["evaluation"], config.objectives)
    st.archives.update(st.population)
    evaluated = st.population
    with ga.ga_random(st.rng):
        st.population = ga.survivors(tb, parents, evaluated, config)
    ranked = sorted(range(len(evals)), key=lambda i: -evals[i].fitness)
    top = evals[ranked[0]]
    if not st.best or top.fitness > st.best["evaluation"]["fitness"]:
        st.best = evaluated[ranked[0]].record
    if st.first_goal is None and any(e.reached_goal for e in evals):
        st.first_goal = gen
    extra = {}
    if config.validate:
        chosen = ranked[:config.validate_top]
        results = validate(backend, worlds, config, genomes[chosen])
        j = max(range(len(chosen)), key=lambda j: validation_key(results[j]))
        extra = {"val_fitness": results[j]["fitness"], "val_goal": results[j]["goal_share"],
                 "val_collisions": results[j]["collisions"]}
        if st.best_val is None or validation_key(results[j]) > validation_key(
                st.best_val["validation"]):
            st.best_val = {**evaluated[chosen[j]].record, "validation": results[j]}
    if st.archives.front is not None:
        extra["front"] = len(st.archives.front)
    st.logbook.record(gen=gen, evals=len(evals), **ga.statistics().compile(evals),
                      rules=top.rules, collisions=top.collisions, checkpoints=top.checkpoints,
                      goal=top.reached_goal, **extra)


def _save(st: _State, gen: int, s: _Setup, out: Path, elapsed: float) -> None:
    """The checkpoint after ``gen``, then the logbook (rewritten from it on resume)."""
    Checkpoint(s.config, gen, [ga.to_bitstring(i) for i in st.population],
               [i.record["evaluation"] for i in st.population], list(st.logbook), st.best,
               st.first_goal, random_state_to_json(st.rng.getstate()), elapsed, st.best_val,
               s.operators, st.archives.pareto_records(), st.archives.hall_records(),
               s.worlds.files).save(out)
    write_text_atomic(out / "logbook.csv", logbook_csv(st.logbook))


def _finish(st: _State, s: _Setup, out: Path, elapsed: float) -> RunResult:
    """The run's result and its files: best.json, the archives, the report."""
    config = s.config
    final = st.best_val if config.select_by == "validation" and st.best_val else st.best
    result = RunResult(config, out, final, st.best, st.first_goal, st.logbook, elapsed,
                       s.operators, st.archives.pareto_records(), st.archives.hall_records())
    write_text_atomic(out / "best.json", json.dumps(best_summary(result), indent=2))
    write_archives(out, st.archives, config, s.operators,
                   [i.record["evaluation"] for i in st.population],
                   config.population * (config.generations + 1))
    write_report(result, s.worlds.train)
    return result


def _run(s: _Setup, out: Path, workers: int | None, dask: str | None, log: TextIO | None,
         backend: Backend | None, on_start: OnStart | None) -> RunResult:
    """The generation loop of a set-up run whose folder is held."""
    config, ckpt = s.config, s.checkpoint
    st = _initial_state(s, out)
    if on_start is not None:
        on_start(RunStart(out, ckpt is not None, st.next_gen, config.generations))
    before = ckpt.config.generations if ckpt is not None else config.generations
    if before != config.generations and log is not None:
        how = "extended" if config.generations > before else "shortened"
        print(f"resume: generations {before} -> {config.generations} (the run is {how})",
              file=log, flush=True)
    if backend is None and not dask:
        workers = capped_workers(workers, config, s.worlds)
    in_progress: int | None = st.next_gen
    try:
        with owned_backend(backend, workers, dask) as be:
            t0, eta = time.perf_counter(), Eta()
            for gen in range(st.next_gen, config.generations + 1):
                in_progress = gen
                _generation(st, gen, s, be)
                _save(st, gen, s, out, st.elapsed0 + time.perf_counter() - t0)
                in_progress = gen + 1 if gen < config.generations else None
                eta.generation_done()
                if log is not None:
                    elapsed = st.elapsed0 + time.perf_counter() - t0
                    left = eta.seconds_left(config.generations - gen)
                    print(f"{st.logbook.stream}   [{elapsed:6.0f} s, ETA {left:5.0f} s]",
                          file=log, flush=True)
        in_progress = None
        return _finish(st, s, out, st.elapsed0 + time.perf_counter() - t0)
    except RunInterrupted:
        raise
    except KeyboardInterrupt:
        raise RunInterrupted(Interruption(out, in_progress)) from None


def evolve(config: RunConfig | None, out: str | Path | None = None, *,
           workers: int | None = None, dask: str | None = None, resume: bool = False,
           log: TextIO | None = sys.stdout, backend: Backend | None = None,
           toolbox_hook: ToolboxHook | None = None,
           on_start: OnStart | None = None) -> RunResult:
    """Evolve controllers with ``config``, writing logbook, checkpoint and best to ``out``.

    Args:
        config: the run's settings. With ``resume``, None continues the run as it was
            started; a config must then equal the saved one but for ``generations``,
            which extends the run.
        out: the run's folder: new or empty for a new run (None: a new folder
            ``runs/run-YYYYMMDD-HHMMSS``, `runfolder.claim`), the run's own with
            ``resume``. It is locked while the run lasts: a second run on it is refused.
        workers: local processes (None: one per core; 1: in this process); more than
            the run can use are capped, and a cap of an explicit number said on stderr.
        dask: address of a Dask scheduler to evaluate on instead.
        resume: continue the run whose checkpoint is in ``out``.
        log: where the per-generation lines go (None: silent).
        backend: an evaluation backend to use instead of workers/dask (left open).
        toolbox_hook: ``hook(toolbox)``, called once after the operators of ``config`` are
            registered, to register your own (e.g. ``toolbox.register("mate",
            tools.cxUniform, indpb=0.1)``). What the toolbox then holds is recorded in the
            checkpoint and best.json; a run started with a hook resumes only with a hook
            that registers the same (`operators.check_resumed_toolbox`).
        on_start: ``fn(RunStart)``, called once the folder is claimed and the settings
            checked, before any worker starts (the command line prints where the run
            writes, or where it picks up).

    Raises:
        ConfigError: bad settings, folder or checkpoint (before any generation runs).
        progress.RunInterrupted: Ctrl-C (a KeyboardInterrupt); the checkpoint is intact.
    """
    out = out_path(out)
    if resume and out is None:
        raise ConfigError("resume: expected the folder of the run to resume")
    if (isinstance(config, RunConfig) and config.restarts != 1) or (
            resume and (out / RESTARTS_FILE).exists()):
        from .restarts import evolve_restarts  # it runs each restart with this function

        return evolve_restarts(config, out, resume=resume, log=log, workers=workers,
                               dask=dask, backend=backend, on_start=on_start,
                               toolbox_hook=toolbox_hook)
    with ExitStack() as held:
        if resume:  # held first: no other run may change the checkpoint it reads
            out = held.enter_context(claim(out, resume=True))
        setup = _set_up(config, out, resume, toolbox_hook)
        if not resume:
            out = held.enter_context(claim(out, resume=False))
        return _run(setup, out, workers, dask, log, backend, on_start)
