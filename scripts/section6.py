"""Paper section VI figure by figure, for the shipped Table II controller: docs/section6.md.

    python scripts/section6.py [--out docs] [--seed 0] [--seeds 10] \
        [--ga-run runs/section6/fix_rules] [--ga-population 40] [--ga-generations 20]

Drives ``controllers/rulesets/table2.rules`` through ``worlds/training.json`` (noise seed
--seed, 5000 steps), builds the state model with the paper's state names, finds the
episodes (``controllers.analysis``) and puts, for each of the paper's Figs. 12-13 and
15-26, the paper's numbers (from its text) beside ours, with our figure, into
``OUT/section6.md`` and ``OUT/img/section6/``. Fig. 12 comes from a ``--fix-rules`` run
of the project's GA (the rules of Table II held fixed, the membership functions evolved):
it is run into --ga-run unless that folder already holds a finished run. Everything is
written atomically; the measuring functions are in ``section6_measure.py``.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the checkout's packages,
# not those of another checkout an editable install may point to

import section6_measure as ms  # noqa: E402

from controllers import RULESETS_DIR, FuzzyController, FuzzyPopulation, load_rules  # noqa: E402
from controllers.analysis import (  # noqa: E402
    BehaviourEpisode,
    StateModel,
    StateNames,
    classify_motion,
    drop_rule,
    find_episodes,
    knockout,
    knockout_markdown,
)
from controllers.analysis import figures as fig  # noqa: E402
from khepsim import load_world, simulate, simulate_population  # noqa: E402
from khepsim.atomic import atomic_path, write_text_atomic  # noqa: E402
from khepsim.plot import plot_trace  # noqa: E402

CP, WF, CA = "Corridor Passing", "Wall Following", "Collision Avoidance"
STEPS = 5000


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def _table(rows: list[tuple[str, str, str]]) -> list[str]:
    out = ["| | paper | ours |", "|---|---|---|"]
    return out + [f"| {a} | {b} | {c} |" for a, b, c in rows]


def _shares_text(d: dict[str, float], top: int = 4) -> str:
    return ", ".join(f"{k} {_pct(v)}" for k, v in list(d.items())[:top])


def _runs_text(runs, limit: int = 10) -> str:
    parts = [f"{lab} {a}-{b}" for lab, a, b in runs[:limit]]
    return " → ".join(parts) + (" → ..." if len(runs) > limit else "")


def fitness_run(args) -> tuple[list[dict], dict]:
    """The logbook rows and best.json of the --fix-rules run (run now if missing)."""
    out = Path(args.ga_run)
    if not (out / "best.json").is_file():
        from evolution import RunConfig, evolve
        from evolution.ga import rule_bits

        cfg = RunConfig(fix_rules=rule_bits(load_rules(RULESETS_DIR / "table2.rules")),
                        population=args.ga_population, generations=args.ga_generations,
                        seed=args.seed)
        evolve(cfg, out, workers=1, log=None)
    with open(out / "logbook.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return rows, json.loads((out / "best.json").read_text())


def section_fitness(args, img: Path) -> list[str]:
    rows, best = fitness_run(args)
    with atomic_path(img / "fig12-fitness.png") as tmp:
        shutil.copyfile(Path(args.ga_run) / "fitness.png", tmp)
    best_fit = [float(r["max"]) for r in rows]
    avg = [float(r["avg"]) for r in rows]
    goal_gens = [int(r["gen"]) for r in rows if r["goal"] == "True"]
    cfg = best["config"]
    return [
        "## Fig. 12: fitness by generation", "",
        f"Ours is a `--fix-rules` run: Table II's rules held fixed, only the 60 "
        f"membership-function bits evolve (population {cfg['population']}, "
        f"{cfg['generations']} generations after the random one, seed {cfg['seed']}, the "
        f"paper's other settings), in `{args.ga_run}`. The paper's curve is of the whole "
        "genome, rules included.", "",
        *_table([
            ("goal first reached", "generation 67-70",
             f"generation {best['first_goal_generation']}"),
            ("generations whose best reached the goal", "not given (very fit individuals "
             "come and go from generation 64)", f"{len(goal_gens)} of {len(rows)}"),
            ("best fitness", "rises fast with oscillation (noise), no real rise after 67",
             f"{best_fit[0]:.0f} in generation 0, {max(best_fit):.0f} at most, "
             f"{min(best_fit[1:]):.0f}-{max(best_fit[1:]):.0f} after generation 0"),
            ("average fitness", "rises steadily",
             f"{avg[0]:.0f} → {avg[-1]:.0f}"),
        ]), "",
        "![Fig. 12, ours](img/section6/fig12-fitness.png)", "",
        "**Why it differs.** With the rules fixed the search is over 60 bits, not 350, and "
        "many membership functions already let Table II's rules reach the goal in the "
        "training world (docs/table2.md: 381 of 466 distinct individuals of the recovery "
        "search did), so the goal comes in the first generations; the paper's GA had to "
        "find the rules too. Why the paper's goal came at 67-70 and ours at 1-9 with the "
        "rules evolving is the question of [reproduction.md](reproduction.md), whose "
        "paper-mode runs give the whole-genome Fig. 12.", ""]


def section_run(world, trace, coarse, episodes, img: Path) -> list[str]:
    plot_trace(world, trace, img / "fig13-trajectory.png")
    turns = {"left corners": sum(e.kind == "corner" and e.turn_deg > 0 for e in episodes),
             "right corners": sum(e.kind == "corner" and e.turn_deg < 0 for e in episodes),
             "turns around": sum(e.kind == "turn around" for e in episodes)}
    found = ", ".join(f"{v} {k}" for k, v in turns.items())
    goal = f"at step {trace.goal_step}" if trace.reached_goal else "not reached"
    return [
        "## Fig. 13: the run to the goal", "",
        *_table([
            ("goal", "reached", f"{goal} ({trace.checkpoints}/{world.n_checkpoints} "
             f"checkpoints)"),
            ("collisions", "not given", f"{trace.collision_steps} steps touching a wall"),
            ("behaviours", "turns right, left and around",
             f"episode finder: {found}; net heading change "
             f"{ms.turned_deg(trace.pose):+.0f} deg"),
        ]), "",
        "![Fig. 13, ours](img/section6/fig13-trajectory.png)", "",
        "The episode finder (`controllers.analysis.find_episodes`) counts a corner only "
        "with a wall on its outside; the right turns of this route are taken while "
        "following the right wall and are not counted as corners.", ""]


def section_states(coarse: StateModel, fine: StateModel, img: Path) -> list[str]:
    fig.draw_state_diagram(coarse, img / "fig15-states.png", title="States of Table II")
    fig.draw_state_diagram(fine, img / "fig18-substates.png", title="Substates of Table II")
    named = sum(coarse.state(s).share for s in (CP, WF, CA)
                if s in {x.label for x in coarse.states})
    used = ", ".join(str(r) for r in coarse.rules_used)
    every = _shares_text({s.label: s.share for s in coarse.states}, 6)
    return [
        "## Fig. 15: the behaviour model", "",
        *_table([
            ("states", f"three: {CP} (rule 2 > 0), {WF} (rules 2 and 7 > 0), {CA} "
             "(rule 5 > 0)", f"{len(coarse.states)} states; {every}"),
            ("share of the three", "they carry the run", _pct(named)),
            ("rules used", "3 of 7 on the way to the goal",
             f"rules {used} fire; " + ", ".join(
                 f"rule {k + 1} {_pct(s)}" for k, s in enumerate(coarse.rule_share))),
        ]), "",
        "![Fig. 15, ours](img/section6/fig15-states.png)", "",
        "Our states are named with `controllers/rulesets/table2_states.json`, the paper's "
        "definitions; a state is the set of rules firing above 0. Rules 4 and 6 fire "
        "briefly in spins next to a wall, which the paper's three states do not cover.", ""]


def section_corridor(world, rb, trace, firing, coarse, fine, img: Path, window: int = 97
                     ) -> list[str]:
    """Figs. 16-18: the 97-step window (the paper's steps 1-97) with the most Corridor
    Passing steps, rule 2's activation against the wheel speeds, and the substates."""
    lab = np.asarray(coarse.labels)
    cp = lab == CP
    a = ms.best_window(cp, window)
    b = min(a + window - 1, len(lab) - 1)
    ep = BehaviourEpisode("corridor", a, b)
    colours = fig.state_colours([s.label for s in coarse.states])
    fig.plot_episode_trajectory(world, trace, ep, img / "fig16-corridor.png",
                                labels=coarse.labels, colours=colours)
    fig.plot_episode_signals(trace, firing, coarse, ep, img / "fig17-corridor-signals.png",
                             sensors=(0, 4, 5), rules=(2, 7), colours=colours)
    fig.plot_speed_vs_activation(trace, firing, 2, BehaviourEpisode("corridor", 0,
                                 len(lab) - 1), img / "fig17a-speed-rule2.png")
    th = ms.rule_thresholds(rb, 2)
    alone = ms.rule_alone_speeds(rb, 2, [0.025, 0.425])
    motion = np.asarray(classify_motion(trace.commands))
    act = firing[:, 1]
    cp_bands = ms.bands(act, motion, cp)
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
        *_table([
            ("state in the window", f"{CP} (rule 2) from step 1 to 97",
             _runs_text(ms.visit_runs(coarse.labels, a, b, 3)) + " ("
             + _shares_text(ms.shares(coarse.labels, a, b)) + ")"),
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
            ("Fig. 18: substates of Corridor Passing", "Turn Left and Turn Right toggle",
             f"turn left {_pct(fshares.get(tl, 0.0))}, turn right "
             f"{_pct(fshares.get(tr, 0.0))} of all steps; "
             f"{ms.switches(fine.labels, tl, tr)} direct switches"),
            (f"the same toggling in {WF}", "not described",
             ", ".join(f"{m} {_pct(v)}" for m, v in wf_sh.items()) + f"; "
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
        "off) only within about 30 mm of it (docs/table2.md).", ""]


def section_turn_around(world, trace, firing, coarse, episodes, img: Path) -> list[str]:
    """Figs. 19-21: the first turn-around episode, shown from 30 steps before it for 100
    steps (the paper's Fig. 20 and 21 span steps 1-100)."""
    ep0 = next((e for e in episodes if e.kind == "turn around"), None)
    if ep0 is None:
        return ["## Figs. 19-21: turning around", "", "No turn-around episode was found.", ""]
    a = max(0, ep0.start - 30)
    b = min(a + 99, len(coarse.labels) - 1)
    ep = BehaviourEpisode("turn around", a, b, ep0.turn_deg)
    colours = fig.state_colours([s.label for s in coarse.states])
    fig.plot_episode_trajectory(world, trace, ep, img / "fig19-turn-around.png",
                                labels=coarse.labels, colours=colours)
    fig.plot_episode_signals(trace, firing, coarse, ep, img / "fig20-turn-around-signals.png",
                             sensors=(0, 2, 3, 4, 5), rules=(2, 5, 7), colours=colours)
    fig.plot_speed_vs_activation(trace, firing, 5, ep, img / "fig20a-speed-rule5.png")
    c, w = trace.commands[a:b + 1], firing[a:b + 1]
    r5 = w[:, 4] > 0
    front = trace.readings[a:b + 1, 2:4].max(axis=1)
    runs = ms.visit_runs(coarse.labels, a, b, 3)
    return [
        "## Figs. 19-21: turning around", "",
        f"Ours: the turn-around episode of the run ({ep0.describe()}), shown for steps "
        f"{a}-{b}.", "",
        *_table([
            ("steps of the turn", "1-61 (Fig. 19)", f"{ep0.start}-{ep0.end}, "
             f"{ep0.turn_deg:+.0f} deg"),
            ("states used", f"all three; mainly {CA} and {WF} at the wall",
             _shares_text(ms.shares(coarse.labels, a, b), 5)),
            ("Fig. 21: state sequence", f"{CP} before step 31, {CA} and {WF} from 31 to 61",
             _runs_text(runs)),
            ("Fig. 20a: rule 5 turns the robot left", "whenever rule 5 fires",
             f"rule 5 fires in {int(r5.sum())} steps, the right wheel faster in "
             f"{_pct(float((c[r5, 1] > c[r5, 0]).mean()) if r5.any() else 0.0)} of them"),
            ("Fig. 20b: front sensors", "change sharply from step 31 to 60 (front wall)",
             f"d2/d3 highest {front.max():.0f}, at step {a + int(front.argmax())}"),
            ("Fig. 20c: rules 2, 5, 7", "active in turn",
             ", ".join(f"rule {r} up to {w[:, r - 1].max():.2f} ("
                       f"{_pct(float((w[:, r - 1] > 0).mean()))} of the steps)"
                       for r in (2, 5, 7))),
        ]), "",
        "![Fig. 19, ours](img/section6/fig19-turn-around.png)", "",
        "![Fig. 20, ours](img/section6/fig20-turn-around-signals.png)", "",
        "![Fig. 20a, ours](img/section6/fig20a-speed-rule5.png)", "",
        "**Where it differs.** The same states in the same roles: rule 5 (and rule 7) spin "
        f"the robot left at the front wall. Ours approaches it in {WF}, not {CP}, for the "
        "reason of Figs. 16-18; the short states of rules 6+7 and 4+6+7 are spins where "
        "rule 6 or 4 (right wheel FH) joins rule 7 next to the wall.", ""]


def section_corner(world, rb, trace, firing, coarse, episodes, seeds: int, img: Path
                   ) -> list[str]:
    """Figs. 22-25: the first corner episode, from 30 steps before it for 90 steps (the
    paper's steps 1-90); then the same start pose driven without rule 7 (Fig. 25)."""
    ep0 = next((e for e in episodes if e.kind == "corner"), None)
    if ep0 is None:
        return ["## Figs. 22-25: cornering", "", "No corner episode was found.", ""]
    a = max(0, ep0.start - 30)
    b = min(a + 89, len(coarse.labels) - 1)
    ep = BehaviourEpisode("corner", a, b, ep0.turn_deg)
    colours = fig.state_colours([s.label for s in coarse.states])
    fig.plot_episode_trajectory(world, trace, ep, img / "fig22-corner.png",
                                labels=coarse.labels, colours=colours)
    fig.plot_episode_signals(trace, firing, coarse, ep, img / "fig24-corner-signals.png",
                             sensors=(0, 4, 5), rules=(2, 7), colours=colours)
    w = firing[a:b + 1]
    tail = ms.only_after(coarse.labels, a, b, CP)
    both = ", ".join(f"rule {r} {_pct(float((w[:, r - 1] > 0).mean()))}" for r in (2, 5, 7))
    # Fig. 25: the pose at the window's start, rule 7 knocked out, the same noise seeds
    steps = 2 * (b - a + 1)
    pop = FuzzyPopulation([drop_rule(rb, 7)] * seeds + [rb] * seeds)
    runs = simulate_population(world, pop, list(range(seeds)) * 2, steps, True,
                               start=trace.pose[a], stop_at_goal=False)
    without, full = runs[:seeds], runs[seeds:]

    def summary(ts):
        o = ms.turn_outcome(ts, ep0.turn_deg)
        return (f"round the corner (>= 60 deg its way) on {_pct(o.share_round)} of "
                f"{o.robots} seeds; turned {o.turned_mean:+.0f} ± {o.turned_std:.0f} deg; "
                f"{o.distance_cm:.0f} cm; {o.collision_steps:.1f} collision steps")

    fig.plot_episode_trajectory(world, without[0], BehaviourEpisode("corner", 0, steps - 1),
                                img / "fig25-corner-without-rule7.png")
    ko = knockout(world, rb, range(seeds), STEPS)
    return [
        "## Figs. 22-24: cornering", "",
        f"Ours: the first corner of the run ({ep0.describe()}), steps {a}-{b}.", "",
        *_table([
            ("states used", f"{CP} and {WF}", _shares_text(ms.shares(coarse.labels, a, b))),
            ("Fig. 23: state sequence", "both states in steps 1-57, only Corridor Passing "
             "from 58", _runs_text(ms.visit_runs(coarse.labels, a, b, 3))
             + (f"; only {CP} from step {tail}" if tail is not None
                else f"; the window does not end in {CP}")),
            ("Fig. 24a: rules firing (share of the window)", "rules 2 and 7", both),
        ]), "",
        "![Fig. 22, ours](img/section6/fig22-corner.png)", "",
        "![Fig. 24, ours](img/section6/fig24-corner-signals.png)", "",
        "## Fig. 25: cornering without rule 7", "",
        f"Ours: from the robot's pose at step {a} of the run, {steps} steps, noise seeds "
        f"0-{seeds - 1}, with and without rule 7 (so Wall Following cannot occur).", "",
        *_table([
            ("without rule 7", "collides with the corner", summary(without)),
            ("all rules, same start and seeds", "turns the corner smoothly", summary(full)),
        ]), "",
        "![Fig. 25, ours: seed 0 without rule 7](img/section6/fig25-corner-without-rule7.png)",
        "",
        f"The whole training run, every rule knocked out in turn (noise seeds 0-{seeds - 1}, "
        f"{STEPS} steps, `controllers.analysis.knockout`):", "",
        knockout_markdown(ko),
        "**Why it differs.** Without rule 7 nothing covers d4 between VF and VC (the F "
        "band), so where rule 2 stops firing near a wall no rule fires, the wheels get 0 "
        "(the default no-rule setting) and the robot stands instead of driving into the "
        "corner: it fails the corner, as in Fig. 25, but by stopping rather than by "
        "colliding.", ""]


def section_new_worlds(rb, seeds: int, img: Path) -> list[str]:
    """Fig. 26: the controller in new1 and new2 over noise seeds 0..seeds-1."""
    rows = []
    for name in ("new1", "new2"):
        world = load_world(f"worlds/{name}.json")
        ts = simulate_population(world, FuzzyPopulation([rb] * seeds), list(range(seeds)),
                                 STEPS, True, record=False)
        plot_trace(world, simulate(world, FuzzyController(rb), STEPS, seed=0),
                   img / f"fig26-{name}.png")
        goals = [t.goal_step for t in ts if t.goal_step is not None]
        rows.append((f"{name}", "reaches the goal",
                     f"goal on {len(goals)} of {seeds} seeds"
                     + (f", mean step {np.mean(goals):.0f}" if goals else "")
                     + f"; {np.mean([t.collision_steps for t in ts]):.1f} collision steps"))
    return ["## Fig. 26: new environments", "", *_table(rows), "",
            "![new1](img/section6/fig26-new1.png)", "", "![new2](img/section6/fig26-new2.png)",
            ""]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs"))
    ap.add_argument("--seed", type=int, default=0, help="noise seed of the analysed run")
    ap.add_argument("--seeds", type=int, default=10, help="noise seeds of the knock-outs")
    ap.add_argument("--ga-run", default="runs/section6/fix_rules")
    ap.add_argument("--ga-population", type=int, default=40)
    ap.add_argument("--ga-generations", type=int, default=20)
    args = ap.parse_args(argv)
    img = args.out / "img" / "section6"
    img.mkdir(parents=True, exist_ok=True)
    rb = load_rules(RULESETS_DIR / "table2.rules")
    ctl = FuzzyController(rb)
    world = load_world("worlds/training.json")
    trace = simulate(world, ctl, steps=STEPS, seed=args.seed)
    firing = ctl.firing_strength(trace.readings).reshape(len(trace.readings), rb.n_rules)
    names = StateNames.load(RULESETS_DIR / "table2_states.json")
    coarse = StateModel.from_trace(firing, trace.commands, names, detail="rules")
    fine = StateModel.from_trace(firing, trace.commands, names, detail="full")
    episodes = find_episodes(trace)
    lines = [
        "# Section VI, figure by figure: Table II here and in the paper", "",
        "Made by `python scripts/section6.py` (all numbers and figures below): the shipped "
        "`controllers/rulesets/table2.rules` (Table II's rules, membership functions "
        "recovered as in [table2.md](table2.md)) in `worlds/training.json`, noise seed "
        f"{args.seed}, {STEPS} steps of 100 ms, no-rule setting \"zero\"; states named with "
        "the paper's definitions (`table2_states.json`). Wheel speeds are the engine's "
        "unrounded commands in speed units (8 mm/s; v0 left, v1 right); the paper's are "
        "whole numbers. Activation = firing strength. Motion substates use the analyser's "
        "thresholds (`MotionThresholds`: a turn needs 0.5 units of wheel difference). "
        "Fig. 14 (the membership functions) is in [table2.md](table2.md).", ""]
    lines += section_fitness(args, img)
    lines += section_run(world, trace, coarse, episodes, img)
    lines += section_states(coarse, fine, img)
    lines += section_corridor(world, rb, trace, firing, coarse, fine, img)
    lines += section_turn_around(world, trace, firing, coarse, episodes, img)
    lines += section_corner(world, rb, trace, firing, coarse, episodes, args.seeds, img)
    lines += section_new_worlds(rb, args.seeds, img)
    write_text_atomic(args.out / "section6.md", "\n".join(lines))
    print(f"wrote {args.out / 'section6.md'} and {img}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
