"""One evolution run: generations of evaluate -> validate -> log -> checkpoint -> breed.

`run_single(config, out)` is one run, new or resumed (`launch.evolve` chooses it, or
`restarts` runs it once per restart); it hands over to no other module. Its steps:
`_set_up` (settings, operators, worlds, checkpoint, checked before any folder is
written), `_initial_state` (generation 0, or the checkpoint's `_State`), `_generation`
(one generation), `_save` (the checkpoint built from the state, `_checkpoint`) and
`_finish` (result and files). Each generation's individuals are kept as
`records.IndividualRecord`; the DEAP individuals carry only their ``evaluation``.

A run killed at any moment resumes from its last checkpoint (``resume=True``) and ends
with exactly the logbook, best genome and archives of the uninterrupted run, whatever
the number of workers. With one objective every generation is bred anew and evaluated
whole; with NSGA-II (``config.objectives``) only the offspring are evaluated, and the
survivors are chosen from parents and offspring together (`ga.survivors`).

The run holds its folder from start to end (`runfolder.claim`); Ctrl-C ends it in a
`progress.RunInterrupted` that says where, with the checkpoint intact and the workers
gone.
"""

from __future__ import annotations

import json
import random
import sys
import time
from contextlib import ExitStack
from dataclasses import dataclass, field, replace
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
    Checkpoint,
    random_state_from_json,
    random_state_to_json,
    saved_generation,
)
from .config import ConfigError, RunConfig
from .generation import (
    GenerationScore,
    WorldSet,
    capped_workers,
    load_world_set,
    score_generation,
    score_validation,
    validation_key,
)
from .operators import ToolboxHook, apply_hook, check_resumed_toolbox
from .parallel import Backend, owned_backend
from .progress import Eta, Interruption, OnStart, RunInterrupted, RunStart, WholeRun
from .records import Episode, IndividualRecord
from .report import write_report
from .result import RunResult, best_summary, logbook_csv, logbook_header
from .runfolder import claim, resumed_config


def _migrated(rec: IndividualRecord, worlds: WorldSet, where: str) -> IndividualRecord:
    """A version-1 record (one world, no episodes) with its one episode."""
    if rec.episodes:
        return rec
    if not isinstance(rec.noise_seed, int):
        raise ConfigError(f"{where}: expected 'episodes' or 'noise_seed'")
    s = worlds.train[0].start
    episode = Episode(worlds.train[0].name, 0, rec.noise_seed,
                      (s.x_mm, s.y_mm, s.heading_deg), rec.evaluation)
    return replace(rec, episodes=(episode,))


def _check_episodes(ckpt: Checkpoint, worlds: WorldSet, path: Path) -> Checkpoint:
    """Check the checkpoint's best records against the run's worlds, which only now are
    loaded; a version-1 record (one world, no episodes) gets its one episode."""
    checked = {}
    for name in ("best", "best_validation"):
        rec = getattr(ckpt, name)
        if rec is None:
            continue
        rec = checked[name] = _migrated(rec, worlds, f"{path}: {name}")
        for k, ep in enumerate(rec.episodes):
            where = f"{path}: {name}.episodes[{k}]"
            w = ep.world_index
            if not 0 <= w < len(worlds.train):
                raise ConfigError(f"{where}.world_index: expected 0..{len(worlds.train) - 1} "
                                  f"(the run's training worlds), got {w}")
            clear = worlds.grids[w].clearance_mm(np.array(ep.start[:2], dtype=float)[None])
            if clear[0] < worlds.robot.radius_mm:
                raise ConfigError(f"{where}.start: expected a pose clear of the walls of "
                                  f"{worlds.train[w].name!r}, got {list(ep.start)}")
    return replace(ckpt, **checked)


def _records(scored: GenerationScore, genomes: np.ndarray,
             generation: int) -> list[IndividualRecord]:
    """What the run keeps of each individual of a generation (checkpoint, best.json)."""
    return [IndividualRecord(genome_to_str(genomes[i]), ev, generation, i, scored.episodes[i])
            for i, ev in enumerate(scored.evaluations)]


def _restore_population(ckpt: Checkpoint, config: RunConfig) -> list:
    cls = ga.individual_class(config.objectives)
    population = [ga.from_bitstring(b, cls) for b in ckpt.population]
    for ind, ev in zip(population, ckpt.evaluations, strict=True):
        ind.fitness.values = ga.objective_values(ev, config.objectives)
        ind.evaluation = ev  # a survivor's own; NSGA-II saves it again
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
    config.check()
    tb = ga.make_toolbox(config)
    ops = apply_hook(tb, config, hook)
    if ckpt is not None:
        check_resumed_toolbox(ckpt.operators, ops, f"the run in {out}")
    saved_in = out / FILENAME if ckpt is not None else None
    worlds = load_world_set(config, saved_in, ckpt.world_files if ckpt else None)
    if ckpt is not None:
        ckpt = _check_episodes(ckpt, worlds, saved_in)
    return _Setup(config, tb, ops, worlds, ckpt)


