"""Command line of ``python -m evolution.run``: the paper's experiment by default."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from controllers.fitness import FitnessWeights

from .config import CROSSOVERS, OBJECTIVES, PRESETS, SELECTIONS, ConfigError, RunConfig, preset
from .parallel import EvaluationError

PAPER = RunConfig()
PAPER_WEIGHTS = FitnessWeights()
#: Options that a resumed run may take: they say how and how long, not what, it runs.
RESUMABLE = {"resume", "generations", "workers", "dask", "quiet"}
#: Options whose dest is the RunConfig field of the same name.
_FIELDS = ("population", "generations", "steps", "cxpb", "mutpb", "mutation", "mut_bits",
           "tournament", "elite", "seed", "no_rule", "worlds_per_generation", "aggregate",
           "jitter_mm", "jitter_deg", "validate", "validate_top", "select_by",
           "collision_ends_episode", "init_toggle_p", "crossover", "cx_indpb", "selection",
           "hall_of_fame", "restarts", "val_w_collisions", "validate_steps", "validate_seeds")
_WEIGHTS = ("collisions", "distance", "rules", "fuzzy_sets", "checkpoints")


def build_parser(probe: bool = False) -> argparse.ArgumentParser:
    """The parser; ``probe=True`` leaves out every default, so that parsing tells which
    options were given (`given_options`)."""
    p = argparse.ArgumentParser(
        prog="python -m evolution.run",
        description="Evolve a fuzzy controller for the Khepera with the paper's GA "
                    "(Lee & Cho). With no options: the paper's experiment on "
                    "worlds/training.json. --preset robust: the recipe that generalizes "
                    "to unseen mazes (docs/generalization.md).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )

    def option(*names: str, **kwargs) -> None:
        if probe:
            kwargs["default"] = argparse.SUPPRESS
        p.add_argument(*names, **kwargs)

    option("--preset", choices=sorted(PRESETS), default="paper",
           help="a bundle of settings; options given explicitly override it")
    option("--world", nargs="+", default=list(PAPER.worlds), metavar="WORLD",
           help="training worlds: world files, shipped world names or maze suites")
    option("--suite", action="append", default=[], metavar="NAME_OR_SPEC",
           help="a generated-maze suite to train in (a name such as 'train', or a spec such as "
           "'seeds=0-9,cols=3-5,rows=3-4,cell=120-260'); repeatable; replaces the default "
           "world unless --world is given too")
    option("--worlds-per-generation", type=int, default=PAPER.worlds_per_generation, metavar="K",
           help="evaluate in K training worlds drawn anew each generation (0: all)")
    option("--aggregate", choices=["mean", "min"], default=PAPER.aggregate,
           help="how an individual's per-world fitness values combine")
    option("--jitter-mm", type=float, default=PAPER.jitter_mm,
           help="move each world's start by up to this many mm per generation")
    option("--jitter-deg", type=float, default=PAPER.jitter_deg,
           help="turn each world's start by up to this many degrees per generation")
    option("--validate", nargs="+", default=list(PAPER.validate), metavar="WORLD",
           help="validation worlds or suites: each generation's best are driven there, "
           "never trained on (keep them apart from the worlds you report on)")
    option("--validate-top", type=int, default=PAPER.validate_top, metavar="K",
           help="how many of each generation's best are validated")
    option("--validate-steps", type=int, default=PAPER.validate_steps, metavar="N",
           help="control steps of a validation episode (0: --steps)")
    option("--validate-seeds", type=int, default=PAPER.validate_seeds, metavar="S",
           help="noise seeds per validation world: each is driven S times")
    option("--val-w-collisions", type=float, default=PAPER.val_w_collisions, metavar="W",
           help="collision weight of the fitness that ranks validation results; none: the "
           "training weight (--w-collisions)")
    option("--select-by", choices=["training", "validation"], default=PAPER.select_by,
           help="what picks the run's final controller")
    option("--restarts", type=int, default=PAPER.restarts, metavar="R",
           help="independent runs of the GA (restart k seeded SEED * R + k, in OUT/restart-k); "
           "the final controller is the one best on the validation worlds (needs --validate)")
    option("--collision-ends-episode", action="store_true",
           help="a training episode ends when the robot first touches a wall")
    option("--fix-rules", metavar="FILE", default=None,
           help="keep the rules of this rule-set file and evolve only the 60 membership-function "
           "bits")
    option("--init-toggle-p", type=float, default=PAPER.init_toggle_p,
           help="chance that an input takes part in a random first-generation rule (0.5: "
           "uniform random genomes)")
    option("--population", type=int, default=PAPER.population, help="individuals per generation")
    option("--generations", type=int, default=PAPER.generations,
           help="generations after the random one (with --resume: in all, to extend the run)")
    option("--steps", type=int, default=PAPER.steps,
           help="control steps of 100 ms per evaluation, in each world")
    option("--cxpb", type=float, default=PAPER.cxpb,
           help="crossover probability of a pair of parents")
    option("--mutpb", type=float, default=PAPER.mutpb, help="mutation probability (see --mutation)")
    option("--mutation", choices=["per-bit", "per-individual"], default=PAPER.mutation,
           help="how to read --mutpb: every bit's chance to flip, or the chance an offspring is "
           "mutated (then each bit flips with probability --mut-bits/350)")
    option("--mut-bits", type=float, default=PAPER.mut_bits,
           help="expected bits flipped in a mutated offspring (per-individual reading)")
    option("--crossover", choices=CROSSOVERS, default=PAPER.crossover,
           help="crossover of a pair of parents (DEAP's cxTwoPoint, cxOnePoint, cxUniform)")
    option("--cx-indpb", type=float, default=PAPER.cx_indpb,
           help="uniform crossover: each bit's chance to be swapped")
    option("--selection", choices=SELECTIONS, default=PAPER.selection,
           help="parent selection: tournament (of --tournament), roulette (on fitness minus the "
           "worst), best (truncation), random, nsga2 (multi-objective; the default with "
           "--objectives)")
    option("--tournament", type=int, default=PAPER.tournament,
           help="tournament size of the selection")
    option("--objectives", nargs="+", choices=list(OBJECTIVES), default=list(PAPER.objectives),
           metavar="TERM",
           help="evolve with NSGA-II on two or more terms of eq. (18) instead of their weighted "
           f"sum ({', '.join(OBJECTIVES)}); writes pareto.json, pareto.md, pareto.png")
    option("--hall-of-fame", type=int, default=PAPER.hall_of_fame, metavar="K",
           help="keep the best K distinct controllers (eq. 18) in hall_of_fame.json (0: none)")
    option("--elite", type=int, default=PAPER.elite, help="best individuals kept unchanged")
    option("--seed", type=int, default=PAPER.seed, help="seeds the GA and all evaluation noise")
    option("--no-noise", action="store_true", help="evaluate without sensor and motor noise")
    option("--no-rule", choices=["zero", "hold"], default=PAPER.no_rule,
           help="wheel commands at a step where no rule fires: 0, or the last command")
    option("--workers", type=int, default=None,
           help="local worker processes (default: one per core; 1: no subprocesses)")
    option("--dask", metavar="ADDRESS", default=None,
           help="evaluate on a Dask cluster, e.g. tcp://scheduler:8786")
    option("--out", default="runs/latest", help="output folder")
    option("--resume", metavar="FOLDER", default=None,
           help="continue the run whose checkpoint is in FOLDER, with its own settings")
    for name in _WEIGHTS:
        option(f"--w-{name.replace('_', '-')}", type=float, default=getattr(PAPER_WEIGHTS, name),
               help=f"fitness weight of {name.replace('_', ' ')} (eq. 18)")
    option("--distinct-sets", action="store_true",
           help="count distinct (input, term) pairs as the fuzzy-set term")
    option("--quiet", action="store_true", help="no per-generation lines")
    return p


def given_options(argv: list[str]) -> set[str]:
    """The dests of the options ``argv`` states explicitly (whatever their value)."""
    return set(vars(build_parser(probe=True).parse_args(argv)))


def config_from_args(args: argparse.Namespace, given: set[str]) -> RunConfig:
    """The run's settings: the preset, then every option given explicitly."""
    base = preset(args.preset)
    changes = {f: getattr(args, f) for f in _FIELDS if f in given}
    if "validate" in changes:
        changes["validate"] = tuple(changes["validate"])
    if "objectives" in given:
        changes["objectives"] = tuple(args.objectives)
        if "selection" not in given:  # several objectives: NSGA-II unless told otherwise
            changes["selection"] = "nsga2"
    if "world" in given or args.suite:
        changes["worlds"] = tuple((args.world if "world" in given else []) + args.suite)
    if "no_noise" in given:
        changes["noise"] = False
    if "fix_rules" in given:
        changes["fix_rules"] = _fixed_rules(args.fix_rules)
    weights = {n: getattr(args, f"w_{n}") for n in _WEIGHTS if f"w_{n}" in given}
    if "distinct_sets" in given:
        weights["distinct_sets"] = True
    if weights:
        try:
            changes["weights"] = replace(base.weights, **weights)
        except ValueError as exc:
            raise ConfigError(f"--w-*: {exc}") from None
    return replace(base, **changes)


