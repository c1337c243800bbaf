"""Paper section VI figure by figure, for the shipped Table II controller: docs/section6.md.

    python scripts/section6.py [--out docs] [--seed 0] [--seeds 10] \
        [--ga-run runs/section6/fix_rules] [--ga-population 40] [--ga-generations 20]

Drives ``controllers/rulesets/table2.rules`` through ``worlds/training.json`` (noise seed
--seed, 5000 steps), builds the state model with the paper's state names, finds the
segments (``controllers.analysis``) and puts, for each of the paper's Figs. 12-13 and
15-26, the paper's numbers (from its text) beside ours, with our figure, into
``OUT/section6.md`` and ``OUT/img/section6/``. Fig. 12 comes from a ``--fix-rules`` run
of the project's GA (the rules of Table II held fixed, the membership functions evolved):
it is run into --ga-run unless that folder already holds a finished run. Everything is
written atomically; Figs. 16-25 are in ``controllers.analysis.section6_segments``, the
measuring functions in ``controllers.analysis.section6``.
"""

from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path

import numpy as np

from controllers import RULESETS_DIR, FuzzyController, FuzzyPopulation, load_rules
from controllers.analysis import StateModel, StateNames, find_segments
from controllers.analysis import figures as fig
from controllers.analysis import section6 as ms
from controllers.analysis import section6_segments as segs
from khepsim import load_world, simulate, simulate_population
from khepsim.atomic import atomic_path, write_text_atomic
from khepsim.options import OneLineParser, command
from khepsim.plot import plot_trace

CP, WF, CA, STEPS = segs.CP, segs.WF, segs.CA, segs.STEPS


def fitness_run(args) -> tuple[list[dict], dict]:
    """The logbook rows and best.json of the --fix-rules run (run now if missing)."""
    out = Path(args.ga_run)
    if not (out / "best.json").is_file():
        from evolution import RunConfig, evolve
        from evolution.ga import rule_bits

        if (out / "checkpoint.json").is_file():  # an interrupted run: go on with it
            evolve(None, out, workers=1, log=None, resume=True)
        else:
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
        *ms.table([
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
        "rules evolving: [reproduction.md](reproduction.md), whose paper-mode runs give "
        "the whole-genome Fig. 12, and its [harder training world]"
        "(reproduction.md#a-harder-training-world).", ""]


def section_run(world, trace, coarse, segments, img: Path) -> list[str]:
    plot_trace(world, trace, img / "fig13-trajectory.png")
    turns = {"left corners": sum(e.kind == "corner" and e.turn_deg > 0 for e in segments),
             "right corners": sum(e.kind == "corner" and e.turn_deg < 0 for e in segments),
             "turn-arounds": sum(e.kind == "turn around" for e in segments)}
    found = ", ".join(f"{v} {k}" for k, v in turns.items())
    goal = f"at step {trace.goal_step}" if trace.reached_goal else "not reached"
    return [
        "## Fig. 13: the run to the goal", "",
        *ms.table([
            ("goal", "reached", f"{goal} ({trace.checkpoints}/{world.n_checkpoints} "
             f"checkpoints)"),
            ("collisions", "not given", f"{trace.collision_steps} steps touching a wall"),
            ("behaviours", "turns right, left and around",
             f"segment finder: {found}; net heading change "
             f"{ms.turned_deg(trace.pose):+.0f} deg"),
        ]), "",
        "![Fig. 13, ours](img/section6/fig13-trajectory.png)", "",
        "The segment finder (`controllers.analysis.find_segments`) counts a corner only "
        "with a wall on its outside; the right turns of this route are taken while "
        "following the right wall and are not counted as corners.", ""]


def section_states(coarse: StateModel, fine: StateModel, img: Path) -> list[str]:
    fig.draw_state_diagram(coarse, img / "fig15-states.png", title="States of Table II")
    fig.draw_state_diagram(fine, img / "fig18-substates.png", title="Substates of Table II")
    named = sum(coarse.state(s).share for s in (CP, WF, CA)
                if s in {x.label for x in coarse.states})
    used = ", ".join(str(r) for r in coarse.rules_used)
    every = ms.shares_text({s.label: s.share for s in coarse.states}, 6)
    return [
        "## Fig. 15: the behaviour model", "",
        *ms.table([
            ("states", f"three: {CP} (rule 2 > 0), {WF} (rules 2 and 7 > 0), {CA} "
             "(rule 5 > 0)", f"{len(coarse.states)} states; {every}"),
            ("share of the three", "they carry the run", ms.pct(named)),
            ("rules used", "3 of 7 on the way to the goal",
             f"rules {used} fire; " + ", ".join(
                 f"rule {k + 1} {ms.pct(s)}" for k, s in enumerate(coarse.rule_share))),
        ]), "",
        "![Fig. 15, ours](img/section6/fig15-states.png)", "",
        "Our states are named with `controllers/rulesets/table2_states.json`, the paper's "
        "definitions; a state is the set of rules firing above 0. Rules 4 and 6 fire "
        "briefly in spins next to a wall, which the paper's three states do not cover.", ""]


def narrow_corner(rb, names, seed: int, seeds: int, img: Path) -> list[str]:
    """Figs. 22-25 again in ``worlds/corner_narrow.json``, whose 90 mm corridor keeps both
    walls in sight, so that Corridor Passing takes the straight parts as in the paper."""
    world = load_world("worlds/corner_narrow.json")
    ctl = FuzzyController(rb)
    trace = simulate(world, ctl, steps=STEPS, seed=seed)
    firing, coarse, _ = segs.state_models(ctl, trace, names)
    return segs.section_corner(world, rb, trace, firing, coarse, find_segments(trace), seeds,
                              img, where=", both walls in sight", tag="-narrow")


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
    return ["## Fig. 26: new environments", "", *ms.table(rows), "",
            "![new1](img/section6/fig26-new1.png)", "", "![new2](img/section6/fig26-new2.png)",
            ""]


@command
def main(argv: list[str] | None = None) -> int:
    ap = OneLineParser(description=__doc__.splitlines()[0])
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
    names = StateNames.load(RULESETS_DIR / "table2_states.json")
    firing, coarse, fine = segs.state_models(ctl, trace, names)
    segments = find_segments(trace)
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
    lines += section_run(world, trace, coarse, segments, img)
    lines += section_states(coarse, fine, img)
    lines += segs.section_corridor(world, rb, trace, firing, coarse, fine, img)
    lines += segs.section_narrow_corridor(rb, names, args.seeds, img)
    lines += segs.section_turn_around(world, trace, firing, coarse, segments, img)
    lines += segs.section_corner(world, rb, trace, firing, coarse, segments, args.seeds, img)
    lines += segs.section_knockout(world, rb, args.seeds)
    lines += narrow_corner(rb, names, args.seed, args.seeds, img)
    lines += section_new_worlds(rb, args.seeds, img)
    write_text_atomic(args.out / "section6.md", "\n".join(lines))
    print(f"wrote {args.out / 'section6.md'} and {img}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
