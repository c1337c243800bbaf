"""Raced restarts (``RunConfig.race_at``, ``race_keep``): every restart to the race's
generation, then only the best by validation on; a survivor's run is its unraced run."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import replace

import pytest
from support import ROOT, DiesAtGeneration

from evolution import EvaluationError, RunConfig, evolve
from evolution.checkpoint import Checkpoint
from evolution.config import ConfigError
from evolution.parallel import SerialBackend

CONFIG = RunConfig(worlds=(str(ROOT / "worlds" / "corridor.json"),),
                   validate=("seeds=600-602,cols=3-3,rows=2-2,cell=150-150",), validate_top=2,
                   select_by="validation", population=8, generations=4, steps=150, seed=3,
                   restarts=4, race_at=2, race_keep=2)


def _rows(folder) -> list[dict]:
    return list(csv.DictReader((folder / "logbook.csv").open()))


def _key(row: dict) -> tuple:  # generation.validation_key, from the logbook's columns
    return (float(row["val_fitness"]), float(row["val_goal"]), -float(row["val_collisions"]))


def test_the_best_by_validation_race_on_and_run_as_unraced(tmp_path):
    log = io.StringIO()
    raced = evolve(CONFIG, tmp_path / "raced", workers=1, log=log)
    unraced = evolve(replace(CONFIG, race_at=0), tmp_path / "plain", workers=1, log=None)
    by_then = {k: max(_key(r) for r in _rows(tmp_path / "plain" / f"restart-{k}")[:3])
               for k in range(4)}
    survivors = sorted(sorted(by_then, key=by_then.get, reverse=True)[:2])
    assert f"restarts {survivors[0] + 1}, {survivors[1] + 1} of 4 go on" in log.getvalue()
    for k in range(4):
        folder = tmp_path / "raced" / f"restart-{k}"
        rows, plain = _rows(folder), _rows(tmp_path / "plain" / f"restart-{k}")
        assert Checkpoint.load(folder).generation == (4 if k in survivors else 2)
        assert rows == (plain if k in survivors else plain[:3])
    table = json.loads((tmp_path / "raced" / "best.json").read_text())["restarts"]
    assert len(table) == 4 and raced.best.validation is not None
    if raced.restart in survivors:  # the choice: the unraced run's, if it was a survivor
        assert raced.best_genome == unraced.best_genome


@pytest.mark.parametrize("calls", [9, 27])  # in restart 1 before the race; in a survivor after
def test_a_raced_run_stopped_anywhere_resumes_to_the_whole_run(tmp_path, calls):
    # each generation one evaluation and one validation call: 6 a restart to the race,
    # 4 more a survivor after it, then the final choice (call 33)
    evolve(CONFIG, tmp_path / "whole", log=None, backend=SerialBackend())
    with pytest.raises(EvaluationError):
        evolve(CONFIG, tmp_path / "cut", log=None, backend=DiesAtGeneration(calls))
    evolve(None, tmp_path / "cut", resume=True, log=None, backend=SerialBackend())
    for name in ("best.json", "restarts.csv", "logbook.csv"):
        whole = (tmp_path / "whole" / name).read_text()
        cut = (tmp_path / "cut" / name).read_text()
        if name == "best.json":
            whole, cut = (json.loads(t) for t in (whole, cut))
            for d in (whole, cut):
                d.pop("elapsed_s")
        assert cut == whole, name


@pytest.mark.parametrize("change", [
    {"race_at": 4},  # not before the last generation
    {"race_at": -1},
    {"race_keep": 4},  # as many as there are restarts
    {"race_keep": 0},
    {"race_at": True},
])
def test_bad_races_are_refused_by_name(change):
    with pytest.raises(ConfigError, match=next(iter(change))):
        replace(CONFIG, **change).check()