def _fixed_rules(path: str) -> str:
    from controllers import RuleSyntaxError, load_rulebase
    from khepsim.options import one_line

    from .ga import rule_bits

    try:
        return rule_bits(load_rulebase(path))
    except (RuleSyntaxError, ValueError, OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"--fix-rules: {one_line(exc)}") from None


def _check_resume(args: argparse.Namespace, given: set[str]) -> None:
    extra = sorted(given - RESUMABLE - {"out"})
    if extra:
        option = "--" + extra[0].replace("_", "-")
        raise ConfigError(f"{option}: a resumed run keeps the settings it was started with; "
                          f"drop the option, or start a new run with another --out")
    if "out" in given and Path(args.out).resolve() != Path(args.resume).resolve():
        raise ConfigError(f"--out: a resumed run writes to its own folder {args.resume}; "
                          f"drop --out")


def main(argv: list[str] | None = None) -> int:
    from .restarts import saved_config
    from .runner import evolve

    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    given = given_options(argv)
    try:
        if args.workers is not None and args.workers < 1:
            raise ConfigError("--workers: expected at least 1")
        if args.resume is not None:
            _check_resume(args, given)
            config = None
            if "generations" in given:
                config = replace(saved_config(Path(args.resume)), generations=args.generations)
        else:
            config = config_from_args(args, given)
        out = args.resume or args.out
        result = evolve(config, out, workers=args.workers, dask=args.dask,
                        resume=args.resume is not None, log=None if args.quiet else sys.stdout)
    except (ConfigError, EvaluationError) as exc:
        from khepsim.options import one_line

        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2
    ev = result.best_evaluation
    goal = (f"first reached in generation {result.first_goal_generation}"
            if result.first_goal_generation is not None else "never reached")
    val = result.best.get("validation")
    validated = (f"; validation: goal in {val['goal_share']:.0%} of validation worlds, "
                 f"{val['collisions']:.1f} collision steps per episode" if val else "")
    print(f"best fitness {ev.fitness:.1f} (generation {result.best_generation}): "
          f"{ev.rules} rules, {ev.checkpoints} checkpoints, {ev.collisions} collision steps; "
          f"goal {goal}{validated}; {result.elapsed_s:.0f} s -> {result.out}")
    return 0
