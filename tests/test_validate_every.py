"""Validation in batches (``RunConfig.validate_every``): the run of validating every
generation, only cheaper, and a run killed with candidates waiting resumes to it."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import pytest
from support import ROOT, DiesAtGeneration

from evolution import EvaluationError, RunConfig, evolve
from evolution.checkpoint import Checkpoint
from evolution.config import ConfigError
from evolution.parallel import SerialBackend

CONFIG = RunConfig(worlds=(str(ROOT / "worlds" / "corridor.json"),),
                   validate=("seeds=600-602,cols=3-3,rows=2-2,cell=150-150",), validate_top=3,
                   select_by="validation", population=10, generations=6, steps=150, seed=5,
                   validate_seeds=2)


def _files(folder) -> dict:
    best = json.loads((folder / "best.json").read_text())
    best.pop("elapsed_s")
    best["config"].pop("validate_every")
    return {"best": best, "logbook": (folder / "logbook.csv").read_text()}


class CountsValidation(SerialBackend):
    """A serial backend that counts the robots driven in validation episodes."""

    def __init__(self, validation_steps: int) -> None:
        self.steps, self.robots = validation_steps, 0

    def submit_all(self, fn, tasks):
        self.robots += sum(len(t.genomes) for t in tasks if t.settings.steps == self.steps)
        return super().submit_all(fn, tasks)


@pytest.mark.parametrize("every", [4, 50])  # batches with a short last one; one batch
def test_batches_give_the_run_of_validating_every_generation(tmp_path, every):
    steps = 160  # apart from the training episodes' 150
    plain = replace(CONFIG, validate_steps=steps)
    one = CountsValidation(steps)
    evolve(plain, tmp_path / "one", log=None, backend=one)
    batched = CountsValidation(steps)
    result = evolve(replace(plain, validate_every=every), tmp_path / "k", log=None,
                    backend=batched)
    assert _files(tmp_path / "k") == _files(tmp_path / "one")
    assert result.best.validation is not None
    # each distinct candidate once per batch: never more robots than generation by generation
    assert batched.robots <= one.robots


def test_a_run_killed_with_candidates_waiting_resumes_to_the_whole_run(tmp_path):
    config = replace(CONFIG, validate_every=4)
    evolve(config, tmp_path / "whole", log=None, backend=SerialBackend())
    # two generations evaluated, neither validated yet: the checkpoint holds gen 1's
    with pytest.raises(EvaluationError):
        evolve(config, tmp_path / "cut", log=None, backend=DiesAtGeneration(2))
    saved = Checkpoint.load(tmp_path / "cut")
    assert saved.generation == 1
    assert [r.generation for r in saved.pending_validation] == [0] * 3 + [1] * 3
    rows = list(csv.DictReader((tmp_path / "cut" / "logbook.csv").open()))
    assert [r["val_goal"] for r in rows] == ["", ""]  # filled in once validated
    evolve(None, tmp_path / "cut", resume=True, log=None, backend=SerialBackend())
    assert _files(tmp_path / "cut") == _files(tmp_path / "whole")
    assert Checkpoint.load(tmp_path / "cut").pending_validation == []


def test_a_checkpoints_waiting_candidates_are_checked(tmp_path):
    config = replace(CONFIG, validate_every=4)
    with pytest.raises(EvaluationError):
        evolve(config, tmp_path / "cut", log=None, backend=DiesAtGeneration(2))
    path = tmp_path / "cut" / "checkpoint.json"
    data = json.loads(path.read_text())
    data["pending_validation"][3]["generation"] = 0  # out of order: gen 0 after gen 1
    data["pending_validation"].reverse()
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=r"pending_validation\[\d\]\.generation: expected"):
        Checkpoint.load(tmp_path / "cut")


@pytest.mark.parametrize("value", [0, -1, 10**6, 2.5, True])
def test_a_bad_batch_size_is_refused_by_name(value):
    with pytest.raises(ConfigError, match="validate_every"):
        replace(CONFIG, validate_every=value).check()
