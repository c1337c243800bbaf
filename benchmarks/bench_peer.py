"""This project against jitted Kheperax, in one run, interleaved, on the same cores.

    python benchmarks/bench_peer.py --peer-python /tmp/kvenv/bin/python
    KHEPERAX_PYTHON=/tmp/kvenv/bin/python python benchmarks/bench_peer.py --quick

Kheperax needs old jax/flax pins, so it lives in a virtual environment of its own and is
never a dependency of this project; one that works (Python 3.11):

    python -m venv /tmp/kvenv
    /tmp/kvenv/bin/pip install kheperax==0.2.0 "jax[cpu]==0.4.35"

The peer runs in that environment as one long-lived process (benchmarks/kheperax_peer.py)
whose scoring function is wrapped in ``jax.jit``; each population size is compiled once,
untimed. Each repeat then times, population by population, the peer, this project in
one process and this project on a pool of one worker per core, so that contention from
anything else on the machine hits all three alike; the best of the repeats is kept.
Both sides are pinned to the same cores (``--cores``, default: all this process may
use) by CPU affinity, inherited by the pool's workers and by every thread XLA starts;
XLA is also told to use one host device and that many threads.

Conditions differ and are printed beside the figures: Kheperax's default task has 3
laser rays, a 13-segment maze, no physics engine and an 8-unit MLP; this project has 8
sensors of 3 rays each, the 116-wall training world, Box2D for robots near a wall and
Mamdani inference of up to 10 rules. Prints Markdown.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

from bench_speed import batched  # noqa: E402

from evolution.parallel import PoolBackend, SerialBackend  # noqa: E402
from khepsim import kernel, load_world  # noqa: E402
from khepsim.options import OneLineParser, command  # noqa: E402


def start_peer(python: str, cores: list[int]) -> subprocess.Popen | None:
    """The peer process pinned to ``cores``, or None (with a message) if it cannot start."""
    if not Path(python).exists():
        print(f"bench_peer: no Kheperax environment at {python}; create one as the module "
              "docstring says, or pass --peer-python / set KHEPERAX_PYTHON", file=sys.stderr)
        return None
    env = {**os.environ, "OMP_NUM_THREADS": str(len(cores)),
           "XLA_FLAGS": f"--xla_force_host_platform_device_count=1 "
                        f"--xla_cpu_multi_thread_eigen=true "
                        f"intra_op_parallelism_threads={len(cores)}"}
    check = subprocess.run([python, "-c", "import kheperax, jax"], capture_output=True,
                           text=True, env=env)
    if check.returncode:
        print(f"bench_peer: {python} cannot import kheperax and jax:\n"
              f"{check.stderr.strip().splitlines()[-1] if check.stderr else ''}",
              file=sys.stderr)
        return None
    return subprocess.Popen([python, str(HERE / "kheperax_peer.py")], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: os.sched_setaffinity(0, cores))


def peer_rate(peer: subprocess.Popen, population: int, steps: int) -> dict:
    peer.stdin.write(f"{population} {steps}\n")
    peer.stdin.flush()
    line = peer.stdout.readline()
    if not line:
        raise RuntimeError("the Kheperax peer process ended early (see its messages above)")
    return json.loads(line)


@command
def main() -> int:
    p = OneLineParser(description=__doc__.splitlines()[0])
    p.add_argument("--peer-python", default=os.environ.get("KHEPERAX_PYTHON",
                                                           "/tmp/kvenv/bin/python"),
                   help="python of the Kheperax venv (default: $KHEPERAX_PYTHON or "
                        "/tmp/kvenv/bin/python)")
    p.add_argument("--populations", type=int, nargs="+", default=[10, 200, 1000])
    p.add_argument("--steps", type=int, default=1000, help="steps per episode (both sides)")
    p.add_argument("--repeats", type=int, default=3, help="interleaved repeats; best kept")
    p.add_argument("--cores", default=None,
                   help="CPU ids both sides may use, e.g. 0,1 (default: all allowed now)")
    p.add_argument("--quick", action="store_true", help="tiny sizes, for a smoke test")
    args = p.parse_args()
    if args.quick:
        args.populations, args.steps, args.repeats = [10, 50], 50, 1
    cores = (sorted(os.sched_getaffinity(0)) if args.cores is None
             else [int(c) for c in args.cores.split(",")])
    os.sched_setaffinity(0, cores)  # this process and the pool it forks
    peer = start_peer(args.peer_python, cores)
    if peer is None:  # start_peer said why in one line: nothing was measured
        return 2
    world = load_world(HERE.parent / "worlds" / "training.json")
    serial, pool = SerialBackend(), PoolBackend(len(cores))
    best: dict[tuple[str, int], float] = {}
    compile_s: dict[int, float] = {}
    try:
        batched(serial, world, 2, 5, 1)  # numba's cache, the sensor grid: untimed
        batched(pool, world, 2 * len(cores), 5, len(cores))
        for n in args.populations:  # the peer compiles each shape once, untimed
            compile_s[n] = peer_rate(peer, n, args.steps)["compile_s"]
        for _ in range(args.repeats):
            for n in args.populations:
                rates = {"peer": peer_rate(peer, n, args.steps)["robot_steps_per_s"],
                         "serial": batched(serial, world, n, args.steps, 1),
                         "pool": batched(pool, world, n, args.steps, len(cores))}
                for side, r in rates.items():
                    best[side, n] = max(best.get((side, n), 0.0), r)
    finally:
        # an empty line ends the peer: the pool's forked workers hold copies of this
        # pipe, so closing it here would not reach the peer as end of file
        peer.stdin.write("\n")
        peer.stdin.close()
        peer.wait(timeout=60)
        pool.close()

    k = len(cores)
    print(f"cores {','.join(map(str, cores))} ({k}) for both; {args.steps} steps per episode;"
          f" best of {args.repeats} interleaved repeats; project kernel: {kernel.name()}\n")
    print(f"| population | project, 1 process | project, {k} workers | Kheperax, jitted "
          f"({k} cores) | project {k} workers / Kheperax | project 1 process / Kheperax |")
    print("|---|---|---|---|---|---|")
    for n in args.populations:
        s, q, r = best["serial", n], best["pool", n], best["peer", n]
        print(f"| {n} | {s:,.0f} | {q:,.0f} | {r:,.0f} | {q / r:.2f} | {s / r:.2f} |")
    print("\nrobot-steps per second. Kheperax compile time (excluded): "
          + ", ".join(f"{compile_s[n]:.1f} s at {n}" for n in args.populations))
    print("Kheperax: 3 laser rays, 13-segment maze, no physics engine, MLP 8 hidden units. "
          "Project: 8 sensors x 3 rays, 116-wall training world, Box2D near walls, "
          "Mamdani inference (random genomes, all 10 rules on).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
