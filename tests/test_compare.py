"""`python -m evolution.compare` on two small worlds and two controllers."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from controllers import load_controller
from evolution.compare import main
from khepsim import Braitenberg, load_world, simulate

ROOT = Path(__file__).resolve().parents[1]
WORLDS = [str(ROOT / "worlds" / "corridor.json"), str(ROOT / "worlds" / "corner.json")]


def test_compare_two_worlds_two_controllers(tmp_path, capsys):
    assert main(["--worlds", *WORLDS, "--controllers", "braitenberg", "rules=avoider",
                 "--seeds", "3", "--steps", "400", "--out", str(tmp_path)]) == 0
    rows = list(csv.DictReader((tmp_path / "comparison.csv").open()))
    assert [(r["world"], r["controller"]) for r in rows] == [
        ("corridor", "braitenberg"), ("corridor", "rules"),
        ("corner", "braitenberg"), ("corner", "rules")]
    md = (tmp_path / "comparison.md").read_text()
    assert md.count("\n") == 2 + 4 and "goal reached" in md
    assert (tmp_path / "comparison.png").stat().st_size > 0

    # the batched numbers are those of one robot per seed, run alone
    world = load_world(WORLDS[1])
    alone = [simulate(world, Braitenberg(), steps=400, seed=s) for s in range(3)]
    row = rows[2]
    assert float(row["checkpoints_mean"]) == np.mean([t.checkpoints for t in alone])
    assert np.isclose(float(row["distance_cm_mean"]), np.mean([t.distance_cm for t in alone]),
                      rtol=1e-5)
    assert float(row["goal_mean"]) == np.mean([t.reached_goal for t in alone])
    fuzzy = load_controller("avoider")
    alone = [simulate(load_world(WORLDS[0]), fuzzy, steps=400, seed=s) for s in range(3)]
    assert float(rows[1]["collisions_mean"]) == np.mean([t.collision_steps for t in alone])


def test_compare_reports_bad_input(tmp_path, capsys):
    assert main(["--worlds", "nope.json", "--controllers", "braitenberg",
                 "--out", str(tmp_path)]) == 2
    assert "nope.json" in capsys.readouterr().err
    assert main(["--worlds", WORLDS[0], "--controllers", "no_such_controller",
                 "--out", str(tmp_path)]) == 2
    capsys.readouterr()
    # two files of one stem would share a row: refused, with how to name them apart
    other = tmp_path / "elsewhere" / "avoider.rules"
    other.parent.mkdir()
    other.write_text((ROOT / "controllers" / "rulesets" / "avoider.rules").read_text())
    assert main(["--worlds", WORLDS[0], "--controllers",
                 str(ROOT / "controllers" / "rulesets" / "avoider.rules"), str(other),
                 "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "'avoider'" in err and "NAME=SPEC" in err and not (tmp_path / "out").exists()


def test_rule_bases_batched_together_equal_each_alone():
    from controllers.fitness import FitnessWeights
    from evolution.compare import run_cell, run_world

    world = load_world(WORLDS[1])
    ctls = {n: load_controller(n) for n in ("avoider", "wall_follower", "table2")}
    ctls["braitenberg"] = Braitenberg()
    together = run_world(world, ctls, [0, 1, 2], 300, FitnessWeights())
    for cell, (name, ctl) in zip(together, ctls.items(), strict=True):
        alone = run_cell(world, name, ctl, [0, 1, 2], 300, FitnessWeights())
        assert cell.controller == name
        for metric in ("goal", "goal_step", "checkpoints", "collisions"):
            np.testing.assert_array_equal(cell.values[metric], alone.values[metric])
        for metric in ("distance_cm", "fitness"):  # sums over a batch: last-bit rounding
            np.testing.assert_allclose(cell.values[metric], alone.values[metric], rtol=1e-12)
