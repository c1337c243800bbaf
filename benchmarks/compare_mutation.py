"""Which reading of the paper's "mutation 0.05" reaches the goal sooner?

    python benchmarks/compare_mutation.py --seeds 0 1 2 --generations 40 --out runs/mutation

Runs the paper's GA (population 200, crossover 0.5, 5000 steps) once per reading and
seed: "per-individual" (an offspring is mutated with probability 0.05, then flips
about 5 of its 350 bits) and "per-bit" (every bit flips with probability 0.05). Prints
a Markdown table: the generation at which a robot first reached the goal, the best
fitness, and the wall time of each run.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

from evolution import RunConfig, evolve
from khepsim.options import OneLineParser, command  # noqa: E402


@command
def main() -> None:
    p = OneLineParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--generations", type=int, default=40)
    p.add_argument("--population", type=int, default=200)
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--out", default="runs/mutation")
    args = p.parse_args()
    base = RunConfig(generations=args.generations, population=args.population,
                     steps=args.steps)
    rows = []
    for reading in ("per-individual", "per-bit"):
        for seed in args.seeds:
            out = Path(args.out) / f"{reading}-seed{seed}"
            resume = (out / "checkpoint.json").exists()
            t = time.perf_counter()
            res = evolve(replace(base, mutation=reading, seed=seed), out, resume=resume, log=None)
            rows.append((reading, seed, res.first_goal_generation, res.best_evaluation.fitness,
                         max(r["checkpoints"] for r in res.logbook), time.perf_counter() - t))
            print(f"{reading} seed {seed}: goal first at {res.first_goal_generation}, "
                  f"best {res.best_evaluation.fitness:.0f}", flush=True)
    print(f"\n{args.generations} generations, population {args.population}, "
          f"{args.steps} steps per evaluation\n")
    print("| mutation reading | seed | goal first reached (generation) | best fitness | "
          "most checkpoints by a generation's best | wall time (s) |")
    print("|---|---|---|---|---|---|")
    for reading, seed, goal, best, ck, wall in rows:
        print(f"| {reading} | {seed} | {'never' if goal is None else goal} | {best:.0f} | "
              f"{ck} | {wall:.0f} |")


if __name__ == "__main__":
    main()
