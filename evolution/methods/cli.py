"""``python -m evolution.methods``: train one method of the comparison (docs/methods.md).

    python -m evolution.methods --method cmaes --budget 2e8 --seed 0 --out runs/cmaes0

Writes OUT/controller.json (drive it with ``python -m khepsim.run --controller``, compare
it with ``python -m evolution.compare``), OUT/summary.json and the learning curve's
snapshots; ``--resume`` goes on from the state a killed run left in OUT.
"""

from __future__ import annotations

import argparse
import sys

from khepsim.options import (
    MAX_SEED,
    OneLineParser,
    command,
    exit_status,
    float_option,
    int_option,
)

from ..presets import PRESETS
from . import METHODS, MethodError, MethodSettings, train_method
from .base import MAX_BUDGET

COMMAND = "python -m evolution.methods"


def _budget(text: str) -> int:
    """Robot-steps, as an integer or in the form 2e8: a positive whole number."""
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or not (1 <= value <= MAX_BUDGET) or value != int(value):
        raise argparse.ArgumentTypeError(f"expected a whole number of robot-steps from 1 to "
                                         f"{MAX_BUDGET:.0e} (such as 2e8), got {text!r}")
    return int(value)


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog=COMMAND, description="Train a controller by another method than "
                      "the fuzzy GA, on the robust preset's training mazes, for the comparison "
                      "of docs/methods.md.", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--method", required=True, choices=sorted(METHODS),
                   help="cmaes: CMA-ES on a fixed MLP; ga-mlp: the fuzzy GA's DEAP operators on "
                   "that MLP; neat: NEAT; ppo: PPO (the rl extra)")
    p.add_argument("--budget", required=True, type=_budget,
                   help="robot-steps to spend, training and validation (the robust preset "
                   "spends about 5.6e8)")
    p.add_argument("--seed", type=int_option(0, MAX_SEED), default=0, help="the run's seed")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--preset", choices=sorted(PRESETS), default="robust",
                   help="whose training and validation worlds, steps and weights to use")
    p.add_argument("--population", type=int_option(0, 100_000), default=0,
                   help="candidates per round (0: the method's default)")
    p.add_argument("--hidden", type=int_option(1, 1024), default=8,
                   help="hidden units of the CMA-ES network")
    p.add_argument("--wall-s", type=float_option(0, 1e7), default=0.0,
                   help="stop starting rounds after this many seconds (0: no limit)")
    p.add_argument("--resume", action="store_true", help="go on from the state in OUT")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


@command
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    settings = MethodSettings(args.method, args.budget, args.seed, args.preset,
                              args.population, args.hidden, wall_s=args.wall_s)

    def run() -> int:
        train_method(settings, args.out, log=None if args.quiet else sys.stderr,
                     resume=args.resume)
        return 0

    return exit_status(run, MethodError)
