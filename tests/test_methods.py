"""The comparison's framework and its CMA-ES method (`evolution.methods`): the MLP
controller alone, batched and as a population row give the same commands; batched
episodes equal one-robot episodes; files, options and budgets are checked; a tiny run
works end to end, is reproducible and resumes to the uninterrupted run."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import ROOT

from evolution import RunConfig
from evolution.methods import (
    MethodError,
    MethodSettings,
    MLPController,
    load_method_controller,
    train_method,
)
from evolution.methods.base import MethodRun
from evolution.methods.cli import main as methods_main
from evolution.methods.mlp import MLPPopulation, MLPShape
from khepsim import load_world, resolve_controller, simulate, simulate_population

TINY = RunConfig(worlds=("seeds=1000-1003,cols=3-3,rows=2-2,cell=150-150",),
                 worlds_per_generation=2,
                 validate=("seeds=600-601,cols=4-4,rows=2-2,cell=150-150",),
                 validate_top=2, validate_every=2, val_w_collisions=-16.0, steps=120,
                 validate_steps=150, select_by="validation", no_rule="hold")
SHAPE = MLPShape.kheperax(8)


def _params(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(0, 1.5, size=(n, SHAPE.n_params))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 12))
def test_a_population_row_alone_and_batched_gives_the_same_commands(seed, n):
    params = _params(seed, n)
    readings = np.random.default_rng(seed + 1).uniform(0, 1023, size=(n, 8))
    together = MLPPopulation(SHAPE, params)(readings)
    for i in range(n):
        alone = MLPController(SHAPE, params[i])
        assert np.array_equal(alone(readings[i]), together[i])
        assert np.array_equal(alone(readings)[i], together[i])


def test_the_forward_pass_is_the_textbook_network():
    params = _params(3, 1)[0]
    ctl = MLPController(SHAPE, params)
    (w1, b1), (w2, b2) = SHAPE.unpack(params)
    x = np.random.default_rng(4).uniform(0, 1023, size=(500, 8))
    oracle = np.clip(10 * np.tanh(np.tanh(x / 1023 @ w1.T + b1) @ w2.T + b2), -10, 10)
    assert np.max(np.abs(ctl(x) - oracle)) < 1e-12


def test_batched_episodes_equal_driving_each_network_alone():
    world = load_world(ROOT / "worlds" / "training.json")
    params = _params(7, 5)
    seeds = [11, 12, 13, 14, 15]
    together = simulate_population(world, MLPPopulation(SHAPE, params), seeds, steps=300)
    for i, s in enumerate(seeds):
        alone = simulate(world, MLPController(SHAPE, params[i]), steps=300, seed=s)
        assert np.array_equal(alone.pose, together[i].pose)
        assert (alone.collision_steps, alone.checkpoints) == (
            together[i].collision_steps, together[i].checkpoints)


def test_a_controller_file_round_trips_and_drives_by_its_name(tmp_path):
    ctl = MLPController(SHAPE, _params(1, 1)[0])
    path = tmp_path / "net.json"
    path.write_text(json.dumps(ctl.to_json()))
    back = resolve_controller(str(path))
    x = np.random.default_rng(2).uniform(0, 1023, size=(50, 8))
    assert np.array_equal(back(x), ctl(x))


@pytest.mark.parametrize("change, field", [
    ({"sizes": [8, 4]}, "$.sizes"), ({"sizes": [8, 0, 2]}, "$.sizes"),
    ({"activations": ["tanh", "cube"]}, "$.activations"),
    ({"params": [1.0, "x"]}, "$.params"), ({"params": [1.0, 2.0]}, "params"),
    ({"input_scale": float("nan")}, "$.input_scale"), ({"controller": "lstm"}, "$.controller"),
])
def test_a_bad_controller_file_is_one_line_naming_the_file_and_field(tmp_path, change, field):
    data = {**MLPController(SHAPE, _params(1, 1)[0]).to_json(), **change}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data, allow_nan=True))
    with pytest.raises(ValueError) as err:
        load_method_controller(path)
    assert str(path) in str(err.value) and field in str(err.value)
    assert "\n" not in str(err.value)


def test_other_files_are_left_to_the_other_loaders(tmp_path):
    path = tmp_path / "genome.json"
    path.write_text(json.dumps({"genome": "01"}))
    with pytest.raises(FileNotFoundError):
        load_method_controller(path)


@pytest.mark.parametrize("argv, words", [
    (["--method", "lstm", "--budget", "1e6"], "--method"),
    (["--method", "cmaes", "--budget", "0"], "--budget"),
    (["--method", "cmaes", "--budget", "-3"], "--budget"),
    (["--method", "cmaes", "--budget", "1.5"], "--budget"),
])
def test_bad_options_are_one_line(tmp_path, capsys, argv, words):
    with pytest.raises(SystemExit) as exit_:
        methods_main([*argv, "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip()
    assert exit_.value.code == 2 and words in err and "\n" not in err


def test_a_budget_too_small_for_one_round_is_refused_before_work(tmp_path):
    with pytest.raises(MethodError, match="^budget: expected at least"):
        MethodRun(MethodSettings("cmaes", 10, config=TINY), tmp_path / "x", log=None)


def test_a_preset_without_validation_is_refused():
    with pytest.raises(MethodError, match="^preset: expected one with validation"):
        MethodSettings("cmaes", 10**6, preset="paper").check()


def _tiny(method: str = "cmaes", **kw) -> MethodSettings:
    return MethodSettings(method, 60_000, seed=kw.pop("seed", 0), population=6,
                          curve_points=3, config=TINY, **kw)


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """One uninterrupted tiny run per method (folder, result), shared by the tests."""
    runs = {}

    def run(method: str):
        if method not in runs:
            folder = tmp_path_factory.mktemp(method)
            runs[method] = folder, train_method(_tiny(method), folder, log=None)
        return runs[method]

    return run


def test_a_tiny_run_ends_with_a_validated_controller_within_its_budget(whole):
    folder, trained = whole("cmaes")
    summary = json.loads((folder / "summary.json").read_text())
    assert trained.robot_steps <= 60_000 and summary["robot_steps"] == trained.robot_steps
    assert summary["size"] == {"weights": 90, "hidden": 8}
    ctl = resolve_controller(str(folder / "controller.json"))
    assert np.array_equal(ctl(np.full(8, 300.0)), trained.controller(np.full(8, 300.0)))
    curve = json.loads((folder / "curve.json").read_text())
    assert [p["robot_steps"] for p in curve] == sorted(p["robot_steps"] for p in curve)
    assert curve[-1]["robot_steps"] == trained.robot_steps


@pytest.mark.parametrize("method", ["cmaes", "ga-mlp"])
def test_another_seed_gives_another_controller(tmp_path, whole, method):
    # the same seed gives the same one: the resume test below runs it twice
    other = train_method(_tiny(method, seed=1), tmp_path / "other", log=None)
    assert not np.array_equal(whole(method)[1].controller.params, other.controller.params)


class _Killed(Exception):
    pass


@pytest.mark.parametrize("method", ["cmaes", "ga-mlp"])
def test_a_killed_run_resumes_to_the_uninterrupted_result(tmp_path, monkeypatch, whole,
                                                         method):
    folder, uninterrupted = whole(method)
    done = MethodRun.round_done

    def dies_after_two(self, state):
        done(self, state)
        if self.state.round == 2:
            raise _Killed

    monkeypatch.setattr(MethodRun, "round_done", dies_after_two)
    with pytest.raises(_Killed):
        train_method(_tiny(method), tmp_path / "cut", log=None)
    monkeypatch.setattr(MethodRun, "round_done", done)
    resumed = train_method(_tiny(method), tmp_path / "cut", log=None, resume=True)
    assert np.array_equal(resumed.controller.params, uninterrupted.controller.params)
    assert resumed.robot_steps == uninterrupted.robot_steps
    assert (tmp_path / "cut" / "controller.json").read_text() == (
        folder / "controller.json").read_text()


def test_resuming_with_other_settings_is_refused(whole):
    folder, _ = whole("cmaes")
    with pytest.raises(MethodError, match="state.pkl: expected a run of"):
        train_method(replace(_tiny(), population=8), folder, log=None, resume=True)


def test_a_trained_controller_drives_in_the_commands_users_run(tmp_path, whole):
    folder, trained = whole("cmaes")
    spec = str(folder / "controller.json")
    subprocess.run([sys.executable, "-m", "khepsim.run", "--world", "training",
                    "--controller", spec, "--steps", "50", "--out", str(tmp_path / "t.png")],
                   check=True, cwd=ROOT, capture_output=True)
    assert (tmp_path / "t.png").stat().st_size > 0
    subprocess.run([sys.executable, "-m", "evolution.compare", "--worlds", "training",
                    "--controllers", f"net={spec}", "wall_follower", "--seeds", "2",
                    "--steps", "100", "--out", str(tmp_path / "cmp")],
                   check=True, cwd=ROOT, capture_output=True)
    table = next((tmp_path / "cmp").glob("*.csv")).read_text()
    assert "net" in table and "wall_follower" in table
