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

``check``: goal share, checkpoints and collisions per world over noise seeds 0..S-1.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

from controllers import FuzzyController, RuleBase, encode_genome, load_rulebase
from controllers.genome import decode_breakpoints
from controllers.rulebase import INPUT_UNIVERSE, OUTPUT_UNIVERSE, grid_points
from controllers.ruletext import save_rules
from khepsim import load_world, simulate_population
from khepsim.options import OneLineParser  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
IN_GRID = grid_points(*INPUT_UNIVERSE)
OUT_GRID = grid_points(*OUTPUT_UNIVERSE)
PAIRS = [(p, q) for p in range(1, 9) for q in range(p + 1, 9)]  # grid indices, 28 pairs
WORLDS = ("training", "new1", "new2")

# --- part (a): the paper's statements about single-rule firing ----------------------------

# Activations of rule 2 the statements speak of: section VI-A reads Fig. 17 between 0.025
# and 0.425 (the range the activation oscillates in), on a 0.001 grid.
ALPHAS = np.round(np.arange(0.025, 0.42501, 0.001), 3)
ALPHAS_RULE5 = np.round(np.arange(0.001, 1.00001, 0.001), 3)

ROUNDINGS = {
    # the paper's speeds are whole Khepera units; it does not say how they were rounded
    "nearest": lambda v: np.floor(np.asarray(v) + 0.5),
    "truncation": np.trunc,  # toward zero, as a C cast of the centroid would do
}

STATEMENTS = {
    "S1a": "rule 2 at alpha <= 0.23: right wheel 5",
    "S1b": "rule 2 at alpha <= 0.23: left below right (turning left)",
    "S2": "rule 2 at 0.23 < alpha <= 0.35: equal speeds (forward)",
    "S3": "rule 2 at alpha > 0.35: left above right (turning right)",
    "S3b": "rule 2 at alpha = 0.425: left 5, right 4",
    "S4": "rule 2 alone gives left 2, right 5 at some alpha in [0.025, 0.425]",
    "S5": "rule 5 alone at any alpha in (0, 1]: right above left (turning left, Fig. 20)",
    "toggle": "rule 2, unrounded: right - left >= 0.5 at alpha = 0.025 and left - right "
              ">= 0.5 at 0.425 (the analyser's Turn Left / Turn Right substates, Fig. 18)",
}


def single_rule_speeds(output_terms: np.ndarray, rule: int, alphas: np.ndarray) -> np.ndarray:
    """(v0, v1) per alpha, shape (len(alphas), 2), when Table II's rule 2 or 5 fires alone.

    Computed with the project's engine on a rule base holding only that rule, so the
    numbers are exactly what the controller commands. output_terms: (2, 4, 3).
    """
    table2 = load_rulebase(ROOT / "controllers" / "rulesets" / "table2.rules")
    r = table2.rules[rule - 1]
    a, b = IN_GRID[3], IN_GRID[6]  # any d4 partition: only the activation matters
    rb = RuleBase.from_breakpoints([(a, b)] * 8, [(0.0, 1.0)] * 2, (r,))
    rb = RuleBase(rb.input_terms, output_terms, (r,))
    x = np.zeros((len(alphas), 8))
    # rule 2: d4 = VF = tri(0, 0, a) has membership alpha at a (1 - alpha); rule 5: d4 = VC
    x[:, 4] = a * (1 - alphas) if rule == 2 else b + alphas * (INPUT_UNIVERSE[1] - b)
    v, w = FuzzyController(rb).evaluate(x)
    assert np.allclose(w[:, 0], alphas)
    return v


def statements_met(output_terms: np.ndarray, rounding: str) -> dict[str, bool]:
    """Which of STATEMENTS the output terms (2, 4, 3) meet under a rounding."""
    rnd = ROUNDINGS[rounding]
    v = single_rule_speeds(output_terms, 2, ALPHAS)
    left, right = rnd(v[:, 0]), rnd(v[:, 1])
    v5 = rnd(single_rule_speeds(output_terms, 5, ALPHAS_RULE5))
    low, mid, high = ALPHAS <= 0.23, (ALPHAS > 0.23) & (ALPHAS <= 0.35), ALPHAS > 0.35
    return {
        "S1a": bool(np.all(right[low] == 5)),
        "S1b": bool(np.all(left[low] < right[low])),
        "S2": bool(np.all(left[mid] == right[mid])),
        "S3": bool(np.all(left[high] > right[high])),
        "S3b": bool(left[-1] == 5 and right[-1] == 4),
        "S4": bool(np.any((left == 2) & (right == 5))),
        "S5": bool(np.all(v5[:, 0] < v5[:, 1])),
        "toggle": bool(v[0, 1] - v[0, 0] >= 0.5 and v[-1, 0] - v[-1, 1] >= 0.5),
    }


