"""Independent restarts of the GA, the final controller chosen on the validation worlds.

Which run of a GA finds a controller that works in unseen mazes depends on its seed
(docs/generalization.md: with the robust recipe 7 of 18 runs met the held-out target).
A run with ``config.restarts = R > 1`` is therefore R ordinary runs of the same settings,
one after another, restart k with seed ``seed * R + k`` in ``OUT/restart-k/`` (each a
complete run folder: checkpoint, logbook, best.json). Their R final controllers are then
driven again in the validation worlds, all with the same noise seeds (those of the
top-level seed, as `generation.score_validation` draws them), and the best by `restart_key` is
the run's controller: ``OUT/best.json`` (with a ``restarts`` table), ``OUT/best.rules``,
``OUT/fitness.png`` and ``OUT/trajectory.png`` are the chosen restart's,
``OUT/restarts.csv`` lists all of them.

``OUT/restarts.json`` holds the settings from the start, so a run killed at any moment
resumes (``--resume OUT``): finished restarts are read back from their checkpoints, the
interrupted one continues from its own, and the result is that of the uninterrupted run.
"""

from __future__ import annotations

import csv
import io
import json
from contextlib import ExitStack
from dataclasses import replace
from pathlib import Path
from typing import TextIO

import numpy as np

from khepsim.atomic import write_text_atomic

from . import ga
from .checkpoint import FILENAME, RESTARTS_FILE, Checkpoint, saved_generation
from .config import ConfigError, RunConfig
from .generation import (
    WorldSet,
    capped_workers,
    load_world_set,
    score_validation,
    validation_key,
)
from .parallel import Backend, owned_backend
from .progress import Eta, Interruption, OnStart, RunInterrupted, RunStart, WholeRun
from .records import ValidationResult
from .report import write_report
from .result import RunResult, best_summary, logbook_csv
from .runfolder import RestartsFile, SettingsChanged, claim, read_restarts_file, resumed_config
from .runner import run_single


def restart_seed(config: RunConfig, k: int) -> int:
    """The seed of restart k (0-based) of a run with ``config``."""
    return config.seed * config.restarts + k


def restart_key(result: ValidationResult, min_goal: float = 0.0,
                max_collisions: float | None = None) -> tuple[bool, float, float, float]:
    """Orders the restarts' final controllers by their validation
    (`generation.score_validation`): those that meet the target (at least ``min_goal``
    of the goals, at most ``max_collisions`` collision steps per episode; everyone if
    ``max_collisions`` is None) first, then goal share, then fewer collisions, then
    fitness.

    Inside a run the fitness key (`generation.validation_key`) guards against wall
    scrapers that reach one goal more by touching walls; each restart's final controller
    has passed that guard, so between them the share of held-out goals decides
    (docs/generalization.md, attempt R: with the fitness key, seed 1 took a restart with
    88 % of the held-out goals over one with 97 %).
    """
    meets = max_collisions is None or (result.goal_share >= min_goal
                                       and result.collisions <= max_collisions)
    return (meets, result.goal_share, -result.collisions, result.fitness)


def _start(out: Path, config: RunConfig, resume: bool) -> RunStart:
    """Where a restarted run picks up: the first restart whose checkpoint is not done
    (raced: not at ``race_at`` yet, then the first survivor not at the end)."""
    g, r = config.generations, config.restarts
    if not resume:
        return RunStart(out, False, 0, g, 0, r)
    legs = [(g, range(r))]
    if config.race_at:
        legs = [(config.race_at, range(r)), (g, None)]
    for end, which in legs:
        for k in (race_survivors(config, out) if which is None else which):
            saved = saved_generation(out / f"restart-{k}")
            if saved is None or saved < end:
                return RunStart(out, True, 0 if saved is None else saved + 1, g, k, r)
    return RunStart(out, True, g + 1, g, None, r)


def _one_restart(config: RunConfig, out: Path, k: int, log: TextIO | None,
                 backend: Backend, whole: WholeRun, kwargs: dict) -> RunResult:
    """Restart k, a plain run in ``OUT/restart-k`` (resumed if it has a checkpoint) to
    ``config.generations``."""
    # the race is the restarted run's, not a restart's
    sub = replace(config, restarts=1, seed=restart_seed(config, k), race_at=0, race_keep=1)
    folder = out / f"restart-{k}"
    if log is not None:
        print(f"restart {k + 1} of {config.restarts} (seed {sub.seed}) -> {folder}",
              file=log, flush=True)
    try:
        return run_single(sub, folder, resume=(folder / FILENAME).exists(), log=log,
                          backend=backend, whole=whole, **kwargs)
    except RunInterrupted as exc:
        raise RunInterrupted(Interruption(out, exc.where.generation, k,
                                          config.restarts)) from None
    except SettingsChanged as exc:
        raise ConfigError(f"resume: {folder} holds a run whose {exc.name} is {exc.saved!r}, "
                          f"not restart {k} of the run in {out} ({exc.name} {exc.asked!r}); "
                          f"move {folder} away to run restart {k} anew") from None


