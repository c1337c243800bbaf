"""Command line: explain what a fuzzy controller does in a world (paper section VI).

    python -m controllers.analyze --world worlds/training.json --controller table2 \
        --out analysis/ [--steps 5000] [--seed 0] [--seeds 10] [--names names.json] \
        [--threshold 0]

Writes into --out: run.png (the whole run), states.{png,dot,json} (states = rule sets,
Fig. 15), substates.{png,dot,json} (rule set and motion, Fig. 18), episodes.json and three
figures per episode shown (Fig. 16-24), knockout.{md,json} and report.md, which ties them
together. State names come from --names, or else from NAME_states.json next to the rule
file (the shipped table2 has one). Bad input: a one-line error and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from khepsim import WorldError, load_world, simulate
from khepsim.options import MAX_SEED, MAX_STEPS, OneLineParser, one_line

from . import RULESETS_DIR, load_controller, load_rulebase
from .behaviour import StateModel, StateNames, StateNamesError, rules_text, state_colours
from .episodes import KINDS, Episode, find_episodes
from .fitness import FitnessWeights, score_episode
from .knockout import KnockoutRow, knockout, knockout_dicts, knockout_markdown

MAX_SEEDS = 1000  # knock-out episodes per variant; 10 already gives a stable mean
MAX_FIGURES = 100  # episodes drawn per kind: three figures each


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="python -m controllers.analyze",
        description="Run a fuzzy controller in a world and explain its behaviour: states, "
                    "transitions, episodes, figures and a rule knock-out.")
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
                   help=f"episodes of each kind to draw figures for, 0 to {MAX_FIGURES} (1)")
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


def _n(count: int, noun: str) -> str:
    return f"{count} {noun}{'s' * (count != 1)}"


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def _slug(kind: str) -> str:
    return kind.replace(" ", "-")


def _state_table(model: StateModel, limit: int = 12) -> list[str]:
    lines = ["| state | time share | steps | visits | mean dwell (steps) | longest visit |",
             "|---|---|---|---|---|---|"]
    for s in model.states[:limit]:
        lines.append(f"| {s.label} | {_pct(s.share)} | {s.steps} | {s.visits} "
                     f"| {s.mean_dwell:.1f} | {s.max_dwell} |")
    if len(model.states) > limit:
        rest = sum(s.steps for s in model.states[limit:])
        lines.append(f"| ({len(model.states) - limit} more) | {_pct(rest / model.n_steps)} "
                     f"| {rest} | | | |")
    return lines


def _episode_states(model: StateModel, ep: Episode) -> str:
    labels = model.labels[ep.start:ep.end + 1]
    counts = {lab: labels.count(lab) for lab in dict.fromkeys(labels)}
    top = sorted(counts.items(), key=lambda kv: -kv[1])[:4]
    return ", ".join(f"{lab} {_pct(c / len(labels))}" for lab, c in top)


def _knockout_prose(rows: list[KnockoutRow], world_name: str) -> list[str]:
    full = rows[0]
    essential, helpful, harmful, idle = [], [], [], []
    for r in rows[1:]:
        d_goal = r.goal_share - full.goal_share
        d_cp = r.checkpoints_mean - full.checkpoints_mean
        if d_goal <= -0.2 or d_cp <= -1.0:
            essential.append(r)
        elif d_goal < 0 or d_cp < -0.2:
            helpful.append(r)
        elif d_goal >= 0.2 or d_cp >= 1.0:
            harmful.append(r)
        else:
            idle.append(r)
    out = [f"With all rules the robot passes {full.checkpoints_mean:.1f} checkpoints on "
           f"average and reaches the goal in {_pct(full.goal_share)} of {full.seeds} runs "
           f"(fitness {full.fitness_mean:.0f} ± {full.fitness_std:.0f})."]

    def names(rs):
        return ", ".join(str(r.knocked_out) for r in rs)

    if essential:
        out.append(f"Rules essential for progress in {world_name}: {names(essential)} — "
                   "without any one of them the robot passes at least one checkpoint fewer "
                   "on average or reaches the goal in 20 points fewer of the runs ("
                   + "; ".join(f"without rule {r.knocked_out}: {r.checkpoints_mean:.1f} "
                               f"checkpoints, goal {_pct(r.goal_share)}" for r in essential)
                   + ").")
    if helpful:
        out.append(f"Rules that help a little: {names(helpful)}.")
    if harmful:
        out.append(f"Rules whose removal *improves* progress: {names(harmful)}.")
    if idle:
        out.append(f"Rules that make no difference to progress here: {names(idle)}; removing "
                   "one only saves its eq. (18) penalty (100 per rule, 10 per condition).")
    walls = [r for r in rows[1:] if r.collisions_mean - full.collisions_mean >= 5]
    if walls:
        out.append("Removing " + "; ".join(
            f"rule {r.knocked_out} raises the collision steps from "
            f"{full.collisions_mean:.1f} to {r.collisions_mean:.1f}" for r in walls) + ".")
    slow = [r for r in rows[1:] if full.goal_step_mean and r.goal_step_mean
            and r.goal_step_mean > 1.1 * full.goal_step_mean]
    if slow:
        out.append("The goal comes later without " + "; ".join(
            f"rule {r.knocked_out} (step {r.goal_step_mean:.0f} instead of "
            f"{full.goal_step_mean:.0f})" for r in slow) + ".")
    return out


def write_report(spec: str, world, rb, trace, ev, coarse: StateModel,
                 fine: StateModel, episodes: list[Episode], figures: dict[int, dict],
                 rows: list[KnockoutRow] | None, names_source: str | None, args,
                 idle_share: float = 0.0) -> str:
    """report.md: prose generated from the numbers, with the tables and figure links."""
    n, R, used = coarse.n_steps, rb.n_rules, coarse.rules_used
    goal = (f"reached the goal at step {trace.goal_step}" if trace.reached_goal
            else f"did not reach the goal in {args.steps} steps")
    P = [f"# Behaviour analysis: `{spec}` in `{world.name}`",
         f"One run, seed {args.seed}, noise {'off' if args.no_noise else 'on'}: the robot "
         f"{goal}, passed {trace.checkpoints} of {world.n_checkpoints} checkpoints, touched a "
         f"wall in {trace.collision_steps} steps and drove {trace.distance_cm:.0f} cm "
         f"(fitness, eq. 18: {ev.fitness:.0f}).", "![the run](run.png)",
         "## Rules", f"```\n{rb}\n```"]
    text = (f"A rule counts as firing when its strength exceeds {coarse.threshold:g}. "
            f"{len(used)} of {R} rules fired"
            + (" on the way to the goal" if trace.reached_goal else " at some step")
            + (f" (rules {', '.join(map(str, used))}): " + "; ".join(
                f"rule {k + 1} in {_pct(s)} of the steps"
                for k, s in enumerate(coarse.rule_share) if s > 0) if used else "") + ".")
    unused = [k for k in range(1, R + 1) if k not in used]
    if unused:
        text += (f" Rule{'s' * (len(unused) > 1)} {', '.join(map(str, unused))} never fired "
                 "and took no part in this run.")
    if idle_share > 0:
        text += (f" In {_pct(idle_share)} of the steps no rule fired, so both wheels got 0 "
                 "(the default, docs/model.md) and the robot stood still.")
    P += [text, "## States",
          "A state is the set of rules firing at a step"
          + (f"; names come from `{names_source}`." if names_source else
             "; no state names were given, so states are labelled by their rules.")
          + f" Consecutive steps in one state form a visit. "
          f"{_n(len(coarse.states), 'state')} occurred in {_n(len(coarse.visits), 'visit')}.",
          "\n".join(_state_table(coarse))]
    text = "Most of the time went to " + "; ".join(
        f"**{s.label}** ({_pct(s.share)} of the steps, {_n(s.visits, 'visit')} of "
        f"{s.mean_dwell:.1f} steps on average, the longest {s.max_dwell})"
        for s in coarse.states[:3]) + "."
    tail = coarse.visits[-1] if coarse.visits else None
    if tail is not None and tail.length >= 0.2 * n and not trace.reached_goal:
        text += (f" The run ends in one visit of **{tail.state}** lasting {tail.length} "
                 f"steps (from step {tail.start}): the robot is stuck there.")
    if coarse.transitions:
        text += " The commonest transitions: " + "; ".join(
            f"{t.source} → {t.target} ({t.count} times, {t.probability:.2f} of the exits "
            f"from {t.source})" for t in coarse.transitions[:4]) + "."
    P += [text, "![states](states.png)",
          "`states.png`: node area = time share, edge width = transitions, edges labelled "
          "count (probability); also `states.dot` (Graphviz) and `states.json`.",
          "### Substates: rules and motion",
          "Adding the motion read off the wheel commands (forward, turn left, turn right, "
          "backward, spin, stop; v0 is the left wheel, v0 > v1 turns right) splits the states "
          f"into {len(fine.states)} substates, as the paper's Fig. 18 splits Corridor Passing "
          "into Turn Left and Turn Right.", "\n".join(_state_table(fine, 10)),
          "![substates](substates.png)", "## Episodes"]
    counts = {k: sum(e.kind == k for e in episodes) for k in KINDS}
    text = ("Found " + ", ".join(_n(counts[k], f"{k} episode") for k in KINDS)
            + " (all in `episodes.json`).")
    missing = [k for k in KINDS if not counts[k]]
    if missing:
        text += (f" No {' or '.join(missing)} episode was found with the default thresholds "
                 "(`controllers.episodes.EpisodeSettings`).")
    P.append(text)
    if episodes:
        P.append("\n".join(f"- {e.describe()}" for e in episodes[:20])
                 + (f"\n- ... and {len(episodes) - 20} more" if len(episodes) > 20 else ""))
    for k, ep in enumerate(episodes):
        if k not in figures:
            continue
        f = figures[k]
        P += [f"### {ep.describe()[0].upper()}{ep.describe()[1:]}",
              f"States during the episode: {_episode_states(coarse, ep)}. Substates: "
              f"{_episode_states(fine, ep)}."
              + (f" Rule {f['rule']}'s activation follows the turning (v0 - v1) most "
                 "closely here; the last figure plots the wheel speeds against it "
                 "(as Fig. 17a / 20a)." if f.get("rule") else ""),
              f"![trajectory]({f['trajectory']})", f"![signals]({f['signals']})"]
        if f.get("speed"):
            P.append(f"![speed]({f['speed']})")
    P.append("## Rule knock-out")
    if rows is None:
        P.append("Skipped (--seeds 0).")
    else:
        P += [f"Each rule was removed in turn and the controller run over {rows[0].seeds} "
              f"noise seeds of up to {args.steps} steps (the same seeds for every "
              "variant). Fitness counts each variant's own rules and conditions.",
              knockout_markdown(rows).rstrip(), " ".join(_knockout_prose(rows, world.name))]
    return "\n\n".join(P) + "\n"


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
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from khepsim.plot import plot_trace

    from . import figures as fig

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
    episodes = find_episodes(trace)
    (out / "episodes.json").write_text(json.dumps([asdict(e) for e in episodes], indent=1))
    colours = state_colours([s.label for s in coarse.states])
    figures: dict[int, dict] = {}
    for kind in KINDS:
        chosen = [k for k, e in enumerate(episodes) if e.kind == kind][: args.figures]
        for j, k in enumerate(chosen, start=1):
            ep, base = episodes[k], f"episode-{_slug(kind)}-{j}"
            rules = fig.relevant_rules(firing, ep)
            sensors = sorted({i for r in rules for i in rb.rules[r - 1].inputs}
                             | set(fig.KIND_SENSORS[kind]))[:5]
            f = {"trajectory": f"{base}-trajectory.png", "signals": f"{base}-signals.png"}
            fig.plot_episode_trajectory(world, trace, ep, out / f["trajectory"],
                                        labels=coarse.labels, colours=colours)
            fig.plot_episode_signals(trace, firing, coarse, ep, out / f["signals"],
                                     sensors=sensors, rules=rules, colours=colours)
            key = fig.key_rule(firing, trace.commands, ep)
            if key is not None:
                f["rule"], f["speed"] = key, f"{base}-speed-rule{key}.png"
                fig.plot_speed_vs_activation(trace, firing, key, ep, out / f["speed"])
            figures[k] = f
    rows = None
    if args.seeds:
        rows = knockout(world, rb, range(args.seed, args.seed + args.seeds), args.steps,
                        noise=not args.no_noise, weights=weights, no_rule=ctl.no_rule)
        (out / "knockout.md").write_text(knockout_markdown(rows), encoding="utf-8")
        (out / "knockout.json").write_text(json.dumps(knockout_dicts(rows), indent=1))
    report = write_report(args.controller, world, rb, trace, ev, coarse, fine, episodes,
                          figures, rows, _shown_path(names_path), args,
                          float((firing <= args.threshold).all(axis=1).mean()))
    (out / "report.md").write_text(report, encoding="utf-8")
    print(f"{world.name}: {len(trace.pose)} steps, "
          f"{'goal at step ' + str(trace.goal_step) if trace.reached_goal else 'goal not reached'}"
          f", {len(coarse.states)} states, rules used {rules_text(coarse.rules_used)}, "
          f"{len(episodes)} episodes -> {out / 'report.md'}")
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
    out = Path(args.out)
    try:
        if out.exists() and not out.is_dir():
            return f"--out {args.out}: expected a folder, got a file"
    except (OSError, ValueError) as exc:  # a name too long, or with a NUL
        return f"--out {args.out}: {getattr(exc, 'strerror', None) or exc}"
    try:
        load_world(args.world)
    except (WorldError, ValueError, OSError) as exc:
        return f"--world: {one_line(exc)}"
    try:
        load_rulebase(args.controller)
    except (FileNotFoundError, ValueError, OSError) as exc:
        return f"--controller: {one_line(exc)}"
    return None


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        problem = _check_args(args)
        if problem:
            print(f"error: {problem}", file=sys.stderr)
            return 2
        return run(args)
    except (WorldError, StateNamesError, FileNotFoundError, ValueError, OSError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
