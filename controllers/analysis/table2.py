"""Recovering the membership functions of the paper's Table II (docs/table2.md).

The paper gives Table II's seven rules but not its membership functions (Fig. 14 is not
in the text). This module holds what ``scripts/recover_table2.py`` and
``scripts/table2_toggle.py`` share: the genome's grid of breakpoints, part (a)'s
statements about rules 2 and 5 firing alone (section VI-A, Fig. 20), Table II rule bases
from grid indices, the state-model numbers the recovery aims at, the check in the three
worlds, and the small GA of the recovery searches (`run_ga`).

Grid indices k = 0..8 name the genome's grid points of a universe (``IN_GRID`` of
[0, 1023], ``OUT_GRID`` of [-10, 10]); a partition is a pair (k_a, k_b) of a variable's
two breakpoints. Wheel speeds in Khepera units (v0 LEFT, v1 RIGHT), activations in [0, 1].

Public API:
    IN_GRID, OUT_GRID, PAIRS, WORLDS, ALPHAS, ALPHAS_RULE5, ROUNDINGS, STATEMENTS
    table2_rules()                         the seven rules of the shipped table2.rules
    statements_met(output_terms, rounding) which of STATEMENTS the output terms meet
    output_terms_of(v0, v1), constraint_table(), allowed_outputs(rows)   part (a)
    grid_breakpoints(rb), rulebase_from_grid(breakpoints), build_rulebase(bits, outputs)
    state_measures(firing, commands, names), behaviour(rb, seed, steps)   the target's
        numbers of one training run
    world_check(rb, seeds, ...)            goal share, checkpoints, collisions per world
    run_ga(population, generations, seed, allowed, score, ...)   the recovery's GA
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from functools import lru_cache

import numpy as np

from khepsim import load_world, simulate, simulate_population

from ..engine import FuzzyController, FuzzyPopulation
from ..genome import decode_breakpoints
from ..loader import RULESETS_DIR, load_rulebase
from ..rulebase import INPUT_UNIVERSE, OUTPUT_UNIVERSE, RuleBase, grid_points
from .section6 import rule_alone_speeds
from .state_model import StateModel
from .statenames import StateNames

__all__ = [
    "ALPHAS", "ALPHAS_RULE5", "IN_GRID", "OUT_GRID", "PAIRS", "ROUNDINGS", "STATEMENTS",
    "WORLDS", "allowed_outputs", "behaviour", "build_rulebase", "constraint_table",
    "grid_breakpoints", "output_terms_of", "rulebase_from_grid", "run_ga",
    "state_measures", "statements_met", "table2_rules", "world_check",
]

IN_GRID = grid_points(*INPUT_UNIVERSE)
OUT_GRID = grid_points(*OUTPUT_UNIVERSE)
PAIRS = [(p, q) for p in range(1, 9) for q in range(p + 1, 9)]  # grid indices, 28 pairs
WORLDS = ("training", "new1", "new2")
NAMED = ("Corridor Passing", "Wall Following", "Collision Avoidance")
LEFT, RIGHT = "Corridor Passing / turn left", "Corridor Passing / turn right"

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


@lru_cache(maxsize=1)
def _shipped() -> RuleBase:
    return load_rulebase(RULESETS_DIR / "table2.rules")


def table2_rules() -> tuple:
    """The seven rules of Table II (those of ``controllers/rulesets/table2.rules``)."""
    return _shipped().rules


def statements_met(output_terms: np.ndarray, rounding: str) -> dict[str, bool]:
    """Which of STATEMENTS the output terms (2, 4, 3) meet under a rounding.

    The speeds are `rule_alone_speeds` of Table II's rules with these output terms: rules
    2 and 5 read d4 alone, so only their activation, not the input terms, matters.
    """
    rnd = ROUNDINGS[rounding]
    shipped = _shipped()
    rb = RuleBase(shipped.input_terms, np.asarray(output_terms), shipped.rules)
    v = rule_alone_speeds(rb, 2, ALPHAS)
    left, right = rnd(v[:, 0]), rnd(v[:, 1])
    v5 = rnd(rule_alone_speeds(rb, 5, ALPHAS_RULE5))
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


# --- Table II rule bases from grid indices ------------------------------------------------

def build_rulebase(input_bits: np.ndarray, outputs: tuple[tuple[int, int], ...]) -> RuleBase:
    """Table II's rules with inputs from 48 genome bits and outputs from grid pairs."""
    inp = [decode_breakpoints(input_bits[6 * i: 6 * i + 6]) for i in range(8)]
    return RuleBase.from_breakpoints(
        [(IN_GRID[a], IN_GRID[b]) for a, b in inp],
        [(OUT_GRID[a], OUT_GRID[b]) for a, b in outputs], table2_rules())


def grid_breakpoints(rb: RuleBase) -> dict[str, list[int]]:
    """Grid indices of every variable's two breakpoints: {"d0": [ka, kb], ..., "v1": ...}."""
    def k(v, grid):
        return [int(np.flatnonzero(grid == v)[0])]

    inputs = {f"d{i}": k(rb.input_terms[i, 0, 2], IN_GRID) + k(rb.input_terms[i, 3, 0], IN_GRID)
              for i in range(8)}
    outputs = {f"v{o}": k(rb.output_terms[o, 0, 2], OUT_GRID)
               + k(rb.output_terms[o, 3, 0], OUT_GRID) for o in range(2)}
    return {**inputs, **outputs}


