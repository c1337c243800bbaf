"""The GA run: fitness, identity in batches, reproducibility, resume, failures, outputs."""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from support import kill_run_after

from controllers import GENOME_BITS
from evolution import ConfigError, FitnessWeights, RunConfig, evaluate, evolve
from evolution.cli import main
from evolution.parallel import (
    EvalTask,
    EvaluationError,
    PoolBackend,
    SerialBackend,
    evaluate_task,
)
from khepsim import SimulationSettings, load_world

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = str(ROOT / "worlds" / "corridor.json")
SMALL = RunConfig(worlds=(CORRIDOR,), population=8, generations=3, steps=150, seed=5)


def random_genomes(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 2, (n, GENOME_BITS), dtype=np.uint8)


def test_fitness_is_equation_18_of_its_terms():
    for ev in evaluate(random_genomes(12), CORRIDOR, steps=200, seed=1):
        expected = (-3 * ev.collisions + ev.distance_cm - 100 * ev.rules
                    - 10 * ev.fuzzy_sets + 500 * ev.checkpoints)
        assert ev.fitness == pytest.approx(expected)
        assert 0 <= ev.rules <= 10 and ev.checkpoints <= 3
    custom = FitnessWeights(collisions=0, distance=0, rules=1, fuzzy_sets=0, checkpoints=0)
    for ev in evaluate(random_genomes(5), CORRIDOR, steps=50, weights=custom):
        assert ev.fitness == ev.rules


def test_genome_alone_equals_genome_in_a_batch_of_200():
    world = load_world(CORRIDOR)
    genomes = random_genomes(200, seed=3)
    seeds = tuple(range(1000, 1200))
    batch = evaluate_task(EvalTask(world, SimulationSettings(steps=120), FitnessWeights(), genomes,
                                   seeds))
    for i in (0, 57, 199):
        alone = evaluate_task(EvalTask(world, SimulationSettings(steps=120), FitnessWeights(),
                                       genomes[i:i + 1], seeds[i:i + 1]))
        assert alone[0] == batch[i]


def logbook_rows(result) -> list[dict]:
    return [dict(r) for r in result.logbook]


def test_same_seed_same_run_whatever_the_workers(tmp_path):
    serial = evolve(SMALL, tmp_path / "serial", workers=1, log=None)
    pooled = evolve(SMALL, tmp_path / "pool", workers=2, log=None)
    chunky = evolve(SMALL, tmp_path / "chunky", log=None, backend=_ManyChunks())
    assert logbook_rows(serial) == logbook_rows(pooled) == logbook_rows(chunky)
    assert serial.best_genome == pooled.best_genome == chunky.best_genome
    other = evolve(replace(SMALL, seed=6), tmp_path / "other", workers=1, log=None)
    assert logbook_rows(other) != logbook_rows(serial)


def test_a_generation_is_one_task_per_worker():
    from evolution.generation import _chunks_per_world

    class Two(SerialBackend):
        workers = 2

    assert _chunks_per_world(Two(), 1) == 2  # one chunk per worker
    assert _chunks_per_world(Two(), 2) == 1  # one world per worker
    assert _chunks_per_world(Two(), 8) == 1  # never less than one chunk per world
    assert _chunks_per_world(SerialBackend(), 1) == 1


class _ManyChunks(SerialBackend):
    workers = 8  # the population of 8 is cut into 8 chunks of one


