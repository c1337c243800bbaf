"""Cost per robot-step of a generation in K worlds against one world.

    python benchmarks/bench_multiworld.py [--population 100] [--steps 1000] [--repeats 3]

One generation of random genomes is scored the way a run scores it
(`evolution.generation.score_generation`, one process), in the first generated maze of
the ``train`` suite alone and in the first K of its mazes; the two are interleaved,
best of ``repeats``, and the ratio of microseconds per robot-step is printed.
"""

from __future__ import annotations

import platform
import time

import numpy as np

from evolution import RunConfig
from evolution.generation import WorldSet, score_generation
from evolution.parallel import SerialBackend
from khepsim import Khepera
from khepsim.options import OneLineParser, command  # noqa: E402
from khepsim.suites import load_worlds


def us_per_robot_step(worlds: WorldSet, config: RunConfig, genomes: np.ndarray) -> float:
    t = time.perf_counter()
    score_generation(SerialBackend(), worlds, config, genomes, generation=0)
    return (time.perf_counter() - t) / (len(genomes) * len(worlds.train) * config.steps) * 1e6


@command
def main() -> None:
    p = OneLineParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--population", type=int, default=100)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--worlds", type=int, default=8, help="K")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    mazes = load_worlds(["train"])[:args.worlds]
    one = WorldSet(mazes[:1], [], Khepera())
    many = WorldSet(mazes, [], Khepera())
    config = RunConfig(worlds=("train",), population=args.population, steps=args.steps,
                       noise=True)
    genomes = np.random.default_rng(0).integers(0, 2, (args.population, 350), dtype=np.uint8)
    best_one, best_many = np.inf, np.inf
    for _ in range(args.repeats):  # interleaved: both see the same machine load
        best_one = min(best_one, us_per_robot_step(one, config, genomes))
        best_many = min(best_many, us_per_robot_step(many, config, genomes))
    print(f"machine: {platform.machine()}, Python {platform.python_version()}; population "
          f"{args.population}, {args.steps} steps, best of {args.repeats}, 1 process")
    print("| worlds | us per robot-step | robot-steps/s |")
    print("|---|---|---|")
    for k, us in ((1, best_one), (len(mazes), best_many)):
        print(f"| {k} | {us:.2f} | {1e6 / us:,.0f} |")
    print(f"{len(mazes)} worlds / 1 world, cost per robot-step: {best_many / best_one:.2f}")


if __name__ == "__main__":
    main()
