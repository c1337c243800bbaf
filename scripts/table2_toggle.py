"""Look for Table II membership functions with Fig. 18's Turn Left / Turn Right toggling.

    python scripts/table2_toggle.py sweep [--out runs/table2_toggle] [--chunk 98]
    python scripts/table2_toggle.py check runs/table2_toggle/sweep.json [--top 8]

``sweep``: every grid partition of d4 and of d5 (28 x 28; rules 2, 3, 5, 6, 7 read d4,
rules 1 and 7 read d5), with the shipped output partitions (``--all-outputs``: each of
part (a)'s toggle partitions, ``recover_table2.allowed_outputs``), the other inputs as in
the shipped ``table2.rules``; one training run each (noise seed 0, 5000 steps), all
robots of a chunk in one batch, reduced by the analyser's state model: goal, the share
carried by the three named states, the share of steps with rule 1, 3, 4 or 6, the share
with no rule firing, Corridor Passing's Turn Left and Turn Right shares and the direct
switches between them. ``check``: the best by switches among
those that meet the rest of the target on seed 0, on noise seeds 0-9 in training, new1
and new2, and with rule 7 knocked out. Results are JSON, written atomically.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import recover_table2 as rt

from controllers import FuzzyController, FuzzyPopulation, RuleBase, load_rulebase
from controllers.analysis import StateModel, StateNames, knockout
from khepsim import load_world, simulate_population
from khepsim.atomic import write_text_atomic

ROOT = rt.ROOT
NAMED = ("Corridor Passing", "Wall Following", "Collision Avoidance")
LEFT, RIGHT = "Corridor Passing / turn left", "Corridor Passing / turn right"


def variant(base: RuleBase, d4: tuple[int, int], d5: tuple[int, int],
            outputs: tuple[tuple[int, int], ...]) -> RuleBase:
    """``base`` with d4's and d5's breakpoints at grid points d4, d5 and the outputs."""
    bp = rt.describe(base)
    bp["d4"], bp["d5"] = list(d4), list(d5)
    bp["v0"], bp["v1"] = list(outputs[0]), list(outputs[1])
    return rt.rulebase_of(bp)


def measures(fire: np.ndarray, commands: np.ndarray, names: StateNames) -> dict:
    """The target's numbers of one run: firing (T, 7), commands (T, 2)."""
    coarse = StateModel.from_trace(fire, commands, names, detail="rules")
    fine = StateModel.from_trace(fire, commands, names)
    share = {s.label: s.share for s in coarse.states}
    sub = {s.label: s.share for s in fine.states}
    return {"carry": sum(share.get(k, 0.0) for k in NAMED),
            "other": float((fire[:, [0, 2, 3, 5]] > 0).any(axis=1).mean()),
            "no_rule": share.get("no rule", 0.0),
            "cp_left": sub.get(LEFT, 0.0), "cp_right": sub.get(RIGHT, 0.0),
            "toggles": sum(t.count for t in fine.transitions
                           if {t.source, t.target} == {LEFT, RIGHT})}


def cmd_sweep(args) -> None:
    base = load_rulebase(ROOT / "controllers" / "rulesets" / "table2.rules")
    names = StateNames.load(ROOT / "controllers" / "rulesets" / "table2_states.json")
    world = load_world(ROOT / "worlds" / "training.json")
    bp = rt.describe(base)
    outputs = (rt.allowed_outputs() if args.all_outputs
               else [(tuple(bp["v0"]), tuple(bp["v1"]))])
    combos = [(d4, d5, o) for o in outputs for d4 in rt.PAIRS for d5 in rt.PAIRS]
    rows = []
    for i in range(0, len(combos), args.chunk):
        part = combos[i:i + args.chunk]
        rbs = [variant(base, *c) for c in part]
        traces = simulate_population(world, FuzzyPopulation(rbs), [0] * len(rbs), 5000, True)
        for (d4, d5, o), rb, tr in zip(part, rbs, traces, strict=True):
            fire = FuzzyController(rb).firing_strength(tr.readings).reshape(-1, rb.n_rules)
            rows.append({"d4": d4, "d5": d5, "outputs": o, "goal_step": tr.goal_step,
                         "collisions": tr.collision_steps,
                         **measures(fire, tr.commands, names)})
        print(f"{len(rows)}/{len(combos)} ({time.process_time():.0f} s CPU)", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "sweep.json", json.dumps(rows, indent=0))
    print(f"wrote {out / 'sweep.json'}")


def meets_seed0(r: dict) -> bool:
    """The target's single-run part: goal, the named states carry >= 95 %, rules 1, 3, 4,
    6 fire in <= 2 % of the steps."""
    return r["goal_step"] is not None and r["carry"] >= 0.95 and r["other"] <= 0.02


def cmd_check(args) -> None:
    base = load_rulebase(ROOT / "controllers" / "rulesets" / "table2.rules")
    rows = json.loads(Path(args.sweep).read_text())
    good = [r for r in rows if meets_seed0(r)]
    good.sort(key=lambda r: (-r["toggles"], -min(r["cp_left"], r["cp_right"])))
    print(f"{len(good)} of {len(rows)} meet the single-run target; the most toggling:")
    world = load_world(ROOT / "worlds" / "training.json")
    checked = []
    for r in good[:args.top]:
        rb = variant(base, tuple(r["d4"]), tuple(r["d5"]),
                     tuple(tuple(x) for x in r["outputs"]))
        res = rt.world_check(rb, 10)
        ko = knockout(world, rb, seeds=range(10), steps=5000)
        r = {**r, "worlds": res, "without7_goal": ko[7].goal_share,
             "without7_collisions": ko[7].collisions_mean}
        checked.append(r)
        print(f"d4 {r['d4']} d5 {r['d5']} out {r['outputs']}: toggles {r['toggles']}, "
              f"CP left {r['cp_left']:.3f} right {r['cp_right']:.3f}, carry {r['carry']:.3f}"
              f", other {r['other']:.3f}; " + ", ".join(
                  f"{w} {v['goal_share']:.0%}" for w, v in res.items())
              + f"; without rule 7 goal {ko[7].goal_share:.0%}", flush=True)
    write_text_atomic(Path(args.sweep).with_name("checked.json"), json.dumps(checked, indent=1))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("sweep")
    s.add_argument("--out", default="runs/table2_toggle")
    s.add_argument("--chunk", type=int, default=98)
    s.add_argument("--all-outputs", action="store_true",
                   help="every toggle output partition of part (a), not only the shipped one")
    c = sub.add_parser("check")
    c.add_argument("sweep")
    c.add_argument("--top", type=int, default=8)
    args = p.parse_args(argv)
    {"sweep": cmd_sweep, "check": cmd_check}[args.cmd](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