@dataclass
class _State:
    """What the generation loop carries from one generation to the next: the population
    (DEAP individuals, each with its ``evaluation``), the best record by training
    fitness (None before generation 0) and by validation."""

    population: list
    logbook: tools.Logbook
    archives: Archives
    best: IndividualRecord | None
    best_val: IndividualRecord | None
    first_goal: int | None
    rng: random.Random
    next_gen: int
    elapsed0: float
    #: candidates of generations not yet validated (``config.validate_every``), in order
    pending: list[IndividualRecord] = field(default_factory=list)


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
        return _State(population, logbook, archives, None, None, None, rng, 0, 0.0)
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
                  ckpt.generation + 1, ckpt.elapsed_s, list(ckpt.pending_validation))


def _generation(st: _State, gen: int, s: _Setup, backend: Backend) -> str | None:
    """Breed (after generation 0), evaluate, validate and log generation ``gen``; returns
    a line on the batch validated with it, if one was (``config.validate_every`` > 1)."""
    config, tb = s.config, s.toolbox
    # One objective: the population is bred anew and all of it evaluated.
    # NSGA-II: only the offspring are, and the survivors chosen from both.
    parents = st.population if gen > 0 else []
    if gen > 0:
        with ga.ga_random(st.rng):
            st.population = ga.next_generation(tb, st.population, config, gen)
    genomes = ga.genomes_array(st.population, config)
    scored = score_generation(backend, s.worlds, config, genomes, gen)
    evals, records = scored.evaluations, _records(scored, genomes, gen)
    for ind, ev in zip(st.population, evals, strict=True):
        ind.evaluation = ev
        ind.fitness.values = ga.objective_values(ev, config.objectives)
    st.archives.update(records)
    with ga.ga_random(st.rng):
        st.population = ga.survivors(tb, parents, st.population, config)
    ranked = sorted(range(len(evals)), key=lambda i: -evals[i].fitness)
    top = evals[ranked[0]]
    if st.best is None or top.fitness > st.best.evaluation.fitness:
        st.best = records[ranked[0]]
    if st.first_goal is None and any(e.reached_goal for e in evals):
        st.first_goal = gen
    extra = {} if st.archives.front is None else {"front": len(st.archives.front)}
    st.logbook.record(gen=gen, evals=len(evals), **ga.statistics().compile(evals),
                      rules=top.rules, collisions=top.collisions, checkpoints=top.checkpoints,
                      goal=top.reached_goal, **extra)
    if config.validate:
        st.pending += _candidates(ranked, records, config)
        if (gen + 1) % config.validate_every == 0 or gen == config.generations:
            first = st.pending[0].generation
            _validate_pending(st, s, backend)
            if config.validate_every > 1:
                v = st.best_val.validation
                return (f"validated generations {first}-{gen}: the best so far reaches "
                        f"{v.goal_share:.0%} of the validation goals, {v.collisions:.1f} "
                        f"collision steps per episode (generation {st.best_val.generation})")
    return None


