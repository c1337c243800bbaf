"""Inference speed: the fast engine against scikit-fuzzy's compute(), in one run.

    python benchmarks/bench_inference.py [--n 200] [--sk-rulebases 20] [--sk-readings 10]

N random rule bases with all 10 genome rules active (each with at least one condition)
are evaluated as one FuzzyPopulation on fresh random readings; the same kind of rule
bases are run through skfuzzy, one ControlSystemSimulation.compute() per controller-step,
each on a new reading (skfuzzy caches repeated inputs). Reported: controller-steps per
second of each and the ratio (target: engine >= 10,000 x skfuzzy's stock compute()).

skfuzzy variants: "stock" is a plain ControlSystem of the rule base (to_skfuzzy with
exact=False, cache_rule_order=False); "oracle" is what the tests compare against
(auxiliary terms for an exact centroid, rule order cached).
"""

from __future__ import annotations

import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from controllers import FuzzyController, FuzzyPopulation, decode_genome, random_genome  # noqa: E402
from controllers.genome import (  # noqa: E402
    ACTIVE_BIT,
    INPUT_FIELD_BITS,
    MAX_RULES,
    TOGGLE_BIT,
    V0_OFFSET,
    rule_start,
)
from khepsim.options import OneLineParser, command  # noqa: E402


def full_genomes(rng: np.random.Generator, n: int) -> np.ndarray:
    """n random genomes whose ten rules are all active and have a condition."""
    g = random_genome(rng, n=n)
    for s in range(MAX_RULES):
        base = rule_start(s)
        g[:, base + ACTIVE_BIT] = 1
        toggles = g[:, base + TOGGLE_BIT: base + V0_OFFSET: INPUT_FIELD_BITS]
        empty = ~toggles.any(axis=1)
        g[empty, base + TOGGLE_BIT + INPUT_FIELD_BITS * rng.integers(0, 8, int(empty.sum()))] = 1
    return g


def time_calls(fn, args: list, min_seconds: float) -> float:
    """Best seconds per call over repeated passes through args."""
    best, spent = np.inf, 0.0
    while spent < min_seconds:
        t0 = time.perf_counter()
        for a in args:
            fn(a)
        dt = time.perf_counter() - t0
        spent += dt
        best = min(best, dt / len(args))
    return best


def time_skfuzzy(rulebases, readings: np.ndarray, exact: bool, cached: bool) -> float:
    """Seconds per compute(), averaged over every rule base and reading."""
    from controllers.skfuzzy_system import SkfuzzyController

    total, count = 0.0, 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for k, rb in enumerate(rulebases):
            ctrl = SkfuzzyController(rb, exact=exact, cache_rule_order=cached)
            ctrl(readings[k, 0])  # first call builds skfuzzy's caches
            t0 = time.perf_counter()
            for x in readings[k, 1:]:
                ctrl(x)
            total += time.perf_counter() - t0
            count += readings.shape[1] - 1
            ctrl.close()
    return total / count


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@command
def main() -> None:
    ap = OneLineParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200, help="rule bases in the population")
    ap.add_argument("--sk-rulebases", type=int, default=20, help="rule bases run by skfuzzy")
    ap.add_argument("--sk-readings", type=int, default=11, help="computes per rule base")
    ap.add_argument("--seconds", type=float, default=3.0, help="engine timing budget")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    rng = np.random.default_rng(args.seed)
    genomes = full_genomes(rng, args.n)
    pop = FuzzyPopulation.from_genomes(genomes)
    assert all(n == MAX_RULES for n in pop.n_rules)
    batches = [rng.uniform(0, 1023, (args.n, 8)) for _ in range(64)]
    t_pop = time_calls(pop, batches, args.seconds)
    general = FuzzyPopulation(pop.rulebases, method="general")
    t_gen = time_calls(general, batches, args.seconds / 3)
    single = FuzzyController(pop.rulebases[0])
    t_one = time_calls(single, list(batches[0]), args.seconds / 3)

    rbs = [decode_genome(g) for g in genomes[: args.sk_rulebases]]
    sk_x = rng.uniform(0, 1023, (len(rbs), args.sk_readings, 8))
    t_stock = time_skfuzzy(rbs, sk_x, exact=False, cached=False)
    t_oracle = time_skfuzzy(rbs, sk_x, exact=True, cached=True)

    per_step = t_pop / args.n
    print(f"machine: {cpu_name()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    print(f"{args.n} rule bases x {MAX_RULES} active rules, method {pop.method!r}\n")
    rows = [
        ("engine, population call (partition)", t_pop, per_step),
        ("engine, population call (general)", t_gen, t_gen / args.n),
        ("engine, single robot call", t_one, t_one),
        ("skfuzzy stock compute()", t_stock, t_stock),
        ("skfuzzy oracle compute()", t_oracle, t_oracle),
    ]
    print(f"{'':38s} {'s/call':>10s} {'steps/s':>12s} {'engine x':>10s}")
    for name, per_call, step in rows:
        print(f"{name:38s} {per_call:10.3e} {1 / step:12.4g} {step / per_step:10.1f}")
    ratio = t_stock / per_step
    print(f"\nengine vs skfuzzy stock compute(), per controller-step: {ratio:,.0f} x "
          f"(target >= 10,000 x: {'met' if ratio >= 1e4 else 'NOT met'})")
    print(f"engine vs skfuzzy oracle compute(): {t_oracle / per_step:,.0f} x")


if __name__ == "__main__":
    main()
