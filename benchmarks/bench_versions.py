"""Two checkouts of this project against each other, interleaved, in one run.

    git worktree add /tmp/before 7660f8b          # e.g. the code before issue 15
    python benchmarks/bench_versions.py --before /tmp/before
    python benchmarks/bench_versions.py --before /tmp/before --populations 10 200 1000 --rounds 4

Each round runs, in alternating order, one fresh process per checkout (its own
PYTHONPATH and numba cache folder) that evaluates random genomes of each population size
in one process (``SerialBackend``, 1000-step episodes, with noise, in the training world
unless ``--world``), after an untimed warm-up that loads or compiles its kernels. The best
round of each is kept, so that contention from other jobs hits both alike and the ratio
is measured in one run. Prints Markdown: robot-steps per second and after / before.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from khepsim.options import OneLineParser, command

ROOT = Path(__file__).resolve().parents[1]

# What each process runs: only APIs that every version since the batched path has (the
# task built either way: its settings became one SimulationSettings in issue 24).
_MEASURE = r"""
import json, sys, time
import numpy as np
from controllers.fitness import FitnessWeights
from controllers.genome import ACTIVE_BIT, GENOME_BITS, RULE_BITS, RULES_OFFSET
from evolution.parallel import EvalTask, SerialBackend
from khepsim import load_world
try:
    from khepsim import SimulationSettings
except ImportError:  # a checkout before issue 24: the task took the settings one by one
    SimulationSettings = None
world, steps, pops = load_world(sys.argv[1]), int(sys.argv[2]), [int(p) for p in sys.argv[3:]]
backend = SerialBackend()
def task(g, n, steps):
    if SimulationSettings is None:
        return EvalTask(world, steps, FitnessWeights(), True, g, tuple(range(n)))
    return EvalTask(world, SimulationSettings(steps=steps), FitnessWeights(), g, tuple(range(n)))
def rate(n, steps):
    g = np.random.default_rng(0).integers(0, 2, (n, GENOME_BITS), dtype=np.uint8)
    g[:, RULES_OFFSET + ACTIVE_BIT::RULE_BITS] = 1  # every rule active: full inference
    t = time.perf_counter()
    backend.run([task(g, n, steps)])
    return n * steps / (time.perf_counter() - t)
rate(4, 20)
print(json.dumps({n: rate(n, steps) for n in pops}))
"""


def measure(checkout: Path, cache: Path, world: str, steps: int, pops: list[int]) -> dict:
    """Robot-steps/s per population of one fresh process of ``checkout``."""
    env = dict(os.environ, PYTHONPATH=str(checkout), NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, "-c", _MEASURE, world, str(steps), *map(str, pops)],
                         env=env, cwd=checkout, check=True, capture_output=True, text=True)
    return {int(k): v for k, v in json.loads(out.stdout.splitlines()[-1]).items()}


@command
def main() -> None:
    p = OneLineParser(description=__doc__.splitlines()[0])
    p.add_argument("--before", required=True, type=Path, help="the other checkout")
    p.add_argument("--after", default=ROOT, type=Path, help="default: this checkout")
    p.add_argument("--world", default=str(ROOT / "worlds" / "training.json"))
    p.add_argument("--populations", type=int, nargs="+", default=[10, 200, 1000])
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--rounds", type=int, default=3)
    args = p.parse_args()
    best = {"before": {}, "after": {}}
    loads = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for side in (("before", "after") if r % 2 == 0 else ("after", "before")):
                got = measure(getattr(args, side).resolve(), Path(tmp) / side, args.world,
                              args.steps, args.populations)
                for n, v in got.items():
                    best[side][n] = max(best[side].get(n, 0.0), v)
                loads.append(os.getloadavg()[0])
    print(f"before: {args.before}; after: {args.after}; {args.steps}-step episodes, 1 process, "
          f"best of {args.rounds}; load average {min(loads):.1f}-{max(loads):.1f}\n")
    print("| population | before | after | after / before |\n|---|---|---|---|")
    for n in args.populations:
        b, a = best["before"][n], best["after"][n]
        print(f"| {n} | {b:,.0f} | {a:,.0f} | {a / b:.2f} |")


if __name__ == "__main__":
    main()
