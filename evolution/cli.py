"""Command line of ``python -m evolution.run``: the paper's experiment by default.

The first line a run prints names its folder (a new ``runs/run-YYYYMMDD-HHMMSS`` without
``--out``) or, resumed, where it picks up; Ctrl-C or SIGTERM ends it in one line that
says how to resume it, with exit status 130 (143 for SIGTERM). Every error is one line
naming the option or file, with exit status 2.
"""

from __future__ import annotations

import argparse
import shlex
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

from controllers.fitness import FitnessWeights
from khepsim import RobotFileError, kernel, load_robot
from khepsim.options import OneLineParser, one_line, plural, printable
from khepsim.robotfile import robot_to_dict

from .checkpoint import FILENAME
from .config import ConfigError, RunConfig
from .limits import CROSSOVERS, OBJECTIVES, SELECTIONS
from .parallel import EvaluationError
from .presets import PRESETS, preset
from .progress import RunInterrupted, RunStart
from .runfolder import LOCK_FILE

PAPER = RunConfig()
PAPER_WEIGHTS = FitnessWeights()
#: Options that a resumed run may take: they say how and how long, not what, it runs.
RESUMABLE = {"resume", "generations", "workers", "dask", "quiet"}
#: Options whose dest is the RunConfig field of the same name.
_FIELDS = ("population", "generations", "steps", "cxpb", "mutpb", "mutation", "mut_bits",
           "tournament", "elite", "seed", "no_rule", "worlds_per_generation", "aggregate",
           "jitter_mm", "jitter_deg", "validate", "validate_top", "select_by",
           "collision_ends_episode", "init_toggle_p", "crossover", "cx_indpb", "selection",
           "hall_of_fame", "islands", "migrate_every", "restarts", "restart_min_goal",
           "restart_max_collisions", "race_at", "race_keep", "val_w_collisions",
           "validate_steps", "validate_seeds", "validate_every", "randomize",
           "w_collisions_final")
_WEIGHTS = ("collisions", "distance", "rules", "fuzzy_sets", "checkpoints", "wheel_change",
            "spin")
#: The help of the weights that are not eq. (18)'s (docs/model.md, "The revised fitness").
_WEIGHT_HELP = {
    "wheel_change": "fitness weight of the mean change of the wheel commands per step, "
                    "|dv0| + |dv1| in speed units (a torque proxy; a negative weight "
                    "penalizes jerky driving; default 0: the paper's fitness)",
    "spin": "fitness weight of the mean |v1 - v0| per step in speed units (the turning "
            "rate; default 0: the paper's fitness)",
}
#: The option that sets each RunConfig field whose name an error starts with.
_OPTION_OF = {**{f: "--" + f.replace("_", "-") for f in _FIELDS}, "worlds": "--world",
              "objectives": "--objectives", "noise": "--no-noise", "fix_rules": "--fix-rules",
              "weights": "--w-*"}
COMMAND = "python -m evolution.run"


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows each option's default, but not "(default: None)": the help says what
    leaving such an option out does."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None:
            return action.help
        return super()._get_help_string(action)


