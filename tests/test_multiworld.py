"""Training in many worlds, jittered starts and held-out validation."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from support import kill_run_after

from evolution import Evaluator, RunConfig, evolve, noise_seed
from evolution.cli import main
from evolution.evaluator import episode_settings
from evolution.generation import WorldSet, combine, score_generation
from evolution.parallel import SerialBackend
from evolution.worldset import drawn_worlds, start_pose
from khepsim import Khepera, load_world
from khepsim.sensors import WallGrid
from khepsim.suites import load_worlds

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = str(ROOT / "worlds" / "corridor.json")
CORNER = str(ROOT / "worlds" / "corner.json")
SUITE = "seeds=1-3,cols=3,rows=3,cell=140-200"
HELD_OUT = "seeds=90-91,cols=3,rows=3,cell=150-180"
MULTI = RunConfig(worlds=(CORRIDOR, CORNER, SUITE), worlds_per_generation=3, jitter_mm=10,
                  jitter_deg=15, validate=(HELD_OUT,), validate_top=2, population=6,
                  generations=2, steps=150, seed=3)


def genomes(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 2, (n, 350), dtype=np.uint8)


class _ManyChunks(SerialBackend):
    workers = 5


def test_a_multi_world_evaluation_equals_the_worlds_one_at_a_time():
    config = replace(MULTI, worlds_per_generation=0, jitter_mm=0, jitter_deg=0)
    worlds = WorldSet(load_worlds(config.worlds), [], Khepera())
    g = genomes(7)
    scored = score_generation(_ManyChunks(), worlds, config, g, generation=4)
    for w, world in enumerate(worlds.train):
        seeds = [noise_seed(config.seed, 4, i, w) for i in range(7)]
        alone = Evaluator(world, episode_settings(config), config.weights)(g, seeds)
        got = [ep[w].evaluation for ep in scored.episodes]
        assert got == alone
    for i, ev in enumerate(scored.evaluations):
        per = [e.evaluation.fitness for e in scored.episodes[i]]
        assert ev.fitness == pytest.approx(np.mean(per))
        assert ev.collisions == sum(e.evaluation.collisions for e in scored.episodes[i])


def test_min_aggregate_and_the_goal_of_every_world():
    from controllers.fitness import Evaluation

    a = Evaluation(10.0, 1, 5.0, 2, 3, 4, 100)
    b = Evaluation(-4.0, 2, 1.0, 2, 3, 1, None)
    assert combine([a, b], "min").fitness == -4.0
    assert combine([a, b], "mean").fitness == 3.0
    assert combine([a, b], "mean").goal_step is None
    assert combine([a, replace(b, goal_step=250)], "mean").goal_step == 250
    assert combine([a], "min") == a


def test_k_worlds_drawn_per_generation_from_the_seed():
    config = replace(MULTI, worlds_per_generation=2)
    draws = [drawn_worlds(config, 5, g) for g in range(30)]
    assert all(len(d) == 2 and len(set(d)) == 2 and max(d) < 5 for d in draws)
    assert len({tuple(d) for d in draws}) > 3  # it changes between generations
    assert draws == [drawn_worlds(config, 5, g) for g in range(30)]
    assert drawn_worlds(replace(config, worlds_per_generation=0), 5, 7) == [0, 1, 2, 3, 4]


def test_jittered_starts_stay_clear_and_within_bounds():
    robot = Khepera()
    for world in load_worlds([CORRIDOR, CORNER, SUITE]):
        grid = WallGrid(world, reach_mm=robot.radius_mm + 20)
        for g in range(40):
            pose = start_pose(world, MULTI, g, 0, grid, robot)
            base = np.array([world.start.x_mm, world.start.y_mm, world.start.heading_deg])
            assert np.all(np.abs(pose[:2] - base[:2]) <= MULTI.jitter_mm + 1e-9)
            assert abs(pose[2] - base[2]) <= MULTI.jitter_deg + 1e-9
            assert grid.clearance_mm(pose[None, :2])[0] >= robot.radius_mm + 2


def test_multi_world_runs_are_reproducible_whatever_the_workers(tmp_path):
    serial = evolve(MULTI, tmp_path / "s", workers=1, log=None)
    pooled = evolve(MULTI, tmp_path / "p", workers=2, log=None)
    chunky = evolve(MULTI, tmp_path / "c", log=None, backend=_ManyChunks())
    rows = [[dict(r) for r in x.logbook] for x in (serial, pooled, chunky)]
    assert rows[0] == rows[1] == rows[2]
    assert serial.best == pooled.best == chunky.best
    assert "val_goal" in rows[0][0] and "val_collisions" in rows[0][0]


def test_validation_is_logged_and_can_pick_the_final_controller(tmp_path):
    result = evolve(replace(MULTI, select_by="validation"), tmp_path, workers=1, log=None)
    best = json.loads((tmp_path / "best.json").read_text())
    assert best["selected_by"] == "validation"
    val = best["validation"]
    assert 0 <= val["goal_share"] <= 1 and len(val["per_world"]) == 2
    held_out = {w.name for w in load_worlds([HELD_OUT])}
    assert {p["world"] for p in val["per_world"]} == held_out
    assert not held_out & {e["world"] for e in best["episodes"]}
    logged = [r["val_fitness"] for r in result.logbook]
    assert max(logged) == val["fitness"]
    header = (tmp_path / "logbook.csv").read_text().splitlines()[0]
    assert header.endswith("val_fitness,val_goal,val_collisions")
    assert (tmp_path / "fitness.png").stat().st_size > 0


def test_a_multi_world_run_resumes_after_sigkill(tmp_path):
    args = ["--world", CORRIDOR, CORNER, "--suite", SUITE, "--worlds-per-generation", "2",
            "--jitter-mm", "10", "--validate", HELD_OUT, "--population", "6",
            "--generations", "4", "--steps", "200", "--seed", "2", "--workers", "1"]
    assert main([*args, "--out", str(tmp_path / "whole"), "--quiet"]) == 0
    killed = tmp_path / "killed"
    assert kill_run_after(args, killed) < 4
    assert main(["--resume", str(killed), "--quiet"]) == 0
    assert (killed / "logbook.csv").read_text() == (tmp_path / "whole" / "logbook.csv").read_text()
    whole = json.loads((tmp_path / "whole" / "best.json").read_text())
    resumed = json.loads((killed / "best.json").read_text())
    assert resumed["genome"] == whole["genome"] and resumed["episodes"] == whole["episodes"]


def test_the_default_run_is_still_the_papers_experiment():
    from evolution.cli import build_parser, config_from_args, given_options

    assert config_from_args(build_parser().parse_args([]), given_options([])) == RunConfig()
    assert RunConfig().worlds == ("worlds/training.json",) and not RunConfig().validate


def test_the_robust_preset_and_explicit_options_on_top():
    from evolution.cli import build_parser, config_from_args, given_options

    argv = ["--preset", "robust", "--population", "12"]
    config = config_from_args(build_parser().parse_args(argv), given_options(argv))
    assert config.population == 12 and config.select_by == "validation"
    assert config.validate and config.worlds != RunConfig().worlds
    trained = {w.walls.tobytes() for w in load_worlds(config.worlds)}
    assert not trained & {w.walls.tobytes() for w in load_worlds(config.validate)}
    assert not trained & {w.walls.tobytes() for w in load_worlds(["heldout"])}


def test_the_randomized_preset_is_the_robust_one_under_randomization():
    from evolution import preset

    robust, randomized = preset("robust-full"), preset("robust-randomized")
    assert randomized.robot_ranges is not None and robust.robot_ranges is None
    assert randomized.weights.rules > robust.weights.rules  # cheaper rules
    same = {f: getattr(robust, f) for f in ("worlds", "validate", "population", "restarts")}
    assert same == {f: getattr(randomized, f) for f in same}
    randomized.check()


def test_a_world_given_as_a_string_is_one_world():
    assert RunConfig(worlds=CORRIDOR).worlds == (CORRIDOR,)
    assert load_world(CORRIDOR).name == load_worlds(RunConfig(worlds=CORRIDOR).worlds)[0].name


def test_a_collision_can_end_the_training_episode():
    from khepsim import simulate

    world = load_world(CORRIDOR)

    def ahead_then_left(readings):  # drives into the corridor's side wall
        return (2.0, 8.0)

    full = simulate(world, ahead_then_left, steps=400, seed=0, noise=False)
    cut = simulate(world, ahead_then_left, steps=400, seed=0, noise=False,
                   stop_at_collision=True)
    assert full.collision_steps > 1
    first = int(np.argmax(full.touching))
    assert cut.collision_steps == 1 and len(cut.pose) == first + 1
    np.testing.assert_array_equal(cut.pose, full.pose[:first + 1])
    assert cut.distance_cm < full.distance_cm


def test_a_sparse_first_generation_has_rules_with_fewer_conditions():
    import random

    from controllers import decode_genome
    from evolution import ga

    def conditions_per_rule(toggle_p: float) -> float:
        tb = ga.make_toolbox(replace(RunConfig(), init_toggle_p=toggle_p))
        with ga.ga_random(random.Random(0)):
            pop = tb.population(n=300)
        rules = [r for g in ga.genomes_array(pop, RunConfig()) for r in decode_genome(g).rules]
        return float(np.mean([len(r.conditions) for r in rules]))

    def expected(p: float) -> float:  # Binomial(8, p) given >= 1: empty rules are ignored
        return 8 * p / (1 - (1 - p) ** 8)

    assert conditions_per_rule(0.5) == pytest.approx(expected(0.5), abs=0.25)
    assert conditions_per_rule(0.125) == pytest.approx(expected(0.125), abs=0.15)


def test_a_controller_that_goes_nan_mid_run_stops_the_episode_with_a_clear_error():
    from khepsim import simulate

    calls = []

    def breaks_at_step_3(readings):
        calls.append(1)
        return (float("nan"), 1.0) if len(calls) > 3 else (1.0, 1.0)

    with pytest.raises(ValueError, match="step 3: the controller commanded"):
        simulate(load_world(CORRIDOR), breaks_at_step_3, steps=20, seed=0)


def test_a_run_config_becomes_episode_settings_in_one_place():
    from khepsim import SimulationSettings

    config = RunConfig(steps=300, validate_steps=900, noise=False, collision_ends_episode=True)
    big = Khepera(radius_mm=30.0)
    assert episode_settings(config, big) == SimulationSettings(
        steps=300, noise=False, robot=big, stop_at_collision=True)
    # validation episodes always run their full length
    assert episode_settings(config, validation=True) == SimulationSettings(
        steps=900, noise=False, stop_at_collision=False)
