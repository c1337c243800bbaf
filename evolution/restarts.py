"""Independent restarts of the GA, the final controller chosen on the validation worlds.

Which run of a GA finds a controller that works in unseen mazes depends on its seed
(docs/generalization.md: with the robust recipe 7 of 18 runs met the held-out target).
A run with ``config.restarts = R > 1`` is therefore R ordinary runs of the same settings,
one after another, restart k with seed ``seed * R + k`` in ``OUT/restart-k/`` (each a
complete run folder: checkpoint, logbook, best.json). Their R final controllers are then
driven again in the validation worlds, all with the same noise seeds (those of the
top-level seed, as `generation.validate` draws them), and the best by `restart_key` is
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
from dataclasses import replace
from pathlib import Path
from typing import TextIO

import numpy as np

from khepsim.atomic import write_text_atomic

from .checkpoint import FILENAME, RESTARTS_FILE, Checkpoint
from .config import ConfigError, RunConfig
from .generation import WorldSet, load_world_set, validate
from .parallel import Backend, make_backend
from .report import write_report
from .result import RunResult, best_summary, logbook_csv
from .runner import evolve, prepare_out, resumed_config


def restart_seed(config: RunConfig, k: int) -> int:
    """The seed of restart k (0-based) of a run with ``config``."""
    return config.seed * config.restarts + k


def restart_key(result: dict) -> tuple[float, float, float]:
    """Orders the restarts' final controllers by their validation (`generation.validate`):
    goal share, then fewer collisions, then fitness.

    Inside a run the fitness key (`generation.validation_key`) guards against wall
    scrapers that reach one goal more by touching walls; each restart's final controller
    has passed that guard, so between them the share of held-out goals decides
    (docs/generalization.md, attempt R: with the fitness key, seed 1 took a restart with
    88 % of the held-out goals over one with 97 %).
    """
    return (result["goal_share"], -result["collisions"], result["fitness"])


def saved_config(folder: Path) -> RunConfig:
    """The settings of the run in ``folder``: a restarted run's, or a plain run's checkpoint."""
    path = Path(folder) / RESTARTS_FILE
    if not path.exists():
        return Checkpoint.load(Path(folder)).config
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except RecursionError:
        raise ConfigError(f"{path}: expected the JSON a restarted run writes (JSON nested "
                          f"too deep)") from None
    except (OSError, ValueError) as exc:  # UnicodeDecodeError, JSONDecodeError, huge ints
        raise ConfigError(f"{path}: expected the JSON a restarted run writes ({exc})") from None
    if not isinstance(data, dict) or "config" not in data:
        raise ConfigError(f"{path}: expected an object with 'config'")
    try:
        return RunConfig.from_dict(data["config"])
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def evolve_restarts(config: RunConfig | None, out: Path, *, resume: bool,
                    log: TextIO | None, workers: int | None, dask: str | None,
                    backend: Backend | None, **kwargs) -> RunResult:
    """Run ``config.restarts`` restarts, each a `runner.evolve` run, then choose.

    Arguments as `runner.evolve`'s; ``kwargs`` go to every restart. One backend serves
    every restart and the final validation.
    """
    out = Path(out)
    if resume:
        # each restart checks its own generations against the extension
        config = resumed_config(saved_config(out), config, 0)
    config.validate_settings()
    # a bad world fails before any folder is written
    worlds = load_world_set(config, out / RESTARTS_FILE if resume else None)
    prepare_out(out, resume)
    write_text_atomic(out / RESTARTS_FILE, json.dumps({"config": config.to_dict()}, indent=2))

    own_backend = backend is None
    backend = backend or make_backend(workers, dask)
    try:
        results = []
        for k in range(config.restarts):
            sub = replace(config, restarts=1, seed=restart_seed(config, k))
            folder = out / f"restart-{k}"
            if log is not None:
                print(f"restart {k + 1} of {config.restarts} (seed {sub.seed}) -> {folder}",
                      file=log, flush=True)
            results.append(evolve(sub, folder, resume=(folder / FILENAME).exists(), log=log,
                                  backend=backend, **kwargs))
        genomes = np.array([[int(c) for c in r.best_genome] for r in results], dtype=np.uint8)
        checks = validate(backend, worlds, config, genomes)
    finally:
        if own_backend:
            backend.close()
    result = _write_choice(config, out, results, checks, worlds)
    if log is not None:
        val, k = result.best["validation"], result.best["restart"]
        print(f"restarts: restart {k} (seed {results[k].config.seed}) chosen: validation goal "
              f"{val['goal_share']:.0%}, {val['collisions']:.1f} collision steps per episode",
              file=log, flush=True)
    return result


def _write_choice(config: RunConfig, out: Path, results: list[RunResult], checks: list[dict],
                  worlds: WorldSet) -> RunResult:
    """The restarts' best by validation as the run's result, and its files in ``out``."""
    k = max(range(len(results)), key=lambda j: restart_key(checks[j]))
    chosen = results[k]
    best = {**chosen.best, "validation": checks[k], "restart": k}
    result = RunResult(config, out, best, chosen.best_training, chosen.first_goal_generation,
                       chosen.logbook, sum(r.elapsed_s for r in results), chosen.operators,
                       chosen.pareto, chosen.hall_of_fame)
    table = [{"restart": j, "seed": r.config.seed, "folder": f"restart-{j}",
              "generation_found": r.best_generation,
              "training_fitness": r.best_evaluation.fitness,
              "val_fitness": c["fitness"], "val_goal": c["goal_share"],
              "val_collisions": c["collisions"], "chosen": j == k}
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
