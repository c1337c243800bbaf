"""Look for Table II membership functions with Fig. 18's Turn Left / Turn Right toggling.

    python scripts/table2_toggle.py sweep [--out runs/table2_toggle] [--chunk 98]
    python scripts/table2_toggle.py ga [--out runs/table2_toggle] [--population 48] ...
    python scripts/table2_toggle.py check runs/table2_toggle/sweep.json [--top 8]

``sweep``: every grid partition of d4 and of d5 (28 x 28; rules 2, 3, 5, 6, 7 read d4,
rules 1 and 7 read d5), with the shipped output partitions (``--all-outputs``: each of
part (a)'s toggle partitions, ``controllers.analysis.table2.allowed_outputs``), the other
inputs as in the shipped ``table2.rules``; one training run each (noise seed 0, 5000
steps), all robots of a chunk in one batch, reduced by the analyser's state model
(``controllers.analysis.table2.state_measures``): goal, the share carried by the three
named states, the share of steps with rule 1, 3, 4 or 6, the share with no rule firing,
Corridor Passing's Turn Left and Turn Right shares and the direct switches between them.
``ga``: all 48 input bits free (outputs among part (a)'s toggle partitions), the GA of
scripts/recover_table2.py (``controllers.analysis.table2.run_ga``) with a fitness that is
the toggling itself, measured the same way, under the rest of the target as penalties
(``ga_fitness``); it writes ga.json in the same row format. ``check``: the best by
switches among those that meet the rest of the target on seed 0, on noise seeds 0-9 in
training, new1 and new2, and with rule 7 knocked out. Results are JSON, written
atomically.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from controllers import (
    RULESETS_DIR,
    FuzzyController,
    FuzzyPopulation,
    RuleBase,
    encode_genome,
    load_rulebase,
)
from controllers.analysis import StateNames, drop_rule, knockout
from controllers.analysis import table2 as t2
from khepsim import load_world, simulate_population
from khepsim.atomic import write_text_atomic
from khepsim.options import OneLineParser, command


def variant(base: RuleBase, d4: tuple[int, int], d5: tuple[int, int],
            outputs: tuple[tuple[int, int], ...]) -> RuleBase:
    """``base`` with d4's and d5's breakpoints at grid points d4, d5 and the outputs."""
    bp = t2.grid_breakpoints(base)
    bp["d4"], bp["d5"] = list(d4), list(d5)
    bp["v0"], bp["v1"] = list(outputs[0]), list(outputs[1])
    return t2.rulebase_from_grid(bp)


def cmd_sweep(args) -> None:
    base = load_rulebase(RULESETS_DIR / "table2.rules")
    names = StateNames.load(RULESETS_DIR / "table2_states.json")
    world = load_world("training")
    bp = t2.grid_breakpoints(base)
    outputs = (t2.allowed_outputs() if args.all_outputs
               else [(tuple(bp["v0"]), tuple(bp["v1"]))])
    combos = [(d4, d5, o) for o in outputs for d4 in t2.PAIRS for d5 in t2.PAIRS]
    rows = []
    for i in range(0, len(combos), args.chunk):
        part = combos[i:i + args.chunk]
        rbs = [variant(base, *c) for c in part]
        traces = simulate_population(world, FuzzyPopulation(rbs), [0] * len(rbs), 5000, True)
        for (d4, d5, o), rb, tr in zip(part, rbs, traces, strict=True):
            fire = FuzzyController(rb).firing_strength(tr.readings).reshape(-1, rb.n_rules)
            rows.append({"d4": d4, "d5": d5, "outputs": o, "goal_step": tr.goal_step,
                         "collisions": tr.collision_steps,
                         **t2.state_measures(fire, tr.commands, names)})
        print(f"{len(rows)}/{len(combos)} ({time.process_time():.0f} s CPU)", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "sweep.json", json.dumps(rows, indent=0))
    print(f"wrote {out / 'sweep.json'}")


def meets_seed0(r: dict) -> bool:
    """The target's single-run part: goal, the named states carry >= 95 %, rules 1, 3, 4,
    6 fire in <= 2 % of the steps."""
    return r["goal_step"] is not None and r["carry"] >= 0.95 and r["other"] <= 0.02


# --- ga: the toggling as the fitness ------------------------------------------------------

# The target's limits on one training run besides the goal: the three named states carry
# >= 95 % of the steps, rules 1, 3, 4, 6 fire in <= 2 %, no rule fires in <= 2 %.
CARRY_MIN, OTHER_MAX, NO_RULE_MAX = 0.95, 0.02, 0.02


def violation(r: dict) -> float:
    """How far one recorded training run is from the single-run target (0: meets it).

    1 for a missed goal, plus 10 per unit of share beyond each limit, so a run 5 % short
    of the carry counts half a missed goal: the GA can climb towards the target.
    """
    return ((r["goal_step"] is None) + 10 * (max(0.0, CARRY_MIN - r["carry"])
            + max(0.0, r["other"] - OTHER_MAX) + max(0.0, r["no_rule"] - NO_RULE_MAX)))


def toggling(r: dict) -> float:
    """Fig. 18 in one number: direct Turn Left <-> Turn Right switches in Corridor
    Passing, plus 2 per 1 % of the steps in Turn Left (the rare substate), each capped so
    that neither alone runs away with the search."""
    return min(r["toggles"], 40) + 200 * min(r["cp_left"], 0.05)


def ga_fitness(runs: list[dict], others_missed: int, without7_goal: bool) -> float:
    """One individual's fitness: its worst toggling over the training seeds, minus 50
    per unit of its worst violation; where it meets the single-run target, minus 25 for
    each goal missed in new1 / new2 and 25 if it still reaches the goal without rule 7
    (Fig. 25: rule 7 gets the robot round the corner)."""
    penalty = max(violation(r) for r in runs) + 0.5 * (others_missed + without7_goal)
    return min(toggling(r) for r in runs) - 50 * penalty


class ToggleScore:
    """``run_ga``'s score: a generation's new rule bases in one batch per world.

    Each rule base is run in training on the fixed noise seeds (recorded, reduced by the
    state model: ``state_measures``); the ones that meet the single-run target on every seed
    are also run, unrecorded, in new1 and new2 and without rule 7. Fixed seeds make an
    evaluation repeatable, so it is cached by the rule base (elites cost nothing).
    """

    def __init__(self, seeds: tuple[int, ...], steps: int = 5000):
        self.seeds, self.steps = seeds, steps
        self.names = StateNames.load(RULESETS_DIR / "table2_states.json")
        self.worlds = {w: load_world(w) for w in t2.WORLDS}
        self.rows: dict[bytes, dict] = {}  # the terms of every rule base seen -> its row

    def _batch(self, world: str, rbs: list[RuleBase], record: bool) -> list[list]:
        """Per rule base, its traces on every seed: all robots in one batch."""
        if not rbs:
            return []
        n = len(self.seeds)
        traces = simulate_population(self.worlds[world],
                                     FuzzyPopulation([rb for rb in rbs for _ in self.seeds]),
                                     list(self.seeds) * len(rbs), self.steps, True,
                                     record=record)
        return [traces[i * n:(i + 1) * n] for i in range(len(rbs))]

    def _row(self, rb: RuleBase, traces: list, generation: int) -> dict:
        """A rule base's row: the measures of each training run (seed 0's also flat, as
        in a sweep row, for ``check``)."""
        runs = []
        for tr in traces:
            fire = FuzzyController(rb).firing_strength(tr.readings).reshape(-1, rb.n_rules)
            runs.append({"goal_step": tr.goal_step, "collisions": tr.collision_steps,
                         **t2.state_measures(fire, tr.commands, self.names)})
        return {"breakpoints": t2.grid_breakpoints(rb), **runs[0], "runs": runs,
                "generation": generation, "missed": 0, "without7_goal": False, "rb": rb}

    def __call__(self, rbs: list[RuleBase], generation: int) -> np.ndarray:
        keys = [rb.input_terms.tobytes() + rb.output_terms.tobytes() for rb in rbs]
        new = {k: rb for k, rb in zip(keys, rbs, strict=True) if k not in self.rows}
        for (k, rb), traces in zip(new.items(), self._batch("training", list(new.values()),
                                                           True), strict=True):
            self.rows[k] = self._row(rb, traces, generation)
        # only those that meet the single-run target are worth the other three batches
        good = [self.rows[k] for k in new
                if max(violation(r) for r in self.rows[k]["runs"]) == 0]
        for w in ("new1", "new2"):
            for r, traces in zip(good, self._batch(w, [r["rb"] for r in good], False),
                                 strict=True):
                r["missed"] += sum(not tr.reached_goal for tr in traces)
        without7 = [drop_rule(r["rb"], 7) for r in good]
        for r, traces in zip(good, self._batch("training", without7, False), strict=True):
            r["without7_goal"] = any(tr.reached_goal for tr in traces)
        for k in new:
            r = self.rows[k]
            r["fitness"] = ga_fitness(r["runs"], r["missed"], r["without7_goal"])
        return np.array([self.rows[k]["fitness"] for k in keys])


def input_bits(rb: RuleBase) -> np.ndarray:
    """The 48 input bits of the genome that decode to rb's input partitions."""
    return encode_genome(rb)[:48].astype(np.uint8)


