"""Recover the membership functions of the paper's Table II (its Fig. 14 is not in the text).

    python scripts/recover_table2.py constraints          # part (a): output partitions
    python scripts/recover_table2.py search [--out runs/table2] [--generations 20] ...
    python scripts/recover_table2.py check [RULES] [--seeds 10] [--no-rule zero]

Part (a), ``constraints``: section VI-A of the paper states what the wheels do when rule 2
("IF d4 = VF THEN v0 = FH and v1 = F") fires alone at activation alpha, and Fig. 20 what
rule 5 does. With the genome's eq. (4) output terms (breakpoints c < d on the grid points
k = 1..8 of U_v = [-10, 10]) those statements are checked, with this project's engine, for
every ordered pair of both wheels' partitions and for two roundings of the centroid to
the paper's whole speed units (nearest, truncation toward zero).

Part (b), ``search``: a small GA over the membership-function bits with the seven rules
held fixed (genome bits 60-349 are Table II's). The 48 input bits evolve freely in the
genome's own encoding; the outputs are restricted to the partitions of part (a) whose
rule-2 commands turn LEFT at low and RIGHT at high activation inside the paper's range
(the Turn Left / Turn Right substates of Fig. 18), so an individual is 48 bits plus an
index into that short list. Scored by the paper's eq. (18) in the training world
(``evolution.evaluate``, fresh sensor noise every generation, as the paper's GA); the best
are then checked in new1 and new2.

``select``: the search's goal-reaching individuals ranked by the state model the target
asks for, the best checked in all three worlds and with rule 7 knocked out. ``check``:
goal share, checkpoints and collisions per world over noise seeds 0..S-1.

The pieces live in ``controllers.analysis.table2`` (shared with scripts/table2_toggle.py):
part (a)'s statements, Table II rule bases from grid indices, the world check and the GA
(``run_ga``). Why the search has its own GA and is not ``python -m evolution.run
--fix-rules FILE`` (``evolution.evolve(RunConfig(fix_rules=...))``): with the rules fixed
that GA evolves all 60 membership-function bits, the 12 output bits included, and has no
way to hold the outputs to part (a)'s few toggle partitions (4 of 784; an individual here
is 48 input bits plus an index into that list, so it searches a different space); it
scores each individual on one noise draw per generation, where the search averages
``--seeds`` draws; and scripts/table2_toggle.py runs the same GA with a fitness that is
not eq. (18) at all (the toggling itself, with fixed seeds and the shipped file in the
first generation), which ``RunConfig`` cannot express. The recorded search of
docs/table2.md (``search --seed 1``) is this GA's random stream.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from controllers import encode_genome, load_rulebase, save_rules
from controllers.analysis import knockout
from controllers.analysis.table2 import (
    ROUNDINGS,
    STATEMENTS,
    allowed_outputs,
    behaviour,
    constraint_table,
    grid_breakpoints,
    rulebase_from_grid,
    run_ga,
    statements_met,
    world_check,
)
from evolution import evaluate
from khepsim import load_world
from khepsim.options import OneLineParser, command


def cmd_constraints(args: argparse.Namespace) -> None:
    rows = constraint_table()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "constraints.json").write_text(json.dumps(rows, indent=0))
    for rounding in ROUNDINGS:
        groups: dict[tuple[str, ...], list] = {}
        for r in rows:
            if r["rounding"] == rounding:
                groups.setdefault(tuple(r["met"]), []).append((r["v0"], r["v1"]))
        print(f"== rounding: {rounding}")
        for met, members in sorted(groups.items(), key=lambda kv: (-len(kv[0]), kv[0])):
            shown = members if len(members) <= 9 else members[:9] + ["..."]
            print(f"  {len(members):4d} partitions meet {', '.join(met) or 'nothing'}: {shown}")
    print("allowed in the search (toggle):", allowed_outputs(rows))
    for k, text in STATEMENTS.items():
        print(f"  {k}: {text}")


# --- part (b): a GA over the membership functions, rules fixed --------------------------

def score_population(genomes: np.ndarray, world: str, steps: int, seeds: int, run_seed: int,
                     generation: int) -> np.ndarray:
    """Mean eq. (18) fitness of each genome over `seeds` noise draws (evolution.evaluate)."""
    fit = np.zeros(len(genomes))
    w = load_world(world)
    for s in range(seeds):
        ev = evaluate(genomes, w, steps, seed=run_seed * 1000 + s,
                      generation=generation)
        fit += np.array([e.fitness for e in ev])
    return fit / seeds


def cmd_search(args: argparse.Namespace) -> None:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    allowed = allowed_outputs()
    print("output partitions allowed:", allowed)
    t0 = time.process_time()

    def score(rbs, gen):  # eq. (18) in the training world over --seeds noise draws
        genomes = np.array([encode_genome(rb) for rb in rbs])
        return score_population(genomes, "training", args.steps, args.seeds, args.seed, gen)

    records = run_ga(args.population, args.generations, args.seed, allowed, score,
                     note=lambda fit: f"  reaching 16 checkpoints ~{int(np.sum(fit > 7500))}"
                                      f"/{args.population}")
    print(f"GA: {time.process_time() - t0:.0f} s CPU, {len(records)} distinct individuals")
    rows = [{"breakpoints": grid_breakpoints(r["rulebase"]), "fitness": r["fitness"]}
            for r in records]
    rows.sort(key=lambda r: -min(r["fitness"]))
    path = out / f"candidates-seed{args.seed}.json"
    path.write_text(json.dumps(rows, indent=0))
    print(f"wrote {path}")


def cmd_select(args: argparse.Namespace) -> None:
    """Among the GA's individuals that reached the goal in every evaluation, rank by the
    target's state model, then check the best in all three worlds and knock out rule 7."""
    t0 = time.process_time()
    pool = []
    for path in args.candidates:
        pool += [r for r in json.loads(Path(path).read_text()) if min(r["fitness"]) > 7500]
    print(f"{len(pool)} candidates reached the goal in every GA evaluation")
    scored = []
    for r in pool:
        b = behaviour(rulebase_from_grid(r["breakpoints"]))
        if b["goal_step"] is None:
            continue
        ok = b["carry"] >= 0.95 and b["other"] <= 0.02
        scored.append({**r, "behaviour": b, "ok": ok})
    # toggling first (Fig. 18), then the smaller of the two substates, then fewer collisions
    scored.sort(key=lambda r: (not r["ok"], -r["behaviour"]["toggles"],
                               -min(r["behaviour"]["cp_left"], r["behaviour"]["cp_right"]),
                               r["behaviour"]["collisions"]))
    print(f"behaviour of {len(scored)}: {time.process_time() - t0:.0f} s CPU")
    chosen = None
    for r in scored[: args.finalists]:
        rb = rulebase_from_grid(r["breakpoints"])
        res = world_check(rb, args.check_seeds)
        rows = knockout(load_world("training"), rb,
                        seeds=range(args.check_seeds), steps=5000)
        full, no7 = rows[0], rows[7]
        r["check"] = res
        r["knockout7"] = {"goal_share": no7.goal_share, "collisions_mean": no7.collisions_mean,
                          "full_collisions_mean": full.collisions_mean}
        b = r["behaviour"]
        print(f"{r['breakpoints']}\n  toggles {b['toggles']}, CP left {b['cp_left']:.3f} "
              f"right {b['cp_right']:.3f}, carry {b['carry']:.3f}, other {b['other']:.3f}; "
              + ", ".join(f"{w} {v['goal_share']:.0%}" for w, v in res.items())
              + f"; without rule 7: goal {no7.goal_share:.0%}, collisions "
              f"{no7.collisions_mean:.1f} (all rules {full.collisions_mean:.1f})", flush=True)
        hurt = no7.goal_share < full.goal_share or no7.collisions_mean > full.collisions_mean
        if chosen is None and min(v["goal_share"] for v in res.values()) >= 0.9 and hurt:
            chosen = r
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "selection.json").write_text(json.dumps(scored[: args.finalists], indent=1))
    if chosen is None:
        print("no finalist met the target")
        return
    save_rules(rulebase_from_grid(chosen["breakpoints"]), out / "best.rules")
    print(f"chosen: {chosen['breakpoints']} -> {out / 'best.rules'}; "
          f"{time.process_time() - t0:.0f} s CPU")


