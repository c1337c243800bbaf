"""report.md of a behaviour analysis: prose generated from the numbers, with the tables
and figure links (the command ``python -m controllers.analyze`` writes it)."""

from __future__ import annotations

from dataclasses import dataclass

from khepsim import Trace, World

from ..fitness import Evaluation
from ..rulebase import RuleBase
from .knockout import KnockoutRow, knockout_markdown
from .segments import KINDS, BehaviourSegment
from .state_model import StateModel


@dataclass(frozen=True)
class Analysis:
    """One analysed run and what was found in it.

    ``states`` groups steps by the rules firing (Fig. 15), ``substates`` by rules and
    motion (Fig. 18); ``figures`` maps an index into ``segments`` to the file names drawn
    for it ("trajectory", "signals", and "rule" with "speed" where one rule's activation
    follows the turning); ``knockout`` is None when it was skipped; ``idle_share`` is the
    share of steps in which no rule fired, when the wheels got what ``no_rule`` says.
    """

    spec: str
    world: World
    rulebase: RuleBase
    trace: Trace
    evaluation: Evaluation
    states: StateModel
    substates: StateModel
    segments: list[BehaviourSegment]
    figures: dict[int, dict]
    knockout: list[KnockoutRow] | None
    names_source: str | None
    steps: int
    seed: int
    noise: bool
    no_rule: str = "zero"
    idle_share: float = 0.0


def report_markdown(a: Analysis) -> str:
    """The text of report.md for ``a``."""
    parts = [*_run_section(a), *_states_section(a), *_segments_section(a),
             *_knockout_section(a)]
    return "\n\n".join(parts) + "\n"


def _run_section(a: Analysis) -> list[str]:
    trace, coarse, n_rules = a.trace, a.states, a.rulebase.n_rules
    goal = (f"reached the goal at step {trace.goal_step}" if trace.reached_goal
            else f"did not reach the goal in {a.steps} steps")
    used = coarse.rules_used
    text = (f"A rule counts as firing when its strength exceeds {coarse.threshold:g}. "
            f"{len(used)} of {n_rules} rules fired"
            + (" on the way to the goal" if trace.reached_goal else " at some step")
            + (f" (rules {', '.join(map(str, used))}): " + "; ".join(
                f"rule {k + 1} in {_pct(s)} of the steps"
                for k, s in enumerate(coarse.rule_share) if s > 0) if used else "") + ".")
    unused = [k for k in range(1, n_rules + 1) if k not in used]
    if unused:
        text += (f" Rule{'s' * (len(unused) > 1)} {', '.join(map(str, unused))} never fired "
                 "and took no part in this run.")
    if a.idle_share > 0:
        text += (f" In {_pct(a.idle_share)} of the steps no rule fired, so "
                 + ("both wheels got 0 and the robot stood still." if a.no_rule == "zero"
                    else "each wheel kept its last command (no_rule hold)."))
    return [f"# Behaviour analysis: `{a.spec}` in `{a.world.name}`",
            f"One run, seed {a.seed}, noise {'on' if a.noise else 'off'}: the robot "
            f"{goal}, passed {trace.checkpoints} of {a.world.n_checkpoints} checkpoints, "
            f"touched a wall in {trace.collision_steps} steps and drove "
            f"{trace.distance_cm:.0f} cm (fitness, eq. 18: {a.evaluation.fitness:.0f}).",
            "![the run](run.png)", "## Rules", f"```\n{a.rulebase}\n```", text]


def _states_section(a: Analysis) -> list[str]:
    coarse, fine, trace = a.states, a.substates, a.trace
    intro = ("A state is the set of rules firing at a step"
             + (f"; names come from `{a.names_source}`." if a.names_source else
                "; no state names were given, so states are labelled by their rules.")
             + " Consecutive steps in one state form a visit. "
             f"{_n(len(coarse.states), 'state')} occurred in "
             f"{_n(len(coarse.visits), 'visit')}.")
    text = "Most of the time went to " + "; ".join(
        f"**{s.label}** ({_pct(s.share)} of the steps, {_n(s.visits, 'visit')} of "
        f"{s.mean_dwell:.1f} steps on average, the longest {s.max_dwell})"
        for s in coarse.states[:3]) + "."
    tail = coarse.visits[-1] if coarse.visits else None
    if tail is not None and tail.length >= 0.2 * coarse.n_steps and not trace.reached_goal:
        text += (f" The run ends in one visit of **{tail.state}** lasting {tail.length} "
                 f"steps (from step {tail.start}): the robot is stuck there.")
    if coarse.transitions:
        text += " The commonest transitions: " + "; ".join(
            f"{t.source} → {t.target} ({t.count} times, {t.probability:.2f} of the exits "
            f"from {t.source})" for t in coarse.transitions[:4]) + "."
    return ["## States", intro, "\n".join(_state_table(coarse)), text,
            "![states](states.png)",
            "`states.png`: node area = time share, edge width = transitions, edges labelled "
            "count (probability); also `states.dot` (Graphviz) and `states.json`.",
            "### Substates: rules and motion",
            "Adding the motion read off the wheel commands (forward, turn left, turn right, "
            "backward, spin, stop; v0 is the left wheel, v0 > v1 turns right) splits the "
            f"states into {len(fine.states)} substates, as the paper's Fig. 18 splits "
            "Corridor Passing into Turn Left and Turn Right.",
            "\n".join(_state_table(fine, 10)), "![substates](substates.png)"]


def _segments_section(a: Analysis) -> list[str]:
    segments = a.segments
    counts = {k: sum(e.kind == k for e in segments) for k in KINDS}
    text = ("Found " + ", ".join(_n(counts[k], f"{k} segment") for k in KINDS)
            + " (all in `segments.json`).")
    missing = [k for k in KINDS if not counts[k]]
    if missing:
        text += (f" No {' or '.join(missing)} segment was found with the default thresholds "
                 "(`controllers.analysis.SegmentSettings`).")
    out = ["## Segments", text]
    if segments:
        out.append("\n".join(f"- {e.describe()}" for e in segments[:20])
                   + (f"\n- ... and {len(segments) - 20} more" if len(segments) > 20 else ""))
    for k, seg in enumerate(segments):
        if k not in a.figures:
            continue
        f, title = a.figures[k], seg.describe()
        out += [f"### {title[0].upper()}{title[1:]}",
                f"States during the segment: {_segment_states(a.states, seg)}. Substates: "
                f"{_segment_states(a.substates, seg)}."
                + (f" Rule {f['rule']}'s activation follows the turning (v0 - v1) most "
                   "closely here; the last figure plots the wheel speeds against it "
                   "(as Fig. 17a / 20a)." if f.get("rule") else ""),
                f"![trajectory]({f['trajectory']})", f"![signals]({f['signals']})"]
        if f.get("speed"):
            out.append(f"![speed]({f['speed']})")
    return out


def _knockout_section(a: Analysis) -> list[str]:
    rows = a.knockout
    if rows is None:
        return ["## Rule knock-out", "Skipped (--seeds 0)."]
    return ["## Rule knock-out",
            f"Each rule was removed in turn and the controller run over {rows[0].seeds} "
            f"noise seeds of up to {a.steps} steps (the same seeds for every "
            "variant). Fitness counts each variant's own rules and conditions.",
            knockout_markdown(rows).rstrip(), " ".join(_knockout_prose(rows, a.world.name))]


def _n(count: int, noun: str) -> str:
    return f"{count} {noun}{'s' * (count != 1)}"


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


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


def _segment_states(model: StateModel, seg: BehaviourSegment) -> str:
    labels = model.labels[seg.start:seg.end + 1]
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