def build_parser(probe: bool = False) -> argparse.ArgumentParser:
    """The parser; ``probe=True`` leaves out every default, so that parsing tells which
    options were given (`given_options`)."""
    p = OneLineParser(
        prog=COMMAND,
        description="Evolve a fuzzy controller for the Khepera with the paper's GA "
                    "(Lee & Cho). With no options: the paper's experiment on "
                    "worlds/training.json. --preset robust: the recipe that generalizes "
                    "to unseen mazes (docs/generalization.md); robust-full: its first, "
                    "slower form; robust-randomized: trained under robot differences.",
        formatter_class=_HelpFormatter,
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
    option("--validate-every", type=int, default=PAPER.validate_every, metavar="K",
           help="validate K generations' candidates together, in one batch (the same "
           "results, cheaper; the logbook's validation columns fill in every K generations)")
    option("--val-w-collisions", type=float, default=PAPER.val_w_collisions, metavar="W",
           help="collision weight of the fitness that ranks validation results; none: the "
           "training weight (--w-collisions)")
    option("--w-collisions-final", type=float, default=PAPER.w_collisions_final,
           metavar="W", help="ramp the training collision weight linearly from "
           "--w-collisions in generation 0 to W in the last (not given: no ramp)")
    option("--select-by", choices=["training", "validation"], default=PAPER.select_by,
           help="what picks the run's final controller")
    option("--restarts", type=int, default=PAPER.restarts, metavar="R",
           help="independent runs of the GA (restart k seeded SEED * R + k, in OUT/restart-k); "
           "the final controller is the one best on the validation worlds (needs --validate)")
    option("--islands", type=int, default=PAPER.islands, metavar="I",
           help="split the population into I demes bred apart (an island model; 1: one)")
    option("--migrate-every", type=int, default=PAPER.migrate_every, metavar="M",
           help="every M generations each deme's best replaces the next deme's worst (0: never)")
    option("--restart-min-goal", type=float, default=PAPER.restart_min_goal, metavar="G",
           help="with --restart-max-collisions: the least validation goal share of the target")
    option("--restart-max-collisions", type=float, default=PAPER.restart_max_collisions,
           metavar="C", help="restarts whose final controller meets the target (goal share "
           "at least --restart-min-goal, at most C collision steps per validation episode) "
           "rank above the others (not given: goal share first)")
    option("--race-at", type=int, default=PAPER.race_at, metavar="G",
           help="race the restarts: after generation G only the --race-keep best by "
           "validation go on (0: no race)")
    option("--race-keep", type=int, default=PAPER.race_keep, metavar="K",
           help="how many restarts go on after --race-at")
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
    option("--robot", metavar="FILE", default=None,
           help="a robot file or a shipped robot's name (nominal, worn): how the simulated "
           "Khepera differs from the model (docs/model.md, 'Robot differences'); default: "
           "the model")
    option("--randomize", metavar="SPEC", default=PAPER.randomize,
           help="train under randomization: each generation drives, in each training world, "
           "a robot drawn from these ranges, e.g. 'realistic' or "
           "'ir_noise=1-3,latency=0-2' (kinds: docs/robustness.md)")
    option("--workers", type=int, default=None,
           help="local worker processes (default: one per core; 1: no subprocesses); more "
           "than a generation can use, or than 4 per core, are capped")
    option("--dask", metavar="ADDRESS", default=None,
           help="evaluate on a Dask cluster, e.g. tcp://scheduler:8786")
    option("--out", default=None, metavar="FOLDER",
           help="the run's folder, new or empty (default: a new folder "
           "runs/run-YYYYMMDD-HHMMSS)")
    option("--resume", metavar="FOLDER", default=None,
           help="continue the run whose checkpoint is in FOLDER, with its own settings")
    for name in _WEIGHTS:
        option(f"--w-{name.replace('_', '-')}", type=float, default=getattr(PAPER_WEIGHTS, name),
               help=_WEIGHT_HELP.get(name, f"fitness weight of {name.replace('_', ' ')} "
                                           f"(eq. 18)"))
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
    if "robot" in given:
        try:
            changes["robot"] = robot_to_dict(load_robot(args.robot))
        except RobotFileError as exc:
            raise ConfigError(f"--robot: {exc}") from None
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
    if not args.resume:
        raise ConfigError("--resume: expected the folder of a run, got an empty string")
    if "out" in given and (not args.out
                           or Path(args.out).resolve() != Path(args.resume).resolve()):
        raise ConfigError(f"--out: a resumed run writes to its own folder {args.resume}; "
                          f"drop --out")


def _named(message: str) -> str:
    """An error as the command line says it: ``out:`` as ``--out:``, and a setting's
    name followed by the option that sets it (``jitter_mm (--jitter-mm): ...``)."""
    head, sep, rest = message.partition(":")
    if not sep:
        return message
    if head in ("out", "resume"):
        return f"--{head}:{rest}"
    if head in _OPTION_OF:
        return f"{head} ({_OPTION_OF[head]}):{rest}"
    return message


def _error(text: str) -> int:
    print(f"error: {printable(text)}", file=sys.stderr)
    return 2


@contextmanager
def _stopped_by_sigterm(received: list[int]) -> Iterator[None]:
    """SIGTERM ends the run as Ctrl-C does (its checkpoint intact, its workers ended);
    the signals received are appended to ``received``."""

    def stop(signum, frame):
        received.append(signum)
        raise KeyboardInterrupt

    try:
        before = signal.signal(signal.SIGTERM, stop)
    except ValueError:  # not the main thread: leave SIGTERM as it is
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)


def _announce(start: RunStart, started: list[RunStart]) -> None:
    """The run's first line, once its folder is held; then the kernel's warm-up."""
    started.append(start)
    folder = shlex.quote(str(start.out))
    hint = "" if start.resumed else f" (resume with --resume {folder})"
    print(printable(f"evolution.run: {start.describe()}{hint}"), flush=True)
    # The step kernel and the fuzzy inference compile once here (with a notice if numba's
    # cache is cold) before the workers start, which then load them from the cache; it
    # runs before the ETA's clock starts.
    kernel.warm_up(sys.stderr)