def output_terms_of(v0: tuple[int, int], v1: tuple[int, int]) -> np.ndarray:
    """Eq. (4) terms (2, 4, 3) of v0, v1 from grid-index pairs (k_c, k_d)."""
    rb = RuleBase.from_breakpoints([(IN_GRID[3], IN_GRID[6])] * 8,
                                   [(OUT_GRID[v0[0]], OUT_GRID[v0[1]]),
                                    (OUT_GRID[v1[0]], OUT_GRID[v1[1]])])
    return rb.output_terms


def constraint_table() -> list[dict]:
    """Every (v0 pair, v1 pair) x rounding with the statements it meets (1568 rows)."""
    rows = []
    for v0, v1 in itertools.product(PAIRS, PAIRS):
        terms = output_terms_of(v0, v1)
        for rounding in ROUNDINGS:
            met = statements_met(terms, rounding)
            rows.append({"v0": v0, "v1": v1, "rounding": rounding,
                         "met": [k for k, ok in met.items() if ok]})
    return rows


def allowed_outputs(rows: list[dict] | None = None) -> list[tuple[tuple[int, int], ...]]:
    """Output partitions the search may use: those with the Turn Left / Turn Right toggle.

    The toggle does not depend on the rounding (it is on the unrounded commands).
    """
    if rows is None:
        rows = constraint_table()
    return sorted({(tuple(r["v0"]), tuple(r["v1"])) for r in rows if "toggle" in r["met"]})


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

def table2_rules() -> tuple:
    return load_rulebase(ROOT / "controllers" / "rulesets" / "table2.rules").rules


def build_rulebase(input_bits: np.ndarray, outputs: tuple[tuple[int, int], ...]) -> RuleBase:
    """Table II's rules with inputs from 48 genome bits and outputs from grid pairs."""
    inp = [decode_breakpoints(input_bits[6 * i: 6 * i + 6]) for i in range(8)]
    return RuleBase.from_breakpoints(
        [(IN_GRID[a], IN_GRID[b]) for a, b in inp],
        [(OUT_GRID[a], OUT_GRID[b]) for a, b in outputs], table2_rules())


def score_population(genomes: np.ndarray, world: str, steps: int, seeds: int, run_seed: int,
                     generation: int) -> np.ndarray:
    """Mean eq. (18) fitness of each genome over `seeds` noise draws (evolution.evaluate)."""
    from evolution.evaluate import evaluate

    fit = np.zeros(len(genomes))
    for s in range(seeds):
        ev = evaluate(genomes, ROOT / "worlds" / f"{world}.json", steps,
                      seed=run_seed * 1000 + s, generation=generation)
        fit += np.array([e.fitness for e in ev])
    return fit / seeds


