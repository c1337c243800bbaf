"""Restarts (`evolution.restarts`): R plain runs, the best on the validation worlds chosen."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from support import ROOT, kill_run_after

from evolution import RunConfig, evolve
from evolution.cli import main
from evolution.config import ConfigError
from evolution.generation import load_world_set, validate
from evolution.parallel import SerialBackend

CORRIDOR = str(ROOT / "worlds" / "corridor.json")
VALIDATE = ("seeds=600-601,cols=3-3,rows=2-2,cell=150-150",)
CONFIG = RunConfig(worlds=(CORRIDOR,), validate=VALIDATE, validate_top=2,
                   select_by="validation", population=8, generations=2, steps=120, seed=4,
                   restarts=3)


def _best(folder) -> dict:
    return json.loads((folder / "best.json").read_text())


def test_each_restart_is_the_plain_run_of_its_seed_and_validation_chooses(tmp_path):
    result = evolve(CONFIG, tmp_path / "r", workers=1, log=None)
    top = _best(tmp_path / "r")
    genomes = []
    for k in range(3):
        plain = evolve(replace(CONFIG, restarts=1, seed=4 * 3 + k), tmp_path / f"p{k}",
                       workers=1, log=None)
        assert _best(tmp_path / "r" / f"restart-{k}")["genome"] == plain.best_genome
        assert top["restarts"][k]["seed"] == 4 * 3 + k
        genomes.append([int(c) for c in plain.best_genome])
    # every final controller validated alike; the most held-out goals, then fewer
    # collisions, then fitness
    checks = validate(SerialBackend(), load_world_set(CONFIG), CONFIG,
                      np.array(genomes, dtype=np.uint8))
    k = max(range(3), key=lambda j: (checks[j]["goal_share"], -checks[j]["collisions"],
                                     checks[j]["fitness"]))
    assert top["restart"] == k and top["genome"] == result.best_genome == "".join(
        map(str, genomes[k]))
    assert top["validation"]["goal_share"] == checks[k]["goal_share"]
    assert [r["chosen"] for r in top["restarts"]] == [j == k for j in range(3)]
    assert (tmp_path / "r" / "restarts.csv").read_text().count("\n") == 1 + 3
    assert top["config"]["restarts"] == 3


def test_killed_restarted_run_resumes_to_the_same_result(tmp_path):
    args = ["--world", CORRIDOR, "--validate", *VALIDATE, "--select-by", "validation",
            "--population", "8", "--generations", "3", "--steps", "120", "--seed", "2",
            "--restarts", "2", "--workers", "1"]
    assert main([*args, "--out", str(tmp_path / "whole"), "--quiet"]) == 0
    killed = tmp_path / "killed"
    # killed in the second restart, after its first generation
    assert kill_run_after(args, killed, checkpoint="restart-1/checkpoint.json") < 3, (
        "the run finished before it could be killed")
    assert not (killed / "best.json").exists()
    assert main(["--resume", str(killed), "--quiet"]) == 0
    whole, resumed = _best(tmp_path / "whole"), _best(killed)
    for key in ("genome", "evaluation", "validation", "restart"):
        assert resumed[key] == whole[key]
    assert resumed["restarts"] == whole["restarts"]
    assert (killed / "logbook.csv").read_text() == (tmp_path / "whole" / "logbook.csv").read_text()


@pytest.mark.parametrize("change, field", [
    ({"restarts": 0}, "restarts"),
    ({"restarts": 2, "validate": (), "select_by": "training"}, "restarts"),
    ({"restarts": 1000}, "restarts"),
    ({"val_w_collisions": float("nan")}, "val_w_collisions"),
    ({"val_w_collisions": "strong"}, "val_w_collisions"),
])
def test_bad_restarts_fail_before_any_work(tmp_path, change, field):
    with pytest.raises(ConfigError, match=field):
        evolve(replace(CONFIG, **change), tmp_path / "out", workers=1, log=None)
    assert not (tmp_path / "out").exists()


def test_resumed_restarts_keep_their_settings(tmp_path):
    evolve(replace(CONFIG, generations=0, restarts=2), tmp_path, workers=1, log=None)
    with pytest.raises(ConfigError, match="keeps the settings"):
        evolve(replace(CONFIG, generations=0, restarts=2, steps=99), tmp_path, workers=1,
               log=None, resume=True)
    with pytest.raises(ConfigError, match="holds another run"):
        evolve(replace(CONFIG, generations=0, restarts=2), tmp_path, workers=1, log=None)


def test_validation_fitness_takes_its_own_collision_weight():
    """Eq. (18) is linear in the collisions: the validation fitness with weight W is the
    training-weight fitness plus (W - w) * collision steps, world by world."""
    config = replace(CONFIG, restarts=1, steps=300)
    genomes = np.random.default_rng(3).integers(0, 2, (6, 350), dtype=np.uint8)
    worlds = load_world_set(config)
    plain = validate(SerialBackend(), worlds, config, genomes)
    strict = validate(SerialBackend(), worlds, replace(config, val_w_collisions=-40.0),
                      genomes)
    delta = -40.0 - config.weights.collisions
    assert any(p["collisions"] > 0 for p in plain), "no genome touched a wall: nothing tested"
    for p, s in zip(plain, strict, strict=True):
        assert s["collisions"] == p["collisions"] and s["goal_share"] == p["goal_share"]
        for pw, sw in zip(p["per_world"], s["per_world"], strict=True):
            assert sw["fitness"] == pytest.approx(pw["fitness"] + delta * pw["collisions"])
