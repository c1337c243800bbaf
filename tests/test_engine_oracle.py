"""The fast engine against the scikit-fuzzy oracle (docs/model.md: skfuzzy is the spec).

1000 random genomes x 20 readings each: 0, 1023, every input breakpoint, mixtures of
them, readings aimed into the supports of one to three rules (so that several rules fire
and cut levels cross, where the exact centroid is delicate) and uniform random ones.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from controllers import FuzzyController, Rule, RuleBase, decode_genome, random_genome

N_GENOMES = 1000
N_READINGS = 20
TOL = 1e-6


def oracle_readings(rb: RuleBase, rng: np.random.Generator) -> np.ndarray:
    """(20, 8) readings for one rule base."""
    a, b = rb.input_terms[:, 0, 2], rb.input_terms[:, 3, 0]  # the two breakpoints per input
    rows = [np.zeros(8), np.full(8, 1023.0), a.copy(), b.copy()]
    choices = np.stack([np.zeros(8), a, b, np.full(8, 1023.0)])
    for _ in range(2):
        rows.append(choices[rng.integers(0, 4, 8), np.arange(8)])
    for _ in range(8):
        x = rng.uniform(0, 1023, 8)
        if rb.rules:
            k = int(rng.integers(1, min(3, rb.n_rules) + 1))
            for r in rng.choice(rb.n_rules, size=k, replace=False):
                for i, t in rb.rules[r].conditions:
                    lo, peak, hi = rb.input_terms[i, t]
                    x[i] = peak if rng.random() < 0.15 else rng.uniform(lo, hi)
        rows.append(x)
    rows += list(rng.uniform(0, 1023, (N_READINGS - len(rows), 8)))
    return np.array(rows)


def compare_chunk(seed: int, n: int) -> dict:
    """Compare engine (both methods) and skfuzzy on n genomes; summary statistics."""
    from controllers.skfuzzy_system import SkfuzzyController

    rng = np.random.default_rng(seed)
    stats = {"cmd": 0.0, "cmd_general": 0.0, "firing": 0.0, "fired": 0, "silent": 0,
             "silent_nonzero": 0, "rows": 0, "worst": None}
    for _ in range(n):
        rb = decode_genome(random_genome(rng))
        x = oracle_readings(rb, rng)
        v, w = FuzzyController(rb).evaluate(x)
        vg = FuzzyController(rb, method="general")(x)
        sk = SkfuzzyController(rb)
        for k in range(len(x)):
            v_sk, w_sk = sk.evaluate(x[k])
            d = float(np.max(np.abs(v[k] - v_sk)))
            if d > stats["cmd"]:
                stats["cmd"], stats["worst"] = d, (rb, x[k].tolist(), v[k].tolist(),
                                                   v_sk.tolist())
            stats["cmd_general"] = max(stats["cmd_general"], float(np.max(np.abs(vg[k] - v_sk))))
            if w_sk.size:
                stats["firing"] = max(stats["firing"], float(np.max(np.abs(w[k] - w_sk))))
            if w_sk.size and w_sk.max() > 0:
                stats["fired"] += 1
            else:
                stats["silent"] += 1
                stats["silent_nonzero"] += int(np.any(v[k] != 0) or np.any(v_sk != 0))
            stats["rows"] += 1
        sk.close()  # skfuzzy would keep every system alive otherwise (issue #245)
    return stats


@pytest.fixture(scope="module")
def oracle_stats() -> dict:
    # skfuzzy needs ~30 ms per genome here; use the second core if there is one
    workers = min(2, os.cpu_count() or 1)
    seeds = np.random.SeedSequence(20240611).spawn(workers)
    sizes = [N_GENOMES // workers + (k < N_GENOMES % workers) for k in range(workers)]
    t0 = time.perf_counter()
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            parts = list(pool.map(compare_chunk, [int(s.generate_state(1)[0]) for s in seeds],
                                  sizes))
    else:
        parts = [compare_chunk(int(seeds[0].generate_state(1)[0]), N_GENOMES)]
    total = {k: (max(p[k] for p in parts) if k in ("cmd", "cmd_general", "firing")
                 else sum(p[k] for p in parts)) for k in parts[0] if k != "worst"}
    total["worst"] = max(parts, key=lambda p: p["cmd"])["worst"]
    total["seconds"] = time.perf_counter() - t0
    print(f"\noracle: {N_GENOMES} genomes x {N_READINGS} readings in {total['seconds']:.1f} s, "
          f"max |diff| {total['cmd']:.2e} (general {total['cmd_general']:.2e}), "
          f"{total['fired']} rows with a rule firing, {total['silent']} silent")
    return total


def test_oracle_covers_the_requested_cases(oracle_stats):
    assert oracle_stats["rows"] == N_GENOMES * N_READINGS
    assert oracle_stats["fired"] > 0.4 * oracle_stats["rows"]
    assert oracle_stats["silent"] > 0


def test_engine_equals_skfuzzy(oracle_stats):
    assert oracle_stats["cmd"] < TOL, oracle_stats["worst"]


def test_general_method_equals_skfuzzy(oracle_stats):
    assert oracle_stats["cmd_general"] < TOL


def test_firing_strengths_equal_skfuzzy(oracle_stats):
    assert oracle_stats["firing"] < 1e-12


def test_no_rule_fires_gives_zero_in_both(oracle_stats):
    assert oracle_stats["silent_nonzero"] == 0


def test_no_rule_fires_constructed():
    from controllers.skfuzzy_system import SkfuzzyController

    rb = decode_genome(random_genome(5))
    rb = RuleBase(rb.input_terms, rb.output_terms,
                  (Rule(((0, 3), (3, 3)), (3, 0)), Rule(((5, 0),), (1, 2))))
    x = np.zeros(8)
    x[5] = 1023.0  # d0 is not VC and d5 is not VF: nothing fires
    for ctrl in (FuzzyController(rb), FuzzyController(rb, method="general"),
                 SkfuzzyController(rb)):
        out = ctrl(x)
        assert out.shape == (2,) and np.all(out == 0.0)


def random_triangles(rng: np.random.Generator, lo: float, hi: float, n: int) -> np.ndarray:
    """n (4, 3) arrays of arbitrary triangles: overlapping, gaps, shoulders anywhere."""
    grid = np.linspace(lo, hi, 9)  # shared corners make coincidences likely
    out = np.empty((n, 4, 3))
    for v in range(n):
        for t in range(4):
            while True:
                pts = np.sort(np.where(rng.random(3) < 0.4, rng.choice(grid, 3),
                                       rng.uniform(lo, hi, 3)))
                if rng.random() < 0.2:
                    pts[1] = pts[0]  # left shoulder
                elif rng.random() < 0.2:
                    pts[1] = pts[2]  # right shoulder
                if pts[0] < pts[2]:
                    break
            out[v, t] = pts
    return out


def test_arbitrary_triangles_equal_skfuzzy():
    """Hand-written rule bases (general method) against skfuzzy, shoulders included."""
    from controllers.skfuzzy_system import SkfuzzyController

    rng = np.random.default_rng(11)
    worst, fired = 0.0, 0
    for _ in range(60):
        base = decode_genome(random_genome(rng))
        rb = RuleBase(random_triangles(rng, 0, 1023, 8), random_triangles(rng, -10, 10, 2),
                      base.rules)
        ctrl, sk = FuzzyController(rb), SkfuzzyController(rb)
        assert ctrl.method == "general"
        x = oracle_readings(rb, rng)[:10]
        v = ctrl(x)
        for k in range(len(x)):
            v_sk, w_sk = sk.evaluate(x[k])
            worst = max(worst, float(np.max(np.abs(v[k] - v_sk))))
            fired += int(w_sk.size > 0 and w_sk.max() > 0)
    assert fired > 150
    assert worst < TOL


def test_plain_skfuzzy_is_not_exact():
    """Why to_skfuzzy adds auxiliary terms: without them skfuzzy misses the kinks where
    one term's edge meets another term's cut level, and its centroid is off."""
    from controllers.skfuzzy_system import SkfuzzyController

    # BH cut at 0.3 meets the rising edge of B (cut 0.8) inside the segment [-10, -7]
    terms = np.array([[-10, -10, -4], [-10, -4, 2], [-4, 2, 10], [2, 10, 10]], dtype=float)
    rb = RuleBase(decode_genome("0" * 350).input_terms,
                  np.stack([terms, terms]),
                  (Rule(((0, 0),), (0, 0)), Rule(((1, 0),), (1, 1))))
    x = np.zeros(8)
    x[0] = 0.7 * rb.input_terms[0, 0, 2]  # VF membership 0.3
    x[1] = 0.2 * rb.input_terms[1, 0, 2]  # VF membership 0.8
    exact = SkfuzzyController(rb)(x)
    plain = SkfuzzyController(rb, exact=False)(x)
    np.testing.assert_allclose(FuzzyController(rb)(x), exact, atol=1e-12)
    assert np.max(np.abs(plain - exact)) > 1e-3


def test_close_releases_skfuzzy_state():
    from skfuzzy.control.term import Term

    from controllers.skfuzzy_system import SkfuzzyController

    data = vars(Term)["membership_value"].data
    before = len(data)
    sk = SkfuzzyController(decode_genome(random_genome(8)))
    sk(np.full(8, 300.0))
    assert len(data) > before
    sk.close()
    assert len(data) == before
