"""Scoring one generation: every (individual, training world) pair, then validation.

All pairs of a generation go to the backend as one batch of tasks; within a task, the
robots of one world are stepped together as one vectorized population. An
individual's per-world results are combined into one `Evaluation` (fitness by
``config.aggregate``; collisions, distance and checkpoints summed; the goal step the
latest, or None unless every world's goal was reached), so a one-world run scores
exactly as before.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controllers.fitness import Evaluation
from khepsim import Khepera, World
from khepsim.sensors import WallGrid

from .config import ConfigError, RunConfig
from .evaluator import episode_settings, noise_seed
from .parallel import Backend, EvalTask, split, usable_workers
from .records import Episode, ValidationEpisode, ValidationResult
from .worldset import (
    check_jitter,
    check_world_files,
    drawn_worlds,
    load_world_list,
    start_pose,
    world_files,
)

_VALIDATION = 0x76616C  # "val": keeps validation noise apart from any generation's
_ROBOT = 0x726F62  # "rob": keeps the robot draws apart from every other stream


@dataclass
class WorldSet:
    """The resolved worlds of a run, with what each needs once (a culling grid), and the
    content hashes of those read from files (`worldset.world_files`)."""

    train: list[World]
    validate: list[World]
    robot: Khepera
    files: dict = field(default_factory=lambda: {"worlds": [], "validate": []})

    def __post_init__(self) -> None:
        reach = self.robot.radius_mm + 20.0
        self.grids = [WallGrid(w, reach_mm=reach) for w in self.train]


@contextmanager
def _named_in(saved_in: Path | None) -> Iterator[None]:
    """A setting's error, prefixed with the file the settings were read from, if any."""
    try:
        yield
    except ConfigError as exc:
        if saved_in is None:
            raise
        raise ConfigError(f"{saved_in}: config.{exc}") from None


def load_world_set(config: RunConfig, saved_in: Path | None = None,
                   saved_files: dict | None = None) -> WorldSet:
    """The training and validation worlds of ``config``, loaded and checked.

    A validation world that is also a training world is refused, and so is a start
    jitter that could leave a training world (`worldset.check_jitter`). ``saved_in``: the
    file the config was read from (a resumed run's checkpoint), named in the error of a
    world that does not load; ``saved_files``: the world-file hashes recorded there,
    checked first (`worldset.check_world_files`: an edited world is refused as such).
    """
    with _named_in(saved_in):
        train = load_world_list(config.worlds, "worlds")
        held_out = load_world_list(config.validate, "validate")
        files = world_files(train, held_out)
    if saved_in is not None:
        check_world_files(saved_files, files, saved_in)
    with _named_in(saved_in):
        check_jitter(config, train)
        seen = {w.walls.tobytes(): w.name for w in train}
        for w in held_out:
            if w.walls.tobytes() in seen:
                raise ConfigError(f"validate: world {w.name!r} is also a training world "
                                  f"({seen[w.walls.tobytes()]!r}); validation worlds must be "
                                  f"held out")
    return WorldSet(train, held_out, config.robot_model, files)


def capped_workers(workers: int | None, config: RunConfig, worlds: WorldSet) -> int:
    """Local workers for a run: ``workers`` capped at the most chunks one of its
    generations can evaluate at once (one per individual per drawn training world, or
    one per validation world) and at a few per core (`parallel.usable_workers`); a cap
    of an explicit number is said once on stderr."""
    k = config.worlds_per_generation or len(worlds.train)
    tasks = max(min(k, len(worlds.train)) * config.population, len(worlds.validate))
    n, note = usable_workers(workers, tasks)
    if note:
        print(note, file=sys.stderr, flush=True)
    return n


@dataclass
class GenerationScore:
    """A generation's results: (N,) aggregated Evaluations and the episodes behind them."""

    evaluations: list[Evaluation]
    episodes: list[tuple[Episode, ...]]  # per individual: one per world it was driven in


def combine(evals: list[Evaluation], how: str) -> Evaluation:
    """One individual's Evaluation over several worlds (see the module docstring).

    The smoothness terms (``wheel_change``, ``spin``: means per step, speed units) are
    combined as the mean over the worlds of each world's per-step mean (every world
    counts alike, however many steps its episode ran), so that, as the fitness with
    ``aggregate="mean"``, they stay on one world's scale.
    """
    if len(evals) == 1:
        return evals[0]
    goal_steps = [e.goal_step for e in evals]
    fitness = [e.fitness for e in evals]
    return Evaluation(
        fitness=float(min(fitness) if how == "min" else np.mean(fitness)),
        collisions=sum(e.collisions for e in evals),
        distance_cm=float(sum(e.distance_cm for e in evals)),
        rules=evals[0].rules,
        fuzzy_sets=evals[0].fuzzy_sets,
        checkpoints=sum(e.checkpoints for e in evals),
        goal_step=None if None in goal_steps else max(goal_steps),
        wheel_change=float(np.mean([e.wheel_change for e in evals])),
        spin=float(np.mean([e.spin for e in evals])),
    )