def cmd_check(args: argparse.Namespace) -> None:
    rb = load_rulebase(args.rules)
    print(json.dumps(grid_breakpoints(rb)))
    res = world_check(rb, args.seeds, args.steps, args.no_rule)
    for w, v in res.items():
        print(f"{w}: goal {v['goal_share']:.0%} (mean step {v['goal_step_mean']}), "
              f"checkpoints {v['checkpoints_mean']:.1f}, collisions mean "
              f"{v['collisions_mean']:.1f} max {v['collisions_max']}")
    for rounding in ROUNDINGS:
        met = statements_met(rb.output_terms, rounding)
        print(f"{rounding}: meets {[k for k, ok in met.items() if ok]}, "
              f"not {[k for k, ok in met.items() if not ok]}")


@command
def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("constraints", help="part (a): statements met per output partition")
    c.add_argument("--out", default="runs/table2")
    s = sub.add_parser("search", help="part (b): GA over the membership functions")
    s.add_argument("--out", default="runs/table2")
    s.add_argument("--population", type=int, default=30)
    s.add_argument("--generations", type=int, default=15)
    s.add_argument("--steps", type=int, default=5000)
    s.add_argument("--seeds", type=int, default=2, help="noise draws per evaluation")
    s.add_argument("--seed", type=int, default=0)
    e = sub.add_parser("select", help="rank the GA's goal-reaching individuals by behaviour")
    e.add_argument("candidates", nargs="+", help="candidates-seedS.json files of search")
    e.add_argument("--out", default="runs/table2")
    e.add_argument("--finalists", type=int, default=5)
    e.add_argument("--check-seeds", type=int, default=10)
    k = sub.add_parser("check", help="goal share per world and part (a) statements")
    k.add_argument("rules", nargs="?", default="table2")
    k.add_argument("--seeds", type=int, default=10)
    k.add_argument("--steps", type=int, default=5000)
    k.add_argument("--no-rule", default="zero", choices=("zero", "hold"))
    args = p.parse_args(argv)
    {"constraints": cmd_constraints, "search": cmd_search, "select": cmd_select,
     "check": cmd_check}[args.cmd](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