def run_restarts(config: RunConfig | None, out: Path | None, *, resume: bool,
                 log: TextIO | None, workers: int | None, dask: str | None,
                 backend: Backend | None, on_start: OnStart | None = None,
                 **kwargs) -> RunResult:
    """Run ``config.restarts`` restarts, each a `runner.run_single` run, then choose.

    Arguments as `launch.evolve`'s; ``kwargs`` go to every restart. One backend serves
    every restart and the final validation; the lock on ``out`` covers the restarts'
    folders.
    """
    with ExitStack() as held:
        saved = None
        if resume:
            out = held.enter_context(claim(out, resume=True))
            saved = read_restarts_file(out)
            # each restart checks its own generations against the extension
            config = resumed_config(saved.config, config, 0)
        config.check()
        # a bad world fails before any folder is written
        worlds = load_world_set(config, out / RESTARTS_FILE if resume else None,
                                saved.world_files if saved else None)
        if not resume:
            out = held.enter_context(claim(out, resume=False))
        write_text_atomic(out / RESTARTS_FILE, RestartsFile(config, worlds.files).save_text())
        if on_start is not None:
            on_start(_start(out, config, resume))
        if backend is None and not dask:
            workers = capped_workers(workers, config, worlds)
        return _run_restarts(config, out, log, workers, dask, backend, worlds, kwargs)


def _run_restarts(config: RunConfig, out: Path, log: TextIO | None, workers: int | None,
                  dask: str | None, backend: Backend | None, worlds: WorldSet,
                  kwargs: dict) -> RunResult:
    """The restarts one after another, then the choice; Ctrl-C says in which restart."""
    try:
        with owned_backend(backend, workers, dask) as be:
            results = _all_restarts(config, out, log, be, kwargs)
            genomes = np.array([ga.bits_array(r.best_genome) for r in results])
            checks = score_validation(be, worlds, config, genomes)
        result = _write_choice(config, out, results, checks, worlds)
    except RunInterrupted:  # in a restart: `_one_restart` said which
        raise
    except KeyboardInterrupt:
        raise RunInterrupted(Interruption(out, None, None, config.restarts)) from None
    if log is not None:
        val, k = result.best.validation, result.restart
        print(f"restarts: restart {k} (seed {results[k].config.seed}) chosen: validation goal "
              f"{val.goal_share:.0%}, {val.collisions:.1f} collision steps per episode",
              file=log, flush=True)
    return result


def _all_restarts(config: RunConfig, out: Path, log: TextIO | None, backend: Backend,
                  kwargs: dict) -> list[RunResult]:
    """Every restart's run, one after another; raced (``config.race_at``), every restart
    to generation ``race_at`` first, then the survivors (`race_survivors`) on to the end.
    A restart already past ``race_at`` (a resumed run) is left to its second leg."""
    r, g, eta = config.restarts, config.generations, Eta()  # one rate for the whole run
    if not config.race_at:
        return [_one_restart(config, out, k, log, backend,
                             WholeRun(k, r, eta, (r - k - 1) * (g + 1)), kwargs)
                for k in range(r)]
    at, keep = config.race_at, config.race_keep
    first = replace(config, generations=at)
    results: dict[int, RunResult] = {}
    for k in range(r):
        saved = saved_generation(out / f"restart-{k}")
        if saved is None or saved < at:
            later = (r - k - 1) * (at + 1) + keep * (g - at)
            results[k] = _one_restart(first, out, k, log, backend,
                                      WholeRun(k, r, eta, later), kwargs)
    survivors = race_survivors(config, out)
    if log is not None:
        print(f"race: after generation {at}, restarts "
              f"{', '.join(str(k + 1) for k in survivors)} of {r} go on", file=log, flush=True)
    for i, k in enumerate(survivors):
        results[k] = _one_restart(config, out, k, log, backend,
                                  WholeRun(k, r, eta, (keep - i - 1) * (g - at)), kwargs)
    for k in set(range(r)) - set(results):  # dropped, its run done: its files again
        results[k] = _one_restart(first, out, k, log, backend, WholeRun(k, r, eta, 0), kwargs)
    return [results[k] for k in range(r)]


def race_survivors(config: RunConfig, out: Path) -> list[int]:
    """The restarts (0-based, in order) that race on after generation ``config.race_at``:
    the ``race_keep`` best by the best validation each had by then, read from its
    checkpoint's logbook, so that a resumed run decides alike whatever came after."""
    def best_by_then(k: int) -> tuple:
        rows = Checkpoint.load(out / f"restart-{k}").logbook[:config.race_at + 1]
        return max(validation_key(ValidationResult.from_summary(row)) for row in rows)

    ranked = sorted(range(config.restarts), key=best_by_then, reverse=True)
    return sorted(ranked[:config.race_keep])


def _write_choice(config: RunConfig, out: Path, results: list[RunResult],
                  checks: list[ValidationResult], worlds: WorldSet) -> RunResult:
    """The restarts' best by validation as the run's result, and its files in ``out``."""
    k = max(range(len(results)),
            key=lambda j: restart_key(checks[j], config.restart_min_goal,
                                      config.restart_max_collisions))
    chosen = results[k]
    best = replace(chosen.best, validation=checks[k])
    result = RunResult(config, out, best, chosen.best_training, chosen.first_goal_generation,
                       chosen.logbook, sum(r.elapsed_s for r in results), chosen.operators,
                       chosen.pareto, chosen.hall_of_fame, restart=k)
    table = [{"restart": j, "seed": r.config.seed, "folder": f"restart-{j}",
              "generation_found": r.best_generation,
              "training_fitness": r.best_evaluation.fitness,
              **c.summary(), "chosen": j == k}
             for j, (r, c) in enumerate(zip(results, checks, strict=True))]
    summary = {**best_summary(result), "restart": k, "restarts": table}
    write_text_atomic(out / "restarts.csv", _csv(table))
    write_text_atomic(out / "logbook.csv", logbook_csv(chosen.logbook))
    write_report(result, worlds.train)
    write_text_atomic(out / "best.json", json.dumps(summary, indent=2))
    return result


def _csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()
