"""Figs. 16-25 of paper section VI for docs/section6.md (``scripts/section6.py``):
corridor passing, turning around, cornering and cornering without rule 7, each as
Markdown lines with its figures.

Each function takes the run (world, rule base, trace, firing strengths (T, R), the state
models with the paper's names, the segments) and the image folder, draws with
``controllers.analysis.figures`` (so importing this module imports matplotlib) and
measures with ``controllers.analysis.section6``.

Public API:
    state_models(ctl, trace, names)    a run's firing strengths and its two state models
    section_corridor, section_narrow_corridor   Figs. 16-18 (and again, both walls in sight)
    section_turn_around                Figs. 19-21
    section_corner                     Figs. 22-25
    section_knockout                   every rule knocked out in turn
    CP, WF, CA (the paper's state names), STEPS, NARROW
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from khepsim import load_world, simulate, simulate_population

from ..engine import FuzzyController, FuzzyPopulation
from . import figures as fig
from . import section6 as ms
from .knockout import drop_rule, knockout, knockout_markdown
from .segments import BehaviourSegment
from .state_model import StateModel, classify_motion, state_colours

__all__ = [
    "CA", "CP", "NARROW", "STEPS", "WF", "section_corner", "section_corridor",
    "section_knockout", "section_narrow_corridor", "section_turn_around", "state_models",
]

CP, WF, CA = "Corridor Passing", "Wall Following", "Collision Avoidance"
STEPS = 5000  # control steps of 100 ms per run, as the paper's evaluations
NARROW = "corridor_narrow"  # a straight corridor with both walls in the side sensors' range


def state_models(ctl, trace, names) -> tuple[np.ndarray, StateModel, StateModel]:
    """A run's firing strengths (T, R) and its state models, by the rules firing and by
    rules and motion."""
    firing = ctl.firing_strength(trace.readings)
    return (firing, StateModel.from_trace(firing, trace.commands, names, detail="rules"),
            StateModel.from_trace(firing, trace.commands, names))


def section_corridor(world, rb, trace, firing, coarse, fine, img: Path, window: int = 97
                     ) -> list[str]:
    """Figs. 16-18: the 97-step window (the paper's steps 1-97) with the most Corridor
    Passing steps, rule 2's activation against the wheel speeds, and the substates."""
    lab = np.asarray(coarse.labels)
    cp = lab == CP
    a = ms.best_window(cp, window)
    b = min(a + window - 1, len(lab) - 1)
    seg = BehaviourSegment("corridor", a, b)
    colours = state_colours([s.label for s in coarse.states])
    fig.plot_segment_trajectory(world, trace, seg, img / "fig16-corridor.png",
                                labels=coarse.labels, colours=colours)
    fig.plot_segment_signals(trace, firing, coarse, seg, img / "fig17-corridor-signals.png",
                             sensors=(0, 4, 5), rules=(2, 7), colours=colours)
    fig.plot_speed_vs_activation(trace, firing, 2, BehaviourSegment("corridor", 0,
                                 len(lab) - 1), img / "fig17a-speed-rule2.png")
    th = ms.rule_thresholds(rb, 2)
    alone = ms.rule_alone_speeds(rb, 2, [0.025, 0.425])
    motion = np.asarray(classify_motion(trace.commands))
    act = firing[:, 1]
    cp_bands = ms.bands(act, motion, cp)
    cp_paper = ms.paper_bands(act[cp])
    wf_bands = ms.bands(act, motion, lab == WF)
    near = {st: ms.mean_speeds_near(act, trace.commands, lab == st, 0.425) for st in (CP, WF)}
    tl, tr = f"{CP} / turn left", f"{CP} / turn right"
    fshares = {s.label: s.share for s in fine.states}
    wf_sh = {m: fshares.get(f"{WF} / {m}", 0.0) for m in ("turn left", "forward", "turn right")}

    def band_text(d):
        return "; ".join(f"{m} {n} steps, {lo:.3f}-{hi:.3f}" for m, (n, lo, hi) in d.items())

    in_win = act[a:b + 1]
    wf_d4 = np.percentile(trace.readings[lab == WF, 4], [25, 75])
    wf_act = np.percentile(act[lab == WF], [25, 75])
    return [
        "## Figs. 16-18: passing through a corridor", "",
        f"Ours: steps {a}-{b} of the run, the {window}-step window (the paper's length) "
        f"with the most {CP} steps.", "",
        *ms.table([
            ("state in the window", f"{CP} (rule 2) from step 1 to 97",
             ms.runs_text(ms.visit_runs(coarse.labels, a, b, 3)) + " ("
             + ms.shares_text(ms.shares(coarse.labels, a, b)) + ")"),
            ("rule 2's activation in the window", "oscillates from 0.025 to 0.425",
             f"{in_win.min():.3f}-{in_win.max():.3f} (d4 {trace.readings[a:b + 1, 4].min():.0f}"
             f"-{trace.readings[a:b + 1, 4].max():.0f})"),
            ("turn left / forward / turn right, by rule 2 alone",
             "left at <= 0.23, forward at 0.23-0.35, right above 0.35",
             f"equal wheels at {th.equal:.4f}; turn right (>= 0.5 units) from "
             f"{th.right:.4f}; turn left only below {th.left:.4f}"),
            ("wheel speeds, rule 2 alone", "left 2, right 5 turning left; left 5, right 4 "
             "at 0.425", f"({alone[0, 0]:.2f}, {alone[0, 1]:.2f}) at 0.025, "
             f"({alone[1, 0]:.2f}, {alone[1, 1]:.2f}) at 0.425 (unrounded)"),
            ("in the run, activation 0.40-0.45", "left 5, right 4 (turn right)",
             "; ".join(f"{state}: " + ("no step" if n is None else
                       f"{n[0]} steps, mean left {n[1]:.2f}, right {n[2]:.2f}")
                       for state, n in near.items())),
            (f"activation by motion in {CP}", "turn left <= 0.35, turn right > 0.35",
             band_text(cp_bands)),
            (f"activation by motion in {WF}", "not given", band_text(wf_bands)),
            ("the paper's bands of it in Corridor Passing", "turn left <= 0.23, forward "
             "0.23-0.35, turn right > 0.35", ms.band_shares_text(cp_paper)
             + f"; {ms.alternations(cp_paper, 'turn left', 'turn right')} left <-> right "
             "alternations"),
            ("Fig. 18: substates of Corridor Passing", "Turn Left and Turn Right toggle",
             f"turn left {ms.pct(fshares.get(tl, 0.0))}, turn right "
             f"{ms.pct(fshares.get(tr, 0.0))} of all steps; "
             f"{ms.alternations(fine.labels, tl, tr)} alternations (forward steps skipped), "
             f"{ms.switches(fine.labels, tl, tr)} of them direct"),
            (f"the same toggling in {WF}", "not described",
             ", ".join(f"{m} {ms.pct(v)}" for m, v in wf_sh.items()) + f"; "
             f"{ms.switches(fine.labels, f'{WF} / turn left', f'{WF} / turn right')} "
             "direct left/right switches"),
        ]), "",
        "![Fig. 16, ours](img/section6/fig16-corridor.png)", "",
        "![Fig. 17, ours](img/section6/fig17-corridor-signals.png)", "",
        "![Fig. 17a, ours: the whole run](img/section6/fig17a-speed-rule2.png)", "",
        "![Fig. 18, ours](img/section6/fig18-substates.png)", "",
        "**Why it differs.** Rule 2's thresholds are the paper's (0.23 and 0.35) because "
        "the output terms were recovered from them (docs/table2.md). But the robot follows "
        f"the right wall: in {WF} half of the steps have d4 in {wf_d4[0]:.0f}-"
        f"{wf_d4[1]:.0f} and rule 2's activation in {wf_act[0]:.2f}-{wf_act[1]:.2f} "
        "(quartiles), where rule 2 alone turns right, "
        "and rule 7 fires too: that is Wall Following, and the left turns that keep it off "
        "the wall come from rule 7 (BH, F) pulling the left wheel back. So the paper's "
        "toggling is there, but in Wall Following; Corridor Passing (rule 7 off) is mostly "
        "where the right wall is out of sight, rule 2 fires high and the robot turns right "
        "to find it. In these 130 mm corridors d0 sees the left wall (which switches rule 7 "
        "off) only within about 30 mm of it (docs/table2.md); in a corridor narrow enough "
        "for both walls, below, Corridor Passing carries the run and toggles.", ""]


def section_narrow_corridor(rb, names, seeds: int, img: Path) -> list[str]:
    """Figs. 16-18 where the paper puts Corridor Passing, "a narrow path surrounded by
    wall on both sides": ``worlds/corridor_narrow.json`` (90 mm wide), noise seeds
    0..seeds-1 pooled, the figures of seed 0."""
    world = load_world(NARROW)
    ctl = FuzzyController(rb)
    traces = simulate_population(world, FuzzyPopulation([rb] * seeds), list(range(seeds)),
                                 STEPS)
    tl, tr = f"{CP} / turn left", f"{CP} / turn right"
    fires, coarse, fine = zip(*(state_models(ctl, t, names) for t in traces), strict=True)
    cp = [np.asarray(m.labels) == CP for m in coarse]
    cp_act = [f[c, 1] for f, c in zip(fires, cp, strict=True)]  # rule 2, CP steps
    act = np.concatenate(cp_act)
    sub = np.concatenate([np.asarray(m.labels) for m in fine])
    cmds = np.concatenate([t.commands for t in traces])
    reads = np.concatenate([t.readings for t in traces])
    band_alt = [ms.alternations(ms.paper_bands(a), "turn left", "turn right") for a in cp_act]
    alt = [ms.alternations(m.labels, tl, tr) for m in fine]
    direct = [ms.switches(m.labels, tl, tr) for m in fine]
    goals = [t.goal_step for t in traces if t.reached_goal]
    cp_share = [float(c.mean()) for c in cp]
    rule7 = float(np.mean([(f[:, 6] > 0).mean() for f in fires]))

    def speeds(label):
        c = cmds[sub == label]
        return f"left {c[:, 0].mean():.2f}, right {c[:, 1].mean():.2f}" if len(c) else "none"

    def seed_range(xs):
        return f"{np.mean(xs):.1f} per run ({min(xs)}-{max(xs)})"

    # the figures show the paper's 97 steps, from step 50 (the entry from the start over)
    n = len(traces[0].readings)
    seg = BehaviourSegment("corridor", min(50, n - 1), min(146, n - 1))
    colours = state_colours([s.label for s in coarse[0].states])
    fig.plot_segment_trajectory(world, traces[0], seg, img / "fig16n-narrow-corridor.png",
                                labels=coarse[0].labels, colours=colours)
    fig.plot_segment_signals(traces[0], fires[0], coarse[0], seg,
                             img / "fig17n-narrow-corridor-signals.png", sensors=(0, 4, 5),
                             rules=(2, 7), colours=colours)
    fig.draw_state_diagram(fine[0], img / "fig18n-narrow-substates.png",
                           title=f"Substates of Table II in {NARROW}")
    p5, p50, p95 = np.percentile(act, [5, 50, 95])
    # without noise: where the robot settles (the corridor runs along x)
    quiet = simulate(world, ctl, STEPS, seed=0, noise=False)
    q_fire = ctl.firing_strength(quiet.readings)[50:, 1]
    q_off = (world.walls[:, :, 1].min() + world.walls[:, :, 1].max()) / 2 - quiet.pose[50:, 1]
    q_turn = np.isin(classify_motion(quiet.commands[50:]), ("turn left", "turn right")).mean()
    med = np.median(reads, axis=0)
    a0 = rb.input_terms[0, 0, 2]  # d0 = VF = tri(0, 0, a0) is 0 from a0 on: rule 7 off
    return [
        "### Figs. 16-18 again, in a corridor with both walls in sight", "",
        f"Ours: `worlds/{NARROW}.json`, a straight corridor "
        f"{np.ptp(world.walls[:, :, 1]):.0f} mm wide (along x), noise "
        f"seeds 0-{seeds - 1} ({STEPS} steps at most; pooled), figures of seed 0, steps "
        f"{seg.start}-{seg.end}.", "",
        *ms.table([
            ("goal", "passes the corridor", f"reached on {len(goals)} of {seeds} seeds"
             + (f", mean step {np.mean(goals):.0f}" if goals else "") + "; "
             f"{np.mean([t.collision_steps for t in traces]):.1f} collision steps"),
            ("state", f"{CP} (rule 2) from step 1 to 97",
             f"{CP} {ms.pct(np.mean(cp_share))} of the steps (lowest seed "
             f"{ms.pct(min(cp_share))}); rule 7 fires in {ms.pct(rule7)}"),
            ("why rule 7 is off", "walls on both sides",
             f"median d0 {med[0]:.0f}, d5 {med[5]:.0f}: d0 is above {a0:.1f}, where "
             "d0 = VF (rule 7's first condition) is 0"),
            ("rule 2's activation", "oscillates from 0.025 to 0.425",
             f"5-95 % of the {CP} steps {p5:.3f}-{p95:.3f}, median {p50:.3f} (d4 median "
             f"{med[4]:.0f})"),
            ("the paper's bands of it", "turn left <= 0.23, forward 0.23-0.35, turn right "
             "> 0.35", ms.band_shares_text(ms.paper_bands(act))
             + f" of the {CP} steps; left <-> right alternations "
             + seed_range(band_alt)),
            ("Fig. 18 by wheel speeds (the analyser: 0.5 units)", "Turn Left and Turn Right "
             "toggle", f"turn left {ms.pct(float((sub == tl).mean()))}, forward "
             f"{ms.pct(float((sub == f'{CP} / forward').mean()))}, turn right "
             f"{ms.pct(float((sub == tr).mean()))} of the steps; alternations "
             f"{seed_range(alt)}, of them direct {seed_range(direct)}"),
            ("noise off (seed 0, from step 50)", "not given (the sensors are noisy)",
             f"the robot settles {q_off.mean():.1f} mm right of the centre line, rule 2 at "
             f"{q_fire.min():.3f}-{q_fire.max():.3f}; turning in {ms.pct(float(q_turn))} of "
             "the steps"),
            ("wheel speeds turning left / right", "left 2, right 5 / left 5, right 4",
             f"{speeds(tl)} / {speeds(tr)} (means, unrounded)"),
        ]), "",
        "![Fig. 16 in the narrow corridor, ours](img/section6/fig16n-narrow-corridor.png)", "",
        "![Fig. 17 in the narrow corridor, ours](img/section6/fig17n-narrow-corridor-signals"
        ".png)", "",
        "![Fig. 18 in the narrow corridor, ours](img/section6/fig18n-narrow-substates.png)",
        "",
        "**Where it differs.** Here Table II does what section VI-A describes: rule 7 is "
        "off because d0 sees the left wall, rule 2 alone steers, its activation swings "
        "about the 0.23 threshold and the robot toggles between turning left and right "
        "while it looks as if it drove straight. Without noise it settles where rule 2 "
        "sits at that threshold and drives straight: the toggling is the noise on d4 "
        "about that balance, as the paper has it (\"the sensor values of d4 oscillate "
        "with wide range\"). Its left turns are gentler than the "
        "paper's (under one speed unit of wheel difference against the paper's three: "
        "rule 2 alone cannot give more with the genome's membership functions, "
        "docs/table2.md), so by the analyser's 0.5-unit threshold most steps are forward "
        "and the toggling mostly passes through them.", ""]


def _window(segments, kind: str, length: int, n_steps: int
            ) -> tuple[BehaviourSegment, BehaviourSegment] | tuple[None, None]:
    """The first segment of ``kind``, and the window the paper shows of one: from 30 steps
    before it, for ``length`` steps (cut at the run's ``n_steps``); Nones if none."""
    first = next((e for e in segments if e.kind == kind), None)
    if first is None:
        return None, None
    a = max(0, first.start - 30)
    return first, BehaviourSegment(kind, a, min(a + length - 1, n_steps - 1), first.turn_deg)


def section_turn_around(world, trace, firing, coarse, segments, img: Path) -> list[str]:
    """Figs. 19-21: the first turn-around segment, shown from 30 steps before it for 100
    steps (the paper's Fig. 20 and 21 span steps 1-100)."""
    seg0, seg = _window(segments, "turn around", 100, len(coarse.labels))
    if seg is None:
        return ["## Figs. 19-21: turning around", "", "No turn-around segment was found.", ""]
    a, b = seg.start, seg.end
    colours = state_colours([s.label for s in coarse.states])
    fig.plot_segment_trajectory(world, trace, seg, img / "fig19-turn-around.png",
                                labels=coarse.labels, colours=colours)
    fig.plot_segment_signals(trace, firing, coarse, seg, img / "fig20-turn-around-signals.png",
                             sensors=(0, 2, 3, 4, 5), rules=(2, 5, 7), colours=colours)
    fig.plot_speed_vs_activation(trace, firing, 5, seg, img / "fig20a-speed-rule5.png")
    c, w = trace.commands[a:b + 1], firing[a:b + 1]
    r5 = w[:, 4] > 0
    front = trace.readings[a:b + 1, 2:4].max(axis=1)
    runs = ms.visit_runs(coarse.labels, a, b, 3)
    return [
        "## Figs. 19-21: turning around", "",
        f"Ours: the turn-around segment of the run ({seg0.describe()}), shown for steps "
        f"{a}-{b}.", "",
        *ms.table([
            ("steps of the turn", "1-61 (Fig. 19)", f"{seg0.start}-{seg0.end}, "
             f"{seg0.turn_deg:+.0f} deg"),
            ("states used", f"all three; mainly {CA} and {WF} at the wall",
             ms.shares_text(ms.shares(coarse.labels, a, b), 5)),
            ("Fig. 21: state sequence", f"{CP} before step 31, {CA} and {WF} from 31 to 61",
             ms.runs_text(runs)),
            ("Fig. 20a: rule 5 turns the robot left", "whenever rule 5 fires",
             f"rule 5 fires in {int(r5.sum())} steps, the right wheel faster in "
             f"{ms.pct(float((c[r5, 1] > c[r5, 0]).mean()) if r5.any() else 0.0)} of them"),
            ("Fig. 20b: front sensors", "change sharply from step 31 to 60 (front wall)",
             f"d2/d3 highest {front.max():.0f}, at step {a + int(front.argmax())}"),
            ("Fig. 20c: rules 2, 5, 7", "active in turn",
             ", ".join(f"rule {r} up to {w[:, r - 1].max():.2f} ("
                       f"{ms.pct(float((w[:, r - 1] > 0).mean()))} of the steps)"
                       for r in (2, 5, 7))),
        ]), "",
        "![Fig. 19, ours](img/section6/fig19-turn-around.png)", "",
        "![Fig. 20, ours](img/section6/fig20-turn-around-signals.png)", "",
        "![Fig. 20a, ours](img/section6/fig20a-speed-rule5.png)", "",
        "**Where it differs.** The same states in the same roles: rule 5 spins the robot "
        f"left at the front wall while {CA} and {WF} alternate. Ours is in {WF} for "
        f"{ms.pct(ms.shares(coarse.labels, a, b).get(WF, 0.0))} of the window, also before "
        "the wall, where the paper's robot is in Corridor Passing, for the reason of "
        "Figs. 16-18; states outside the paper's three (such as rules 6+7) are short "
        "spins next to the wall where rule 6 or 4 (right wheel FH) joins rule 7.", ""]


def section_corner(world, rb, trace, firing, coarse, segments, seeds: int, img: Path,
                   where: str = "", tag: str = "") -> list[str]:
    """Figs. 22-25: the first corner segment, from 30 steps before it for 90 steps (the
    paper's steps 1-90); then the same start pose driven without rule 7 (Fig. 25).
    ``where`` ends the headings and ``tag`` the figure names (a second world's)."""
    seg0, seg = _window(segments, "corner", 90, len(coarse.labels))
    if seg is None:
        return [f"## Figs. 22-25: cornering{where}", "", "No corner segment was found.", ""]
    a, b = seg.start, seg.end
    colours = state_colours([s.label for s in coarse.states])
    name = {k: f"{k}{tag}.png" for k in ("fig22-corner", "fig24-corner-signals",
                                          "fig25-corner-without-rule7")}
    fig.plot_segment_trajectory(world, trace, seg, img / name["fig22-corner"],
                                labels=coarse.labels, colours=colours)
    fig.plot_segment_signals(trace, firing, coarse, seg, img / name["fig24-corner-signals"],
                             sensors=(0, 4, 5), rules=(2, 7), colours=colours)
    w = firing[a:b + 1]
    tail = ms.only_after(coarse.labels, a, b, CP)
    both = ", ".join(f"rule {r} {ms.pct(float((w[:, r - 1] > 0).mean()))}" for r in (2, 5, 7))
    # Fig. 25: the pose at the window's start, rule 7 knocked out, the same noise seeds
    steps = 2 * (b - a + 1)
    pop = FuzzyPopulation([drop_rule(rb, 7)] * seeds + [rb] * seeds)
    runs = simulate_population(world, pop, list(range(seeds)) * 2, steps, True,
                               start=trace.pose[a], stop_at_goal=False)
    without, full = runs[:seeds], runs[seeds:]

    def summary(ts):
        o = ms.turn_outcome(ts, seg0.turn_deg)
        return (f"round the corner (>= 60 deg its way) on {ms.pct(o.share_round)} of "
                f"{o.robots} seeds; turned {o.turned_mean:+.0f} ± {o.turned_std:.0f} deg; "
                f"{o.distance_cm:.0f} cm; {o.collision_steps:.1f} collision steps")

    # draw the first seed that failed the corner (the common case), else seed 0
    failed = [k for k, t in enumerate(without)
              if ms.turn_outcome([t], seg0.turn_deg).share_round == 0] or [0]
    fig.plot_segment_trajectory(world, without[failed[0]],
                                BehaviourSegment("corner", 0, steps - 1),
                                img / name["fig25-corner-without-rule7"])
    return [
        f"## Figs. 22-24: cornering{where}", "",
        f"Ours: the first corner of the run in `{world.name}` ({seg0.describe()}), steps "
        f"{a}-{b}.", "",
        *ms.table([
            ("states used", f"{CP} and {WF}", ms.shares_text(ms.shares(coarse.labels, a, b))),
            ("Fig. 23: state sequence", "both states in steps 1-57, only Corridor Passing "
             "from 58", ms.runs_text(ms.visit_runs(coarse.labels, a, b, 3))
             + (f"; only {CP} from step {tail}" if tail is not None
                else f"; the window does not end in {CP}")),
            ("Fig. 24a: rules firing (share of the window)", "rules 2 and 7", both),
        ]), "",
        f"![Fig. 22, ours](img/section6/{name['fig22-corner']})", "",
        f"![Fig. 24, ours](img/section6/{name['fig24-corner-signals']})", "",
        f"## Fig. 25: cornering without rule 7{where}", "",
        f"Ours: from the robot's pose at step {a} of the run, {steps} steps, noise seeds "
        f"0-{seeds - 1}, with and without rule 7 (so Wall Following cannot occur).", "",
        *ms.table([
            ("without rule 7", "collides with the corner", summary(without)),
            ("all rules, same start and seeds", "turns the corner smoothly", summary(full)),
        ]), "",
        f"![Fig. 25, ours: seed {failed[0]} without rule 7]"
        f"(img/section6/{name['fig25-corner-without-rule7']})",
        "",
        "**Why it differs.** Without rule 7 only the rarely firing rules 3 and 6 cover d4 "
        "between VF's and VC's breakpoints, so where rule 2 stops firing near a wall "
        "mostly no rule fires, the wheels get 0 (the default no-rule setting) and the "
        "robot " + ("stands instead of driving into the corner: it fails the corner, as in "
                    "Fig. 25, but by stopping rather than by colliding."
                    if ms.turn_outcome(without, seg0.turn_deg).collision_steps < 1 else
                    "stops or drives into the wall."), ""]


def section_knockout(world, rb, seeds: int) -> list[str]:
    """The whole run, every rule knocked out in turn (``controllers.analysis.knockout``)."""
    return [f"The whole run in `{world.name}`, every rule knocked out in turn (noise seeds "
            f"0-{seeds - 1}, {STEPS} steps, `controllers.analysis.knockout`):", "",
            knockout_markdown(knockout(world, rb, range(seeds), STEPS))]