def _chunks_per_world(backend: Backend, n_worlds: int) -> int:
    # One task per worker in all (at least one per world): each task pays a fixed cost
    # per step (numpy and kernel calls, the controller call), so fewer, larger
    # vectorized populations are faster; at population 200 on 2 workers, 2 chunks
    # measured 1.37 times faster than 4, with identical results (issue 15).
    return max(1, -(-backend.workers // n_worlds))


def score_generation(backend: Backend, worlds: WorldSet, config: RunConfig,
                     genomes: np.ndarray, generation: int) -> GenerationScore:
    """Drive genomes (N, 350) in this generation's training worlds and score them."""
    n = len(genomes)
    drawn = drawn_worlds(config, len(worlds.train), generation)
    starts = {w: start_pose(worlds.train[w], config, generation, w, worlds.grids[w],
                            worlds.robot) for w in drawn}
    seeds = {w: [noise_seed(config.seed, generation, i, w) for i in range(n)] for w in drawn}
    tasks, where, weights = [], [], config.training_weights(generation)
    for w in drawn:
        settings = episode_settings(config, drawn_robot(config, worlds.robot, generation, w))
        for s in split(n, _chunks_per_world(backend, len(drawn))):
            tasks.append(EvalTask(worlds.train[w], settings, weights, genomes[s],
                                  tuple(seeds[w][s]), config.no_rule,
                                  tuple(float(v) for v in starts[w])))
            where.append((w, s))
    per_world: dict[int, list] = {w: [None] * n for w in drawn}
    for (w, s), chunk in zip(where, backend.run(tasks), strict=True):
        per_world[w][s] = chunk
    episodes = [tuple(Episode(worlds.train[w].name, w, seeds[w][i],
                              tuple(float(v) for v in starts[w]), per_world[w][i])
                      for w in drawn) for i in range(n)]
    evaluations = [combine([per_world[w][i] for w in drawn], config.aggregate)
                   for i in range(n)]
    return GenerationScore(evaluations, episodes)


def drawn_robot(config: RunConfig, robot: Khepera, *key: int) -> Khepera:
    """The robot of one (generation, training world) or (validation, world, repeat):
    ``robot`` itself, or under ``config.randomize`` one drawn from its ranges by the run's
    seed and ``key`` alone (the same on resume, whatever the workers)."""
    ranges = config.robot_ranges
    if ranges is None:
        return robot
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, _ROBOT, *key]))
    return ranges.draw(robot, rng)


def validation_seed(run_seed: int, world_index: int, repeat: int = 0) -> int:
    """The noise seed of episode ``repeat`` in validation world ``world_index``: the same
    every generation, so validation results compare across generations."""
    return noise_seed(run_seed, _VALIDATION, repeat, world_index + 1)


def score_validation(backend: Backend, worlds: WorldSet, config: RunConfig,
                     genomes: np.ndarray) -> list[ValidationResult]:
    """Drive genomes (k, 350) in every validation world from its own start,
    ``config.validate_seeds`` episodes of ``config.validation_steps`` steps each.

    Returns one `records.ValidationResult` per genome: goal_share (episodes that reached
    their world's goal / episodes), collisions (mean collision steps per episode), fitness
    (mean, with the validation weights, `RunConfig.validation_weights`), per_world (one
    entry per episode, world by world).
    """
    k, repeats = len(genomes), config.validate_seeds
    seeds = [[validation_seed(config.seed, v, r) for r in range(repeats)]
             for v in range(len(worlds.validate))]
    if config.robot_ranges is None:  # one robot: every episode of a world in one task
        settings = episode_settings(config, worlds.robot, validation=True)
        tasks = [EvalTask(world, settings, config.validation_weights,
                          np.repeat(genomes, repeats, axis=0), tuple(seeds[v]) * k,
                          config.no_rule) for v, world in enumerate(worlds.validate)]
        results = backend.run(tasks)  # results[v][j * repeats + r]: genome j, episode r
        result = [[[results[v][j * repeats + r] for r in range(repeats)]
                   for v in range(len(worlds.validate))] for j in range(k)]
    else:  # a robot per (world, repeat): one task each
        keys = [(v, r) for v in range(len(worlds.validate)) for r in range(repeats)]
        tasks = [EvalTask(worlds.validate[v], episode_settings(
            config, drawn_robot(config, worlds.robot, _VALIDATION, v, r), validation=True),
            config.validation_weights, genomes, (seeds[v][r],) * k, config.no_rule)
            for v, r in keys]
        results = dict(zip(keys, backend.run(tasks), strict=True))
        result = [[[results[v, r][j] for r in range(repeats)]
                   for v in range(len(worlds.validate))] for j in range(k)]
    out = []
    for j in range(k):
        out.append(ValidationResult.of_episodes(tuple(
            ValidationEpisode(w.name, seeds[v][r], result[j][v][r])
            for v, w in enumerate(worlds.validate) for r in range(repeats))))
    return out


def validation_key(result: ValidationResult) -> tuple[float, float, float]:
    """Orders validation results by the run's own objective on the validation worlds, the mean
    fitness of eq. (18) (as a validation loss is the training loss on held-out data; its
    collision weight may be set apart, `RunConfig.val_w_collisions`); ties by goal share,
    then by fewer collisions."""
    return (result.fitness, result.goal_share, -result.collisions)
