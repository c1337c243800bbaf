"""The revised fitness' smoothness terms (docs/model.md, "The revised fitness
(smoothness)"): the simulator's totals against a hand computation on both kernels, the
means and weights of the fitness, the paper's fitness unchanged, the NSGA-II objectives,
the command line and old records without the terms."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
from support import interrupted

from controllers import decode_genome, load_controller
from controllers.fitness import Evaluation, FitnessWeights, score, score_episode
from evolution import RunConfig, evolve
from evolution.checkpoint import Checkpoint
from evolution.cli import main
from evolution.evaluator import evaluate
from evolution.generation import combine
from evolution.limits import OBJECTIVES
from evolution.pareto import label
from khepsim import World, kernel, load_world, simulate_population
from khepsim.world import Goal, Pose

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = str(ROOT / "worlds" / "corridor.json")
TRAINING = ROOT / "worlds" / "training.json"
KERNELS = ["numpy"] + (["numba"] if kernel.numba is not None else [])


class OpenLoop:
    """Commands a fixed sequence (steps, N, 2), whatever the robots sense."""

    def __init__(self, sequence: np.ndarray) -> None:
        self.sequence = sequence
        self.t = 0

    def reset(self) -> None:
        self.t = 0

    def __call__(self, readings: np.ndarray) -> np.ndarray:
        out = self.sequence[self.t]
        self.t += 1
        return out


def oracle(sequence: np.ndarray, steps: int) -> tuple[float, float]:
    """wheel_change and spin totals of one robot's commands (T, 2), written out: the
    commands clipped to +-10 as applied, the robot at rest before the first step."""
    applied = np.clip(sequence[:steps], -10.0, 10.0)
    before = np.vstack([np.zeros((1, 2)), applied[:-1]])
    wheel = sum(abs(applied[t, 0] - before[t, 0]) + abs(applied[t, 1] - before[t, 1])
                for t in range(steps))
    spin = sum(abs(applied[t, 1] - applied[t, 0]) for t in range(steps))
    return float(wheel), float(spin)


@pytest.fixture(params=KERNELS)
def kernel_name(request):
    before = kernel.name()
    kernel.use(request.param)
    yield request.param
    kernel.use(before)


def test_totals_match_a_hand_computation(kernel_name):
    world = load_world(TRAINING)
    rng = np.random.default_rng(1)
    steps = 120
    sequence = rng.uniform(-13.0, 13.0, (steps, 3, 2))  # some beyond +-10: clipped
    sequence[:, 2] = [4.0, -4.0]  # a steady spin on the spot: one jump from rest
    traces = simulate_population(world, OpenLoop(sequence), [0, 1, 2], steps=steps)
    for i, tr in enumerate(traces):
        assert tr.steps_run == steps == len(tr.commands)
        wheel, spin = oracle(sequence[:, i], steps)
        assert tr.wheel_change == pytest.approx(wheel, rel=1e-12)
        assert tr.spin == pytest.approx(spin, rel=1e-12)
        np.testing.assert_array_equal(tr.commands, np.clip(sequence[:, i], -10, 10))
    assert traces[2].wheel_change == 8.0 and traces[2].spin == 8.0 * steps


def test_both_kernels_give_the_same_totals():
    if kernel.numba is None:
        pytest.skip("numba is not installed")
    world = load_world(TRAINING)
    sequence = np.random.default_rng(2).uniform(-12.0, 12.0, (80, 4, 2))
    before, got = kernel.name(), {}
    try:
        for name in ("numba", "numpy"):
            kernel.use(name)
            got[name] = [(t.wheel_change, t.spin) for t in simulate_population(
                world, OpenLoop(sequence), [0, 1, 2, 3], steps=80, record=False)]
    finally:
        kernel.use(before)
    assert got["numba"] == got["numpy"]  # bit for bit


def _box() -> World:
    box = [[[0, 0], [400, 0]], [[400, 0], [400, 400]], [[400, 400], [0, 400]],
           [[0, 400], [0, 0]]]
    return World("box", box, Pose(150.0, 200.0, 0.0), [[[250.0, 0.0], [250.0, 400.0]]],
                 Goal(320.0, 200.0, 30.0))


def test_an_episode_that_ends_at_the_goal_counts_only_its_steps(kernel_name):
    steps = 200
    sequence = np.zeros((steps, 2, 2))
    sequence[:, 0] = [10.0, 10.0]
    sequence[1::2, 0, 1] = 9.0  # robot 0 drives on to the goal, wobbling its right wheel
    sequence[:, 1] = [-3.0, 3.0]  # robot 1 turns on the spot for the whole episode
    a, b = simulate_population(_box(), OpenLoop(sequence), [0, 1], steps=steps, noise=False)
    assert a.reached_goal and a.steps_run == a.goal_step + 1 < steps
    assert len(a.commands) == a.steps_run and b.steps_run == steps and not b.reached_goal
    for tr, i in ((a, 0), (b, 1)):
        wheel, spin = oracle(sequence[:, i], tr.steps_run)
        assert (tr.wheel_change, tr.spin) == pytest.approx((wheel, spin), rel=1e-12)
    ev = score_episode(FitnessWeights(), a, None)
    assert ev.wheel_change == a.wheel_change / a.steps_run
    assert ev.spin == a.spin / a.steps_run
    # not recorded: the same totals and means, from steps_run
    quiet = simulate_population(_box(), OpenLoop(sequence), [0, 1], steps=steps, noise=False,
                                record=False)[0]
    assert len(quiet.commands) == 0 and quiet.steps_run == a.steps_run
    assert score_episode(FitnessWeights(), quiet, None) == ev


def test_a_zero_step_episode_has_zero_means():
    tr = simulate_population(_box(), OpenLoop(np.zeros((1, 1, 2))), [0], steps=0)[0]
    assert tr.steps_run == 0 and tr.wheel_change == tr.spin == 0.0
    ev = score_episode(FitnessWeights(wheel_change=-5.0, spin=-1.0), tr, None)
    assert ev.wheel_change == ev.spin == 0.0


def _genomes(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 2, (n, 350), dtype=np.uint8)


def test_default_weights_give_exactly_the_paper_fitness():
    genomes = _genomes(12, 0)
    evs = evaluate(genomes, CORRIDOR, steps=300)
    assert any(e.wheel_change > 0 for e in evs) and any(e.spin > 0 for e in evs)
    for g, e in zip(genomes, evs, strict=True):
        rb = decode_genome(g)
        eq18 = (-3.0 * e.collisions + 1.0 * e.distance_cm + -100.0 * rb.n_rules
                + -10.0 * rb.count_fuzzy_sets(False) + 500.0 * e.checkpoints)
        assert e.fitness == eq18  # bit for bit
    # a -0.0 stays -0.0: the terms are not even added with weight 0
    zero = score(FitnessWeights(distance=-1.0, checkpoints=-1.0), 0, 0.0, 0, 0, 0, None,
                 3.0, 2.0)
    assert zero.fitness == 0.0 and np.signbit(zero.fitness)


def test_weights_change_the_fitness_by_weight_times_mean():
    genomes = _genomes(8, 1)
    weights = FitnessWeights(wheel_change=-7.5, spin=-0.25)
    plain, smooth = (evaluate(genomes, CORRIDOR, steps=250, weights=w)
                     for w in (FitnessWeights(), weights))
    for p, s in zip(plain, smooth, strict=True):
        assert (p.wheel_change, p.spin) == (s.wheel_change, s.spin)
        assert s.fitness == pytest.approx(p.fitness - 7.5 * p.wheel_change - 0.25 * p.spin,
                                          rel=1e-12, abs=1e-9)


def test_worlds_combine_as_means():
    a = Evaluation(10.0, 1, 5.0, 2, 3, 1, None, wheel_change=2.0, spin=6.0)
    b = Evaluation(20.0, 2, 7.0, 2, 3, 2, 40, wheel_change=4.0, spin=1.0)
    both = combine([a, b], "mean")
    assert (both.wheel_change, both.spin) == (3.0, 3.5)
    assert both.collisions == 3 and both.fitness == 15.0


def test_objectives_and_labels():
    assert OBJECTIVES["wheel_change"] == OBJECTIVES["spin"] == -1
    assert label("wheel_change").endswith("(min)") and "speed units" in label("spin")


def test_nsga2_with_a_smoothness_objective(tmp_path):
    config = RunConfig(worlds=(CORRIDOR,), population=8, generations=2, steps=200, seed=3,
                       objectives=("checkpoints", "wheel_change"), selection="nsga2",
                       hall_of_fame=2)
    evolve(config, tmp_path, workers=1, log=None)
    doc = json.loads((tmp_path / "pareto.json").read_text())
    assert doc["objectives"] == [{"name": "checkpoints", "sense": "max"},
                                 {"name": "wheel_change", "sense": "min"}]
    for m in doc["members"]:
        assert m["objectives"]["wheel_change"] == m["evaluation"]["wheel_change"] >= 0
    assert "wheel change (/step)" in (tmp_path / "pareto.md").read_text()
    ckpt = json.loads((tmp_path / "checkpoint.json").read_text())
    assert all("wheel_change" in e and "spin" in e for e in ckpt["evaluations"])
    assert ckpt["config"]["weights"]["wheel_change"] == 0.0


def _strip(value):
    """``value`` (JSON) without the smoothness fields anywhere: as written before them."""
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in ("wheel_change", "spin")}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def test_old_checkpoints_and_halls_of_fame_without_the_fields_load(tmp_path):
    config = RunConfig(worlds=(CORRIDOR,), population=6, generations=3, steps=120, seed=4,
                       hall_of_fame=2)
    out = tmp_path / "cut"
    interrupted(config, out, 2)
    path = out / "checkpoint.json"
    old = _strip(json.loads(path.read_text()))
    assert "wheel_change" not in json.dumps(old)
    path.write_text(json.dumps(old))
    ckpt = Checkpoint.load(out)
    assert all(e.wheel_change == 0.0 == e.spin for e in ckpt.evaluations)
    assert ckpt.config.weights == FitnessWeights()
    assert main(["--resume", str(out), "--quiet"]) == 0
    hall = out / "hall_of_fame.json"
    hall.write_text(json.dumps(_strip(json.loads(hall.read_text()))))
    assert load_controller(f"{hall}#0") is not None
    # and a record of a bad smoothness value is refused, naming it
    bad = json.loads(path.read_text())
    bad["evaluations"][0]["spin"] = -1.0
    path.write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="evaluations\\[0\\].*spin"):
        Checkpoint.load(out)


def test_cli_refuses_a_weight_that_is_no_number(tmp_path, capsys):
    code = main(["--world", CORRIDOR, "--population", "4", "--generations", "1",
                 "--w-spin", "nan", "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "spin" in err and "finite" in err


def test_the_weights_travel_from_the_command_line(tmp_path):
    out = tmp_path / "run"
    assert main(["--world", CORRIDOR, "--population", "4", "--generations", "1", "--steps",
                 "50", "--w-wheel-change", "-2", "--w-spin", "-0.5", "--workers", "1",
                 "--out", str(out), "--quiet"]) == 0
    weights = json.loads((out / "checkpoint.json").read_text())["config"]["weights"]
    assert (weights["wheel_change"], weights["spin"]) == (-2.0, -0.5)
    assert asdict(FitnessWeights(**weights))["spin"] == -0.5
