"""Command line: explain what a fuzzy controller does in a world (paper section VI).

    python -m controllers.analyze --world worlds/training.json --controller table2 \
        --out analysis/ [--steps 5000] [--seed 0] [--seeds 10] [--names names.json] \
        [--threshold 0]

Writes into --out: run.png (the whole run), states.{png,dot,json} (states = rule sets,
Fig. 15), substates.{png,dot,json} (rule set and motion, Fig. 18), segments.json and three
figures per segment shown (Fig. 16-24), knockout.{md,json} and report.md, which ties them
together. State names come from --names, or else from NAME_states.json next to the rule
file (the shipped table2 has one). Bad input, and a file of --out that cannot be written
(a full disk, a read-only folder), end in a one-line error naming the option and the file
and exit status 2; Ctrl-C in "interrupted" and exit status 130.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from khepsim import WorldError, kernel, load_world, simulate
from khepsim.atomic import write_text_atomic
from khepsim.options import (
    MAX_SEED,
    MAX_STEPS,
    OneLineParser,
    check_folder,
    command,
    one_line,
    plural,
    printable,
    use_file_backend,
    write_failure,
)

from . import RULESETS_DIR, load_controller, load_rulebase
from .analysis import (
    KINDS,
    Analysis,
    StateModel,
    StateNames,
    StateNamesError,
    find_segments,
    knockout,
    knockout_dicts,
    knockout_markdown,
    report_markdown,
    rules_text,
    state_colours,
)
from .fitness import FitnessWeights, score_episode

MAX_SEEDS = 1000  # knock-out episodes per variant; 10 already gives a stable mean
MAX_FIGURES = 100  # segments drawn per kind: three figures each


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="python -m controllers.analyze",
        description="Run a fuzzy controller in a world and explain its behaviour: states, "
                    "transitions, segments, figures and a rule knock-out.")
    p.add_argument("--world", required=True, help="world JSON file, e.g. worlds/training.json")
    p.add_argument("--controller", required=True,
                   help="shipped rule set (table2, avoider, wall_follower), .rules file, "
                        "genome file, or RUN/pareto.json#N (member N of a run's Pareto front; "
                        "also hall_of_fame.json#N)")
    p.add_argument("--out", required=True, help="output folder (created if missing)")
    p.add_argument("--steps", type=int, default=5000,
                   help=f"control steps of 100 ms, 1 to {MAX_STEPS} (5000)")
    p.add_argument("--seed", type=int, default=0,
                   help="noise seed of the analysed run, a non-negative integer (0)")
    p.add_argument("--seeds", type=int, default=10,
                   help=f"noise seeds per knock-out variant, 0 to skip the knock-out, at most "
                        f"{MAX_SEEDS} (10)")
    p.add_argument("--names", help="JSON file naming states, e.g. {\"2+7\": \"Wall Following\"}")
    p.add_argument("--threshold", type=float, default=0.0,
                   help="a rule takes part in a state when its firing strength exceeds this, "
                        "in [0, 1) (0)")
    p.add_argument("--figures", type=int, default=1,
                   help=f"segments of each kind to draw figures for, 0 to {MAX_FIGURES} (1)")
    p.add_argument("--no-noise", action="store_true", help="sensor and motor noise off")
    return p


def default_names_path(spec: str) -> Path | None:
    """NAME_states.json beside the rule file (or the shipped rule set) if it exists."""
    path = Path(spec)
    if not path.exists() and "/" not in spec:
        path = RULESETS_DIR / f"{spec}.rules"
    candidate = path.with_name(f"{path.stem}_states.json")
    return candidate if candidate.is_file() else None


def _shown_path(path: str | Path | None) -> str | None:
    """The path relative to the working folder when it lies inside it."""
    if path is None:
        return None
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def _slug(kind: str) -> str:
    return kind.replace(" ", "-")


class _Out:
    """The --out folder. ``out / name`` is the path of a file in it, and remembers it as
    the file being written, so that a failed write (a full disk) can be named."""

    def __init__(self, folder: str) -> None:
        self.folder = Path(folder)
        self.current: Path | None = None

    def __truediv__(self, name: str) -> Path:
        self.current = self.folder / name
        return self.current


def run(args) -> int:
    for flag, value, low in (("--steps", args.steps, 1), ("--seeds", args.seeds, 0),
                             ("--figures", args.figures, 0)):
        if value < low:
            raise ValueError(f"{flag} must be at least {low}, got {value}")
    if not 0.0 <= args.threshold < 1.0:
        raise ValueError(f"--threshold must be in [0, 1), got {args.threshold}")
    world = load_world(args.world)
    ctl = load_controller(args.controller)  # with the no_rule a genome file records
    rb = ctl.rulebase
    names_path = args.names or default_names_path(args.controller)
    names = StateNames.load(names_path) if names_path else None
    if names is not None:
        names.check(rb.n_rules)
    out = getattr(args, "out_folder", None) or _Out(args.out)
    out.folder.mkdir(parents=True, exist_ok=True)

    from khepsim.plot import plot_trace

    from .analysis import figures as fig

    kernel.warm_up(log=sys.stderr)  # says so when the first run compiles, for a minute
    trace = simulate(world, ctl, steps=args.steps, seed=args.seed, noise=not args.no_noise)
    firing = ctl.firing_strength(trace.readings).reshape(len(trace.readings), rb.n_rules)
    weights = FitnessWeights()
    ev = score_episode(weights, trace, rb)
    plot_trace(world, trace, out / "run.png")
    models = {}
    for stem, detail in (("states", "rules"), ("substates", "full")):
        m = StateModel.from_trace(firing, trace.commands, names, args.threshold, detail=detail)
        m.to_json(out / f"{stem}.json")
        m.to_dot(out / f"{stem}.dot")
        fig.draw_state_diagram(m, out / f"{stem}.png", title=f"{stem.capitalize()} of "
                               f"{args.controller} in {world.name} ({m.n_steps} steps)")
        models[stem] = m
    coarse, fine = models["states"], models["substates"]
    segments = find_segments(trace)
    write_text_atomic(out / "segments.json", json.dumps([asdict(e) for e in segments], indent=1))
    colours = state_colours([s.label for s in coarse.states])
    figures: dict[int, dict] = {}
    for kind in KINDS:
        chosen = [k for k, e in enumerate(segments) if e.kind == kind][: args.figures]
        for j, k in enumerate(chosen, start=1):
            seg, base = segments[k], f"segment-{_slug(kind)}-{j}"
            rules = fig.relevant_rules(firing, seg)
            sensors = sorted({i for r in rules for i in rb.rules[r - 1].inputs}
                             | set(fig.KIND_SENSORS[kind]))[:5]
            f = {"trajectory": f"{base}-trajectory.png", "signals": f"{base}-signals.png"}
            fig.plot_segment_trajectory(world, trace, seg, out / f["trajectory"],
                                        labels=coarse.labels, colours=colours)
            fig.plot_segment_signals(trace, firing, coarse, seg, out / f["signals"],
                                     sensors=sensors, rules=rules, colours=colours)
            key = fig.key_rule(firing, trace.commands, seg)
            if key is not None:
                f["rule"], f["speed"] = key, f"{base}-speed-rule{key}.png"
                fig.plot_speed_vs_activation(trace, firing, key, seg, out / f["speed"])
            figures[k] = f
    rows = None
    if args.seeds:
        rows = knockout(world, rb, range(args.seed, args.seed + args.seeds), args.steps,
                        noise=not args.no_noise, weights=weights, no_rule=ctl.no_rule)
        write_text_atomic(out / "knockout.md", knockout_markdown(rows))
        write_text_atomic(out / "knockout.json", json.dumps(knockout_dicts(rows), indent=1))
    analysis = Analysis(args.controller, world, rb, trace, ev, coarse, fine, segments, figures,
                        rows, _shown_path(names_path), args.steps, args.seed,
                        not args.no_noise, ctl.no_rule,
                        float((firing <= args.threshold).all(axis=1).mean()))
    write_text_atomic(out / "report.md", report_markdown(analysis))
    goal = f"goal at step {trace.goal_step}" if trace.reached_goal else "goal not reached"
    print(f"{printable(world.name)}: {plural(len(trace.pose), 'step')}, {goal}, "
          f"{plural(len(coarse.states), 'state')}, rules used {rules_text(coarse.rules_used)}, "
          f"{plural(len(segments), 'segment')} -> {printable(str(out.folder / 'report.md'))}")
    return 0


def _check_args(args) -> str | None:
    """What is wrong with the options, as one line naming the option, or None.

    Checked before the run so the message can name the option (loading the world and the
    rule base twice costs milliseconds) and nothing is written for a bad command line.
    """
    for flag, value, low, high in (("--steps", args.steps, 1, MAX_STEPS),
                                   ("--seed", args.seed, 0, MAX_SEED - MAX_SEEDS),
                                   ("--seeds", args.seeds, 0, MAX_SEEDS),
                                   ("--figures", args.figures, 0, MAX_FIGURES)):
        if value < low:
            return f"{flag} must be at least {low}, got {value}"
        if value > high:
            return f"{flag} must be at most {high}, got {value}"
    if not 0.0 <= args.threshold < 1.0:  # NaN fails this too
        return f"--threshold must be in [0, 1), got {args.threshold}"
    try:
        load_world(args.world)
    except (WorldError, ValueError, OSError) as exc:
        return f"--world: {one_line(exc)}"
    try:  # reads only a regular file of bounded size: a FIFO or /dev/zero is refused
        load_rulebase(args.controller)
    except (FileNotFoundError, ValueError, OSError) as exc:
        return f"--controller: {one_line(exc)}"
    if args.names:
        try:  # the same reader the analysis uses: bounded, regular files only
            StateNames.load(args.names)
        except StateNamesError as exc:
            return f"--names: {one_line(exc)}"
    # last, as the folder is made here: nothing is written for bad inputs
    return check_folder("--out", args.out)


@command
def main(argv: list[str] | None = None) -> int:
    """Run the analysis; returns the exit status (0 written, 2 bad input or a failed write)."""
    use_file_backend()  # before matplotlib is imported: MPLBACKEND must not matter
    args = build_parser().parse_args(argv)
    args.out_folder = _Out(args.out)
    try:
        problem = _check_args(args)
        if problem:
            print(f"error: {printable(problem)}", file=sys.stderr)
            return 2
        return run(args)
    except OSError as exc:
        current = args.out_folder.current
        message = (write_failure("--out", args.out, exc, file=current) if current is not None
                   else one_line(exc))
        print(f"error: {message}", file=sys.stderr)
        return 2
    except (WorldError, StateNamesError, ValueError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