def _interrupted(exc: KeyboardInterrupt, started: list[RunStart], received: list[int],
                 resume_argv: list[str]) -> int:
    """One line: where the run stopped and the command that resumes it; 128 + signal."""
    code = 128 + (received[-1] if received else signal.SIGINT)
    where = exc.where if isinstance(exc, RunInterrupted) else None
    out = where.out if where else (started[-1].out if started else None)
    if out is None:
        print("interrupted before the run started; nothing was written", file=sys.stderr)
        return code
    what = where.describe() if where else "interrupted"
    command = f"{COMMAND} {shlex.join(['--resume', str(out), *resume_argv])}"
    print(printable(f"{what}; resume with: {command}"), file=sys.stderr, flush=True)
    return code


def _summary(result) -> str:
    ev = result.best_evaluation
    goal = (f"first reached in generation {result.first_goal_generation}"
            if result.first_goal_generation is not None else "never reached")
    val = result.best.validation
    validated = (f"; validation: goal in {val.goal_share:.0%} of validation worlds, "
                 f"{val.collisions:.1f} collision steps per episode" if val else "")
    return (f"best fitness {ev.fitness:.1f} (generation {result.best_generation}): "
            f"{plural(ev.rules, 'rule')}, {plural(ev.checkpoints, 'checkpoint')}, "
            f"{plural(ev.collisions, 'collision step')}; goal {goal}{validated}; "
            f"{result.elapsed_s:.0f} s -> {result.out}")


def _config_for(args: argparse.Namespace, given: set[str]) -> RunConfig | None:
    """The settings to run with: the options' (a new run), or None (a resumed run as it
    was started) or the saved ones extended by --generations."""
    from .runfolder import saved_config

    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers: expected at least 1")
    if args.resume is None:  # an empty --out is refused by runfolder.out_path
        return config_from_args(args, given)
    _check_resume(args, given)
    if "generations" not in given:
        return None
    return replace(saved_config(Path(args.resume)), generations=args.generations)


def main(argv: list[str] | None = None) -> int:
    """``python -m evolution.run``: 0 done, 2 bad input or a failed write, 130 (143)
    stopped by Ctrl-C (SIGTERM); argparse's usage errors exit with 2 as SystemExit."""
    from .launch import evolve

    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    given = given_options(argv)
    started: list[RunStart] = []
    received: list[int] = []
    # an extension interrupted before its first generation was saved needs its option again
    extend = (["--generations", str(args.generations)]
              if args.resume is not None and "generations" in given else [])
    try:
        with _stopped_by_sigterm(received):
            config = _config_for(args, given)
            result = evolve(config, args.resume or args.out, workers=args.workers,
                            dask=args.dask, resume=args.resume is not None,
                            log=None if args.quiet else sys.stdout,
                            on_start=lambda start: _announce(start, started))
    except KeyboardInterrupt as exc:
        return _interrupted(exc, started, received, extend)
    except ConfigError as exc:
        return _error(_named(one_line(exc)))
    except EvaluationError as exc:
        return _error(one_line(exc) + _resume_hint(started))
    except OSError as exc:  # a full disk, a folder that cannot be written: the checkpoint
        return _error(_write_failed(exc) + _resume_hint(started))  # is atomic, so intact
    print(_summary(result))
    return 0


def _write_failed(exc: OSError) -> str:
    """A failed write as one line naming the file (`khepsim.atomic` names the target)."""
    reason = exc.strerror or one_line(exc)
    return reason if exc.filename is None else f"cannot write {exc.filename}: {reason}"


def _resume_hint(started: list[RunStart]) -> str:
    """How to go on after a failure: resume from the last checkpoint, if one was saved;
    a new run's folder that holds nothing but its lock file is removed."""
    if not started:
        return ""
    out = started[-1].out
    if (out / FILENAME).exists() or any(out.glob(f"restart-*/{FILENAME}")):
        return f"; the last checkpoint is intact: resume with --resume {shlex.quote(str(out))}"
    if not started[-1].resumed and {p.name for p in out.iterdir()} <= {LOCK_FILE}:
        (out / LOCK_FILE).unlink(missing_ok=True)
        out.rmdir()
        return f"; nothing was saved, and the new folder {out} is removed"
    return "; no checkpoint was saved yet"