def run_ga(population: int, generations: int, steps: int, seeds: int, seed: int,
           allowed: list, log=print, score=None, init=()) -> list[dict]:
    """Tournament-2 GA with two-point crossover (0.5), per-bit mutation, elite 2.

    score(rulebases, generation) -> fitness per rule base (higher is better); default:
    eq. (18) in the training world over `seeds` noise draws of `steps` steps. init: (48
    input bits, output index) pairs that replace the first random individuals (the
    random draw is the same with or without them).
    Returns every distinct individual evaluated, with its fitness history.
    """
    rng = np.random.default_rng(seed)
    n_bits = 48
    pop_bits = rng.integers(0, 2, size=(population, n_bits), dtype=np.uint8)
    pop_out = rng.integers(0, len(allowed), size=population)
    for i, (bits, o) in enumerate(init):
        pop_bits[i], pop_out[i] = bits, o
    eq18 = score is None
    if eq18:
        def score(rbs, gen):
            genomes = np.array([encode_genome(rb) for rb in rbs])
            return score_population(genomes, "training", steps, seeds, seed, gen)
    mut_bit = 1.0 / n_bits * 2  # about two input breakpoints move per child
    seen: dict[tuple, dict] = {}
    for gen in range(generations + 1):
        rbs = [build_rulebase(b, allowed[o]) for b, o in zip(pop_bits, pop_out, strict=True)]
        fit = np.asarray(score(rbs, gen), dtype=float)
        for rb, f, o in zip(rbs, fit, pop_out, strict=True):
            key = (rb.input_terms.tobytes(), int(o))
            rec = seen.setdefault(key, {"rulebase": rb, "fitness": []})
            rec["fitness"].append(float(f))
        best = int(np.argmax(fit))
        log(f"generation {gen:2d}: best {fit[best]:7.1f}  mean {fit.mean():7.1f}"
            + (f"  reaching 16 checkpoints ~{int(np.sum(fit > 7500))}/{population}"
               if eq18 else ""))
        if gen == generations:
            break
        order = np.argsort(-fit)
        children_bits = [pop_bits[order[0]].copy(), pop_bits[order[1]].copy()]
        children_out = [pop_out[order[0]], pop_out[order[1]]]
        while len(children_bits) < population:
            pa, pb = (max(rng.integers(0, population, 2), key=lambda i: fit[i])
                      for _ in range(2))
            a, b = pop_bits[pa].copy(), pop_bits[pb].copy()
            oa, ob = pop_out[pa], pop_out[pb]
            if rng.random() < 0.5:
                i, j = sorted(rng.choice(n_bits + 1, 2, replace=False))
                a[i:j], b[i:j] = pop_bits[pb][i:j], pop_bits[pa][i:j]
                if rng.random() < 0.5:
                    oa, ob = ob, oa
            for child, o in ((a, oa), (b, ob)):
                flip = rng.random(n_bits) < mut_bit
                child[flip] ^= 1
                if rng.random() < 0.05:
                    o = rng.integers(0, len(allowed))
                children_bits.append(child)
                children_out.append(o)
        pop_bits = np.array(children_bits[:population])
        pop_out = np.array(children_out[:population])
    return list(seen.values())


def world_check(rb: RuleBase, seeds: int, steps: int = 5000, no_rule: str = "zero",
                worlds=WORLDS) -> dict[str, dict]:
    """Per world: goal share, mean checkpoints, mean collisions over noise seeds 0..S-1."""
    from controllers import FuzzyPopulation

    out = {}
    for w in worlds:
        traces = simulate_population(load_world(ROOT / "worlds" / f"{w}.json"),
                                     FuzzyPopulation([rb] * seeds, no_rule=no_rule),
                                     list(range(seeds)), steps, True, record=False)
        goal = [t.goal_step for t in traces if t.reached_goal]
        out[w] = {"goal_share": len(goal) / seeds,
                  "goal_step_mean": float(np.mean(goal)) if goal else None,
                  "checkpoints_mean": float(np.mean([t.checkpoints for t in traces])),
                  "collisions_mean": float(np.mean([t.collision_steps for t in traces])),
                  "collisions_max": int(max(t.collision_steps for t in traces))}
    return out


def describe(rb: RuleBase) -> dict:
    """Grid indices of every variable's two breakpoints."""
    def k(v, grid):
        return [int(np.flatnonzero(grid == v)[0])]

    inputs = {f"d{i}": k(rb.input_terms[i, 0, 2], IN_GRID) + k(rb.input_terms[i, 3, 0], IN_GRID)
              for i in range(8)}
    outputs = {f"v{o}": k(rb.output_terms[o, 0, 2], OUT_GRID)
               + k(rb.output_terms[o, 3, 0], OUT_GRID) for o in range(2)}
    return {**inputs, **outputs}


def cmd_search(args: argparse.Namespace) -> None:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    allowed = allowed_outputs()
    print("output partitions allowed:", allowed)
    t0 = time.process_time()
    records = run_ga(args.population, args.generations, args.steps, args.seeds, args.seed,
                     allowed)
    print(f"GA: {time.process_time() - t0:.0f} s CPU, {len(records)} distinct individuals")
    rows = [{"breakpoints": describe(r["rulebase"]), "fitness": r["fitness"]} for r in records]
    rows.sort(key=lambda r: -min(r["fitness"]))
    path = out / f"candidates-seed{args.seed}.json"
    path.write_text(json.dumps(rows, indent=0))
    print(f"wrote {path}")