def rulebase_from_grid(breakpoints: dict) -> RuleBase:
    """Table II's rules with the partitions given as grid indices {"d0": [ka, kb], ...}
    (`grid_breakpoints`' form)."""
    return RuleBase.from_breakpoints(
        [tuple(IN_GRID[k] for k in breakpoints[f"d{i}"]) for i in range(8)],
        [tuple(OUT_GRID[k] for k in breakpoints[v]) for v in ("v0", "v1")], table2_rules())


# --- what the recovery aims at --------------------------------------------------------------

def state_measures(firing: np.ndarray, commands: np.ndarray, names: StateNames) -> dict:
    """The target's numbers of one run (firing (T, 7), commands (T, 2)): carry, the share
    of steps in Corridor Passing, Wall Following or Collision Avoidance; other, the share
    with rule 1, 3, 4 or 6 firing; no_rule, the share with no rule firing; cp_left and
    cp_right, Corridor Passing's Turn Left and Turn Right shares; toggles, the direct
    switches between those two (Fig. 18)."""
    coarse = StateModel.from_trace(firing, commands, names, detail="rules")
    fine = StateModel.from_trace(firing, commands, names)
    share = {s.label: s.share for s in coarse.states}
    sub = {s.label: s.share for s in fine.states}
    return {"carry": sum(share.get(k, 0.0) for k in NAMED),
            "other": float((firing[:, [0, 2, 3, 5]] > 0).any(axis=1).mean()),
            "no_rule": share.get("no rule", 0.0),
            "cp_left": sub.get(LEFT, 0.0), "cp_right": sub.get(RIGHT, 0.0),
            "toggles": sum(t.count for t in fine.transitions
                           if {t.source, t.target} == {LEFT, RIGHT})}


def behaviour(rb: RuleBase, seed: int = 0, steps: int = 5000) -> dict:
    """One training run (noise ``seed``) reduced by the state model with the shipped state
    names: goal_step, collisions, shares (of the states) and `state_measures`."""
    names = StateNames.load(RULESETS_DIR / "table2_states.json")
    ctl = FuzzyController(rb)
    tr = simulate(load_world("training"), ctl, steps, seed)
    fire = ctl.firing_strength(tr.readings)
    states = StateModel.from_trace(fire, tr.commands, names, detail="rules")
    m = state_measures(fire, tr.commands, names)
    return {"goal_step": tr.goal_step, "collisions": tr.collision_steps, "carry": m["carry"],
            "shares": {s.label: s.share for s in states.states},
            **{k: m[k] for k in ("cp_left", "cp_right", "toggles", "no_rule", "other")}}


def world_check(rb: RuleBase, seeds: int, steps: int = 5000, no_rule: str = "zero",
                worlds: Sequence[str] = WORLDS) -> dict[str, dict]:
    """Per world: goal share, mean checkpoints, mean collisions over noise seeds 0..S-1."""
    out = {}
    for w in worlds:
        traces = simulate_population(load_world(w),
                                     FuzzyPopulation([rb] * seeds, no_rule=no_rule),
                                     list(range(seeds)), steps, True, record=False)
        goal = [t.goal_step for t in traces if t.reached_goal]
        out[w] = {"goal_share": len(goal) / seeds,
                  "goal_step_mean": float(np.mean(goal)) if goal else None,
                  "checkpoints_mean": float(np.mean([t.checkpoints for t in traces])),
                  "collisions_mean": float(np.mean([t.collision_steps for t in traces])),
                  "collisions_max": int(max(t.collision_steps for t in traces))}
    return out


# --- the recovery's GA ----------------------------------------------------------------------

def run_ga(population: int, generations: int, seed: int, allowed: Sequence,
           score: Callable[[list[RuleBase], int], Sequence[float]],
           log: Callable[[str], None] = print,
           note: Callable[[np.ndarray], str] = lambda fit: "",
           init: Sequence[tuple[np.ndarray, int]] = ()) -> list[dict]:
    """Tournament-2 GA with two-point crossover (0.5), per-bit mutation, elite 2, over
    Table II rule bases: 48 input bits (the genome's encoding) plus an index into
    ``allowed`` (output partitions, as `allowed_outputs`). Not `evolution.ga`: that one
    evolves all 60 membership bits with eq. (18) only, and cannot hold the outputs to
    part (a)'s partitions nor take another fitness (scripts/recover_table2.py).

    score(rulebases, generation) -> fitness per rule base (higher is better). log gets a
    line per generation, ending in note(fitness). init: (48 input bits, output index)
    pairs that replace the first random individuals (the random draw is the same with or
    without them). Returns every distinct individual evaluated, with its fitness history
    ({"rulebase", "fitness": [...]}).
    """
    rng = np.random.default_rng(seed)
    n_bits = 48
    pop_bits = rng.integers(0, 2, size=(population, n_bits), dtype=np.uint8)
    pop_out = rng.integers(0, len(allowed), size=population)
    for i, (bits, o) in enumerate(init):
        pop_bits[i], pop_out[i] = bits, o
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
        log(f"generation {gen:2d}: best {fit[best]:7.1f}  mean {fit.mean():7.1f}" + note(fit))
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
