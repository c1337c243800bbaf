"""Other ways to build a Khepera controller, trained on what the fuzzy GA trains on, for
the comparison the paper asks for (section VII; docs/methods.md).

Public API:
    MethodSettings(method, budget, seed, preset, population, hidden, curve_points)
    train_method(settings, out, log=, resume=) -> Trained   one training run; writes OUT
        (`base`: controller.json, summary.json, the learning curve's snapshots)
    METHODS   "cmaes" (pycma on a fixed MLP), "neat" (neat-python), "ppo"
        (Stable-Baselines3; needs the ``rl`` extra)
    MLPController, NEATController   the trained controllers; `load_method_controller`
        reads their files (the ``khepsim.controllers`` loader, so ``khepsim.run`` and
        ``evolution.compare`` drive them)
    MethodError   a bad setting, one line
Command line: ``python -m evolution.methods --method cmaes --budget 2e8 --seed 0 --out DIR``.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import TextIO

from .base import METHODS, MethodError, MethodRun, MethodSettings, Trained
from .files import load_method_controller
from .mlp import MLPController


def train_method(settings: MethodSettings, out: str | Path, log: TextIO | None = sys.stderr,
                 resume: bool = False) -> Trained:
    """Train one method as ``settings`` says, writing to ``out`` (resume: go on from the
    state saved there)."""
    settings.check()
    module = importlib.import_module(METHODS[settings.method], __name__)
    run = MethodRun(settings, Path(out), log, resume)
    module.train(run)
    return run.finish(module.stack)


def __getattr__(name: str):
    if name == "NEATController":  # numpy only, but kept out of the import of the package
        from .neat_net import NEATController

        return NEATController
    raise AttributeError(name)


__all__ = ["METHODS", "MLPController", "MethodError", "MethodSettings", "NEATController",
           "Trained", "load_method_controller", "train_method"]