def _candidates(ranked: list[int], records: list[IndividualRecord],
                config: RunConfig) -> list[IndividualRecord]:
    """A generation's validation candidates (``ranked``: its indices, fittest first): its
    ``validate_top`` fittest, of each deme (`ga.demes`) with islands; fittest first
    within each."""
    size = len(ranked) // config.islands
    return [records[i] for d in range(config.islands)
            for i in [i for i in ranked if i // size == d][:config.validate_top]]


def _validate_pending(st: _State, s: _Setup, backend: Backend) -> None:
    """Validate the waiting candidates (each generation's ``validate_top`` best, fittest
    first) in one batch, each distinct genome once; generation by generation, keep the
    best validated so far and fill in the logbook's validation columns.

    The outcome is that of validating each generation as it comes: a validation episode
    depends on the genome and the validation world and repeat alone
    (`generation.score_validation`), and the generations are taken in order.
    """
    pending, st.pending = st.pending, []
    distinct = list(dict.fromkeys(r.genome for r in pending))
    results = dict(zip(distinct, score_validation(
        backend, s.worlds, s.config, np.array([ga.bits_array(g) for g in distinct])),
        strict=True))
    for gen in dict.fromkeys(r.generation for r in pending):
        chosen = [r for r in pending if r.generation == gen]
        best = max(chosen, key=lambda r: validation_key(results[r.genome]))
        if st.best_val is None or validation_key(results[best.genome]) > validation_key(
                st.best_val.validation):
            st.best_val = replace(best, validation=results[best.genome])
        st.logbook[gen].update(results[best.genome].summary())


def _checkpoint(st: _State, s: _Setup, gen: int, elapsed: float) -> Checkpoint:
    """The checkpoint of the run's state after generation ``gen`` (``elapsed`` s in all)."""
    return Checkpoint(
        config=s.config, generation=gen, population=[ga.to_bitstring(i) for i in st.population],
        evaluations=[i.evaluation for i in st.population], logbook=list(st.logbook),
        best=st.best, first_goal_generation=st.first_goal,
        random_state=random_state_to_json(st.rng.getstate()), elapsed_s=elapsed,
        best_validation=st.best_val, operators=s.operators,
        pareto=st.archives.pareto_records(), hall_of_fame=st.archives.hall_records(),
        world_files=s.worlds.files, pending_validation=list(st.pending))


def _save(st: _State, gen: int, s: _Setup, out: Path, elapsed: float) -> None:
    """The checkpoint after ``gen``, then the logbook (rewritten from it on resume)."""
    _checkpoint(st, s, gen, elapsed).save(out)
    write_text_atomic(out / "logbook.csv", logbook_csv(st.logbook))


def _finish(st: _State, s: _Setup, out: Path, elapsed: float) -> RunResult:
    """The run's result and its files: best.json, the archives, the report."""
    config = s.config
    final = st.best_val if config.select_by == "validation" and st.best_val else st.best
    result = RunResult(config, out, final, st.best, st.first_goal, st.logbook, elapsed,
                       s.operators, st.archives.pareto_records(), st.archives.hall_records())
    write_text_atomic(out / "best.json", json.dumps(best_summary(result), indent=2))
    write_archives(out, st.archives, config, s.operators,
                   [i.evaluation for i in st.population],
                   config.population * (config.generations + 1))
    write_report(result, s.worlds.train)
    return result


def _run(s: _Setup, out: Path, workers: int | None, dask: str | None, log: TextIO | None,
         backend: Backend | None, on_start: OnStart | None,
         whole: WholeRun | None) -> RunResult:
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
    try:
        with owned_backend(backend, workers, dask) as be:
            t0, eta = time.perf_counter(), Eta()
            etas = (eta,) if whole is None else (eta, whole.eta)
            for gen in range(st.next_gen, config.generations + 1):
                validated = _generation(st, gen, s, be)
                _save(st, gen, s, out, st.elapsed0 + time.perf_counter() - t0)
                for e in etas:
                    e.generation_done()
                if log is not None:
                    elapsed = st.elapsed0 + time.perf_counter() - t0
                    left = eta.seconds_left(config.generations - gen)
                    of_run = "" if whole is None else \
                        f"; {whole.describe(gen, config.generations)}"
                    print(f"{st.logbook.stream}   [{elapsed:6.0f} s, ETA {left:5.0f} s"
                          f"{of_run}]", file=log, flush=True)
                    if validated:
                        print(validated, file=log, flush=True)
            if st.pending:  # a resumed run that was shortened to where it stood
                _validate_pending(st, s, be)
        return _finish(st, s, out, st.elapsed0 + time.perf_counter() - t0)
    except RunInterrupted:
        raise
    except KeyboardInterrupt:
        raise RunInterrupted(Interruption(out, _stopped_in(out, config, st.next_gen))) from None


def _stopped_in(out: Path, config: RunConfig, first: int) -> int | None:
    """The generation a stopped run was in, told by its checkpoint on disk rather than by
    the loop: a signal can arrive between a save and any note of it (even with the main
    thread's signals masked, another thread may take it), but the checkpoint is replaced
    atomically. The one after the saved generation (``first`` if none is saved yet); None
    once the last is saved, while the run's files are written."""
    saved = saved_generation(out)
    if saved is None:
        return first
    return None if saved >= config.generations else saved + 1


def run_single(config: RunConfig | None, out: Path | None, *, workers: int | None = None,
               dask: str | None = None, resume: bool = False,
               log: TextIO | None = sys.stdout, backend: Backend | None = None,
               toolbox_hook: ToolboxHook | None = None,
               on_start: OnStart | None = None, whole: WholeRun | None = None) -> RunResult:
    """One run (not restarted) of ``config`` in ``out``, new or resumed: arguments and
    errors as `launch.evolve`'s, ``out`` already a path (None only for a new run);
    ``whole``: the restarted run it is one restart of, for the progress line."""
    with ExitStack() as held:
        if resume:  # held first: no other run may change the checkpoint it reads
            out = held.enter_context(claim(out, resume=True))
        setup = _set_up(config, out, resume, toolbox_hook)
        if not resume:
            out = held.enter_context(claim(out, resume=False))
        return _run(setup, out, workers, dask, log, backend, on_start, whole)