def rulebase_of(breakpoints: dict) -> RuleBase:
    """Table II's rules with the partitions given as grid indices {"d0": [ka, kb], ...}."""
    return RuleBase.from_breakpoints(
        [tuple(IN_GRID[k] for k in breakpoints[f"d{i}"]) for i in range(8)],
        [tuple(OUT_GRID[k] for k in breakpoints[v]) for v in ("v0", "v1")], table2_rules())


def behaviour(rb: RuleBase, seed: int = 0, steps: int = 5000) -> dict:
    """The state model of one training run, reduced to what the target asks about.

    carry: share of steps in Corridor Passing, Wall Following or Collision Avoidance
    (the shipped state names); other: share of steps where rule 1, 3, 4 or 6 fires;
    toggles: direct switches between Corridor Passing's Turn Left and Turn Right.
    """
    from controllers.analysis import StateModel, StateNames
    from khepsim import simulate

    names = StateNames.load(ROOT / "controllers" / "rulesets" / "table2_states.json")
    ctl = FuzzyController(rb)
    tr = simulate(load_world(ROOT / "worlds" / "training.json"), ctl, steps, seed)
    fire = ctl.firing_strength(tr.readings)
    states = StateModel.from_trace(fire, tr.commands, names, detail="rules")
    sub = StateModel.from_trace(fire, tr.commands, names)
    share = {s.label: s.share for s in states.states}
    subshare = {s.label: s.share for s in sub.states}
    left, right = "Corridor Passing / turn left", "Corridor Passing / turn right"
    toggles = sum(t.count for t in sub.transitions if {t.source, t.target} == {left, right})
    return {
        "goal_step": tr.goal_step, "collisions": tr.collision_steps,
        "carry": sum(share.get(k, 0.0) for k in
                     ("Corridor Passing", "Wall Following", "Collision Avoidance")),
        "shares": share, "cp_left": subshare.get(left, 0.0), "cp_right": subshare.get(right, 0.0),
        "toggles": toggles, "no_rule": share.get("no rule", 0.0),
        "other": float((fire[:, [0, 2, 3, 5]] > 0).any(axis=1).mean()),
    }


def cmd_select(args: argparse.Namespace) -> None:
    """Among the GA's individuals that reached the goal in every evaluation, rank by the
    target's state model, then check the best in all three worlds and knock out rule 7."""
    from controllers.analysis import knockout

    t0 = time.process_time()
    pool = []
    for path in args.candidates:
        pool += [r for r in json.loads(Path(path).read_text()) if min(r["fitness"]) > 7500]
    print(f"{len(pool)} candidates reached the goal in every GA evaluation")
    scored = []
    for r in pool:
        b = behaviour(rulebase_of(r["breakpoints"]))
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
        rb = rulebase_of(r["breakpoints"])
        res = world_check(rb, args.check_seeds)
        rows = knockout(load_world(ROOT / "worlds" / "training.json"), rb,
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
    save_rules(rulebase_of(chosen["breakpoints"]), out / "best.rules")
    print(f"chosen: {chosen['breakpoints']} -> {out / 'best.rules'}; "
          f"{time.process_time() - t0:.0f} s CPU")


def cmd_check(args: argparse.Namespace) -> None:
    rb = load_rulebase(args.rules)
    print(json.dumps(describe(rb)))
    res = world_check(rb, args.seeds, args.steps, args.no_rule)
    for w, v in res.items():
        print(f"{w}: goal {v['goal_share']:.0%} (mean step {v['goal_step_mean']}), "
              f"checkpoints {v['checkpoints_mean']:.1f}, collisions mean "
              f"{v['collisions_mean']:.1f} max {v['collisions_max']}")
    for rounding in ROUNDINGS:
        met = statements_met(rb.output_terms, rounding)
        print(f"{rounding}: meets {[k for k, ok in met.items() if ok]}, "
              f"not {[k for k, ok in met.items() if not ok]}")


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
