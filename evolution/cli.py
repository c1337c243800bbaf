"""Command line of ``python -m evolution.run``: the paper's experiment by default."""

from __future__ import annotations

import argparse
import sys

from controllers.fitness import FitnessWeights

from .config import ConfigError, RunConfig
from .parallel import EvaluationError

D = RunConfig()
W = FitnessWeights()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m evolution.run",
        description="Evolve a fuzzy controller for the Khepera with the paper's GA "
                    "(Lee & Cho). With no options: the paper's experiment on "
                    "worlds/training.json.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    a = p.add_argument
    a("--world", default=D.world, help="world JSON file to evolve in")
    a("--population", type=int, default=D.population, help="individuals per generation")
    a("--generations", type=int, default=D.generations,
      help="generations after the random one (with --resume: in all)")
    a("--steps", type=int, default=D.steps, help="control steps of 100 ms per evaluation")
    a("--cxpb", type=float, default=D.cxpb, help="crossover probability of a pair of parents")
    a("--mutpb", type=float, default=D.mutpb, help="mutation probability (see --mutation)")
    a("--mutation", choices=["per-bit", "per-individual"], default=D.mutation,
      help="how to read --mutpb: every bit's chance to flip, or the chance an offspring is "
           "mutated (then each bit flips with probability --mut-bits/350)")
    a("--mut-bits", type=float, default=D.mut_bits,
      help="expected bits flipped in a mutated offspring (per-individual reading)")
    a("--tournament", type=int, default=D.tournament, help="tournament size of the selection")
    a("--elite", type=int, default=D.elite, help="best individuals kept unchanged")
    a("--seed", type=int, default=D.seed, help="seeds the GA and all evaluation noise")
    a("--no-noise", action="store_true", help="evaluate without sensor and motor noise")
    a("--no-rule", choices=["zero", "hold"], default=D.no_rule,
      help="wheel commands at a step where no rule fires: 0, or the last command")
    a("--workers", type=int, default=None,
      help="local worker processes (default: one per core; 1: no subprocesses)")
    a("--dask", metavar="ADDRESS", default=None,
      help="evaluate on a Dask cluster, e.g. tcp://scheduler:8786")
    a("--out", default="runs/latest", help="output folder")
    a("--resume", metavar="FOLDER", default=None,
      help="continue the run whose checkpoint is in FOLDER")
    for name in ("collisions", "distance", "rules", "fuzzy_sets", "checkpoints"):
        a(f"--w-{name.replace('_', '-')}", type=float, default=getattr(W, name),
          help=f"fitness weight of {name.replace('_', ' ')} (eq. 18)")
    a("--distinct-sets", action="store_true",
      help="count distinct (input, term) pairs as the fuzzy-set term")
    a("--quiet", action="store_true", help="no per-generation lines")
    return p


def config_from_args(args: argparse.Namespace) -> RunConfig:
    weights = FitnessWeights(args.w_collisions, args.w_distance, args.w_rules,
                             args.w_fuzzy_sets, args.w_checkpoints, args.distinct_sets)
    return RunConfig(world=args.world, population=args.population,
                     generations=args.generations, steps=args.steps, cxpb=args.cxpb,
                     mutpb=args.mutpb, mutation=args.mutation, mut_bits=args.mut_bits,
                     tournament=args.tournament, elite=args.elite, seed=args.seed,
                     noise=not args.no_noise, no_rule=args.no_rule, weights=weights)


def main(argv: list[str] | None = None) -> int:
    from .runner import run

    args = build_parser().parse_args(argv)
    if args.workers is not None and args.workers < 1:
        print("error: --workers: expected at least 1", file=sys.stderr)
        return 2
    out = args.resume or args.out
    try:
        result = run(config_from_args(args), out, workers=args.workers, dask=args.dask,
                     resume=args.resume is not None, log=None if args.quiet else sys.stdout)
    except (ConfigError, EvaluationError, FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    ev = result.best_evaluation
    goal = (f"first reached in generation {result.first_goal_generation}"
            if result.first_goal_generation is not None else "never reached")
    print(f"best fitness {ev.fitness:.1f} (generation {result.best_generation}): "
          f"{ev.rules} rules, {ev.checkpoints} checkpoints, {ev.collisions} collision steps; "
          f"goal {goal}; {result.elapsed_s:.0f} s -> {result.out}")
    return 0
