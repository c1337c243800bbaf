"""Robot-steps per second: the naive loop against the batched path, in one run.

    python benchmarks/bench_speed.py            # about 2-3 minutes on 2 cores
    python benchmarks/bench_speed.py --quick    # a smoke run

(a) naive: one robot at a time, scikit-fuzzy's compute() as the controller (a plain
    ControlSystem of the rule base, as one would first write it: no helper terms, no
    cached rule order), a Box2D ray cast per IR ray and a Box2D step per control step;
(b) batched: 200 random genomes in one process (numpy sensors, exact fuzzy engine);
(c) batched on all cores (a process pool over chunks of the population);
on worlds/training.json and on a large maze (>= 300 wall segments), then the cost per
robot-step of the batched path at populations 10, 200 and 1000, and the steps per second
of the Gymnasium environment. Prints Markdown.
The batched path uses the compiled step kernel unless KHEPSIM_KERNEL=numpy. The peer
(jitted Kheperax) is measured beside this project by benchmarks/bench_peer.py.
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np

from controllers import GENOME_BITS, SkfuzzyController, decode_genome
from controllers.fitness import FitnessWeights
from controllers.genome import ACTIVE_BIT, RULE_BITS, RULES_OFFSET
from evolution.parallel import EvalTask, PoolBackend, SerialBackend, split
from khepsim import Box2DRayCaster, Khepera, SimulationSettings, kernel, load_world, simulate
from khepsim.options import OneLineParser, command  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def genomes(n: int, seed: int = 0) -> np.ndarray:
    """Random genomes with every rule switched on, so inference does its full work."""
    g = np.random.default_rng(seed).integers(0, 2, (n, GENOME_BITS), dtype=np.uint8)
    g[:, RULES_OFFSET + ACTIVE_BIT::RULE_BITS] = 1
    return g


def naive(world, steps: int) -> float:
    """(a): robot-steps/s of one robot with scikit-fuzzy and Box2D ray casts."""
    rb = decode_genome(genomes(1, seed=7)[0])
    ctl = SkfuzzyController(rb, exact=False, cache_rule_order=False)
    caster = Box2DRayCaster(world, Khepera())
    t = time.perf_counter()
    simulate(world, ctl, steps=steps, seed=0, caster=caster, record=False, free_motion=False)
    return steps / (time.perf_counter() - t)


def batched(backend, world, n: int, steps: int, chunks: int) -> float:
    """(b)/(c): robot-steps/s of n random genomes evaluated through ``backend``."""
    g = genomes(n)
    settings = SimulationSettings(steps=steps)
    tasks = [EvalTask(world, settings, FitnessWeights(), g[s], tuple(range(s.start, s.stop)))
             for s in split(n, chunks)]
    t = time.perf_counter()
    backend.run(tasks)
    return n * steps / (time.perf_counter() - t)


def env_steps_per_s(steps: int) -> float:
    """Steps per second of the Gymnasium environment, one robot in the training world,
    random actions (best of 3)."""
    from khepsim.env import KheperaEnv

    env = KheperaEnv("training", max_steps=10 * steps)
    actions = np.random.default_rng(0).uniform(-10, 10, (steps, 2)).astype(np.float32)
    best = 0.0
    for rep in range(3):
        env.reset(seed=rep)
        t = time.perf_counter()
        for a in actions:
            env.step(a)
        best = max(best, steps / (time.perf_counter() - t))
    return best


@command
def main() -> None:
    p = OneLineParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=1000, help="steps per batched episode")
    p.add_argument("--naive-steps", type=int, default=100, help="steps of the naive loop")
    p.add_argument("--large", default=str(ROOT / "worlds" / "maze-aamc15.json"),
                   help="a large maze world (>= 300 wall segments)")
    p.add_argument("--quick", action="store_true", help="tiny sizes, for a smoke test")
    args = p.parse_args()
    steps, naive_steps = (50, 10) if args.quick else (args.steps, args.naive_steps)
    workers = os.cpu_count() or 1
    serial, pool = SerialBackend(), PoolBackend(workers)
    worlds = [load_world(ROOT / "worlds" / "training.json"), load_world(args.large)]
    for world in worlds:  # start the workers and build each world's sensor grid untimed
        batched(serial, world, 2, 5, 1)
        batched(pool, world, 4 * workers, 5, 4 * workers)

    print(f"machine: {platform.processor() or platform.machine()}, {workers} cores, "
          f"Python {platform.python_version()}; {steps} steps per batched episode; "
          f"kernel: {kernel.name()}\n")
    print("| world | walls | (a) naive | (b) batched, 1 process | (c) batched, "
          f"{workers} processes | b/a | c/a |")
    print("|---|---|---|---|---|---|---|")
    per_step = {}
    for world in worlds:
        a = naive(world, naive_steps)
        b = batched(serial, world, 200, steps, 1)
        c = batched(pool, world, 200, steps, workers)
        per_step[world.name] = 1e6 / b
        print(f"| {world.name} | {len(world.walls)} | {a:,.0f} | {b:,.0f} | {c:,.0f} | "
              f"{b / a:,.0f} | {c / a:,.0f} |")
    names = [w.name for w in worlds]
    print(f"\nlarge maze / training world, cost per robot-step (1 process): "
          f"{per_step[names[1]] / per_step[names[0]]:.2f}\n")

    print(f"| population | 1 process: robot-steps/s | us per robot-step | {workers} processes: "
          "robot-steps/s |")
    print("|---|---|---|---|")
    for n in (10, 200, 1000):
        b = batched(serial, worlds[0], n, steps, 1)
        c = batched(pool, worlds[0], n, steps, workers)
        print(f"| {n} | {b:,.0f} | {1e6 / b:.1f} | {c:,.0f} |")
    pool.close()
    print(f"\nGymnasium environment, one robot: {env_steps_per_s(10 * steps):,.0f} steps/s")


if __name__ == "__main__":
    main()