def test_outputs_of_a_run(tmp_path):
    result = evolve(SMALL, tmp_path, workers=1, log=None)
    for name in ("logbook.csv", "best.json", "best.rules", "fitness.png", "trajectory.png",
                 "checkpoint.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    best = json.loads((tmp_path / "best.json").read_text())
    assert best["genome"] == result.best_genome and len(best["genome"]) == GENOME_BITS
    assert best["evaluation"]["fitness"] == max(r["max"] for r in result.logbook)
    lines = (tmp_path / "logbook.csv").read_text().splitlines()
    assert lines[0].startswith("gen,evals,avg,std,min,max") and len(lines) == 1 + 4
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_killed_run_resumes_to_the_same_logbook(tmp_path):
    args = ["--world", CORRIDOR, "--population", "10", "--generations", "5", "--steps", "250",
            "--seed", "9", "--workers", "1"]
    assert main([*args, "--out", str(tmp_path / "whole"), "--quiet"]) == 0
    killed = tmp_path / "killed"
    # killed in the middle of generation 2 or later
    assert kill_run_after(args, killed) < 5, "the run finished before it could be killed"
    assert main(["--resume", str(killed), "--generations", "5", "--quiet"]) == 0
    for name in ("logbook.csv",):
        assert (killed / name).read_text() == (tmp_path / "whole" / name).read_text()
    whole = json.loads((tmp_path / "whole" / "best.json").read_text())
    resumed = json.loads((killed / "best.json").read_text())
    assert resumed["genome"] == whole["genome"]
    assert resumed["evaluation"] == whole["evaluation"]


@pytest.mark.parametrize("change, field", [
    ({"population": 1}, "population"),
    ({"cxpb": 1.5}, "cxpb"),
    ({"mutpb": -0.1}, "mutpb"),
    ({"worlds": ("no/such/world.json",)}, "worlds"),
    ({"elite": 8}, "elite"),
])
def test_bad_settings_fail_before_any_work(tmp_path, change, field):
    with pytest.raises(ConfigError, match=field):
        evolve(replace(SMALL, **change), tmp_path / "out", workers=1, log=None)
    assert not (tmp_path / "out").exists()


def test_folder_with_another_runs_checkpoint_is_refused(tmp_path, capsys):
    evolve(replace(SMALL, generations=0), tmp_path, workers=1, log=None)
    with pytest.raises(ConfigError, match="--resume"):
        evolve(SMALL, tmp_path, workers=1, log=None)
    assert main(["--world", CORRIDOR, "--out", str(tmp_path), "--population", "4"]) == 2
    assert "checkpoint" in capsys.readouterr().err


class _Flaky:
    """Picklable task function that fails on its first call while ``marker`` exists."""

    def __init__(self, marker: Path, die: bool = False, always: bool = False) -> None:
        self.marker, self.die, self.always = marker, die, always

    def __call__(self, task):
        if self.always:
            raise RuntimeError("permanent failure")
        if self.marker.exists():
            self.marker.unlink()
            if self.die:
                os._exit(1)  # the worker process dies mid-task
            raise RuntimeError("transient failure")
        return evaluate_task(task)


def _tasks(n: int = 3) -> list[EvalTask]:
    world = load_world(CORRIDOR)
    g = random_genomes(n)
    return [EvalTask(world, SimulationSettings(steps=60), FitnessWeights(), g[i:i + 1], (i,))
            for i in range(n)]


def test_failed_chunk_is_retried_once(tmp_path):
    tasks = _tasks()
    expected = SerialBackend().run(tasks)
    marker = tmp_path / "fail-once"
    marker.touch()
    assert SerialBackend().run(tasks, _Flaky(marker)) == expected
    with pytest.raises(EvaluationError, match="failed twice"):
        SerialBackend().run(tasks, _Flaky(marker, always=True))


def test_dead_worker_is_replaced_and_its_chunk_retried(tmp_path):
    tasks = _tasks()
    expected = SerialBackend().run(tasks)
    marker = tmp_path / "die-once"
    marker.touch()
    pool = PoolBackend(2)
    try:
        assert pool.run(tasks, _Flaky(marker, die=True)) == expected
    finally:
        pool.close()


def test_dask_cluster_gives_the_serial_result(tmp_path):
    distributed = pytest.importorskip("distributed")
    serial = evolve(SMALL, tmp_path / "serial", workers=1, log=None)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask = evolve(SMALL, tmp_path / "dask", dask=cluster.scheduler_address, log=None)
    assert logbook_rows(dask) == logbook_rows(serial)
    assert dask.best_genome == serial.best_genome


@pytest.mark.parametrize("option, value, field", [
    ("--w-collisions", "-7", "collisions"), ("--w-distance", "0.5", "distance"),
    ("--w-rules", "-50", "rules"), ("--w-fuzzy-sets", "-2", "fuzzy_sets"),
    ("--w-checkpoints", "300", "checkpoints"), ("--distinct-sets", None, "distinct_sets"),
])
def test_every_fitness_option_reaches_the_score(tmp_path, option, value, field):
    from controllers import decode_genome

    argv = ["--world", CORRIDOR, "--population", "4", "--generations", "1", "--steps", "100",
            "--workers", "1", "--quiet", "--out", str(tmp_path), option]
    assert main(argv + ([value] if value is not None else [])) == 0
    best = json.loads((tmp_path / "best.json").read_text())
    weights = FitnessWeights(**best["config"]["weights"])
    assert getattr(weights, field) == (True if value is None else float(value))
    ev, rb = best["evaluation"], decode_genome(best["genome"])
    assert ev["fuzzy_sets"] == rb.count_fuzzy_sets(weights.distinct_sets)
    expected = (weights.collisions * ev["collisions"] + weights.distance * ev["distance_cm"]
                + weights.rules * ev["rules"] + weights.fuzzy_sets * ev["fuzzy_sets"]
                + weights.checkpoints * ev["checkpoints"])
    assert ev["fitness"] == pytest.approx(expected)


def test_distinct_sets_through_evaluate():
    from controllers import decode_genome

    g = random_genomes(10, seed=8)
    distinct = FitnessWeights(distinct_sets=True)
    for genome, ev in zip(g, evaluate(g, CORRIDOR, steps=30, weights=distinct), strict=True):
        assert ev.fuzzy_sets == len(decode_genome(genome).distinct_fuzzy_sets())


def test_a_repeated_genome_is_decoded_once(monkeypatch):
    import importlib

    ev_mod = importlib.import_module("evolution.evaluator")

    calls = []

    def counting(bits):
        calls.append(bytes(bits))
        return decode(bits)

    decode = ev_mod.decode_genome
    ev_mod._decode_cached.cache_clear()
    monkeypatch.setattr(ev_mod, "decode_genome", counting)
    g = random_genomes(3, seed=11)
    batch = np.concatenate([g, g[:1], g[:1]])  # an elite twice more
    rbs = ev_mod.decode_genomes(batch)
    assert len(calls) == 3 and rbs[3] is rbs[0] and rbs[4] is rbs[0]
    assert [decode(x) for x in batch] == rbs  # the cache changes nothing
    ev_mod.decode_genomes(g)  # the next generation repeats them all
    assert len(calls) == 3
    world = load_world(CORRIDOR)
    seeds = (1, 2, 3, 4, 5)
    cached = evaluate_task(EvalTask(world, SimulationSettings(steps=60), FitnessWeights(), batch,
                                    seeds))
    ev_mod._decode_cached.cache_clear()
    fresh = evaluate_task(EvalTask(world, SimulationSettings(steps=60), FitnessWeights(), batch,
                                   seeds))
    assert cached == fresh