def cmd_ga(args) -> None:
    allowed = t2.allowed_outputs()
    shipped = load_rulebase(RULESETS_DIR / "table2.rules")
    bp = t2.grid_breakpoints(shipped)
    # the shipped file starts the search: it meets the target and toggles a little
    init = [(input_bits(shipped), allowed.index((tuple(bp["v0"]), tuple(bp["v1"]))))]
    score = ToggleScore(tuple(args.seeds), args.steps)
    t0 = time.process_time()
    t2.run_ga(args.population, args.generations, args.seed, allowed, score, init=init,
              log=lambda line: print(f"{line}  ({time.process_time() - t0:.0f} s CPU, "
                                     f"{len(score.rows)} distinct)", flush=True))
    rows = sorted(({k: v for k, v in r.items() if k != "rb"} for r in score.rows.values()),
                  key=lambda r: -r["fitness"])
    for r in rows[:5]:
        print(f"{r['fitness']:6.1f} {r['breakpoints']}: toggles "
              f"{[x['toggles'] for x in r['runs']]}, CP left {r['cp_left']:.3f} right "
              f"{r['cp_right']:.3f}, carry {r['carry']:.3f}, no rule {r['no_rule']:.3f}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / f"ga-seed{args.seed}.json", json.dumps(rows, indent=0))
    print(f"wrote {out / f'ga-seed{args.seed}.json'} ({time.process_time() - t0:.0f} s CPU)")


def rulebase_of_row(base: RuleBase, r: dict) -> RuleBase:
    """The rule base of a sweep row (d4, d5, outputs) or a ga row (all breakpoints)."""
    if "breakpoints" in r:
        return t2.rulebase_from_grid(r["breakpoints"])
    return variant(base, tuple(r["d4"]), tuple(r["d5"]), tuple(tuple(x) for x in r["outputs"]))


def cmd_check(args) -> None:
    base = load_rulebase(RULESETS_DIR / "table2.rules")
    rows = json.loads(Path(args.sweep).read_text())
    good = [r for r in rows if meets_seed0(r)]
    good.sort(key=lambda r: (-r["toggles"], -min(r["cp_left"], r["cp_right"])))
    print(f"{len(good)} of {len(rows)} meet the single-run target; the most toggling:")
    world = load_world("training")
    checked = []
    for r in good[:args.top]:
        rb = rulebase_of_row(base, r)
        res = t2.world_check(rb, 10)
        ko = knockout(world, rb, seeds=range(10), steps=5000)
        r = {**r, "worlds": res, "without7_goal": ko[7].goal_share,
             "without7_collisions": ko[7].collisions_mean}
        checked.append(r)
        what = (r["breakpoints"] if "breakpoints" in r
                else f"d4 {r['d4']} d5 {r['d5']} out {r['outputs']}")
        print(f"{what}: toggles {r['toggles']}, "
              f"CP left {r['cp_left']:.3f} right {r['cp_right']:.3f}, carry {r['carry']:.3f}"
              f", other {r['other']:.3f}; " + ", ".join(
                  f"{w} {v['goal_share']:.0%}" for w, v in res.items())
              + f"; without rule 7 goal {ko[7].goal_share:.0%}", flush=True)
    path = Path(args.sweep)
    write_text_atomic(path.with_name(f"checked-{path.stem}.json"), json.dumps(checked, indent=1))


@command
def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("sweep")
    s.add_argument("--out", default="runs/table2_toggle")
    s.add_argument("--chunk", type=int, default=98)
    s.add_argument("--all-outputs", action="store_true",
                   help="every toggle output partition of part (a), not only the shipped one")
    g = sub.add_parser("ga", help="GA over the 48 input bits, the toggling as fitness")
    g.add_argument("--out", default="runs/table2_toggle")
    g.add_argument("--population", type=int, default=48)
    g.add_argument("--generations", type=int, default=30)
    g.add_argument("--steps", type=int, default=5000)
    g.add_argument("--seeds", type=int, nargs="+", default=[0, 1],
                   help="training noise seeds of every evaluation (fixed)")
    g.add_argument("--seed", type=int, default=0, help="the GA's own random seed")
    c = sub.add_parser("check")
    c.add_argument("sweep")
    c.add_argument("--top", type=int, default=8)
    args = p.parse_args(argv)
    {"sweep": cmd_sweep, "ga": cmd_ga, "check": cmd_check}[args.cmd](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
