"""What validating in batches saves (``--validate-every``): the cost of validating one
generation's candidates against that of validating several generations' at once.

    python benchmarks/bench_validation.py [--generations 5] [--repeats 2]

The robust preset's validation (48 mazes, 5000-step episodes, one process) of the three
shipped robust controllers, as one generation's ``validate_top`` 3, and of the same
three repeated for ``--generations`` generations in one batch (the candidates of
``validate_every`` generations; a run validates a repeated genome once, so this is the
most a batch can cost). Interleaved, best of ``repeats``; prints seconds per candidate
and the ratio.
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import numpy as np

from evolution import preset
from evolution.generation import load_world_set, score_validation
from evolution.parallel import SerialBackend
from khepsim import kernel
from khepsim.options import OneLineParser, command

EVOLVED = Path(__file__).resolve().parents[1] / "controllers" / "evolved"


def _genomes() -> np.ndarray:
    bits = [json.loads((EVOLVED / f"robust_seed{s}.genome.json").read_text())["genome"]
            for s in range(3)]
    return np.array([[int(c) for c in b] for b in bits], dtype=np.uint8)


@command
def main() -> None:
    p = OneLineParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--generations", type=int, default=5, help="generations in one batch")
    p.add_argument("--repeats", type=int, default=2)
    args = p.parse_args()
    kernel.warm_up()
    config = preset("robust", restarts=1)
    worlds, genomes = load_world_set(config), _genomes()
    batch = np.tile(genomes, (args.generations, 1))
    best = {"one": np.inf, "batch": np.inf}
    for _ in range(args.repeats):
        for name, g in (("one", genomes), ("batch", batch)):
            t = time.perf_counter()
            score_validation(SerialBackend(), worlds, config, g)
            best[name] = min(best[name], (time.perf_counter() - t) / len(g))
    print(f"{platform.processor() or platform.machine()}, one process, best of "
          f"{args.repeats}: {len(worlds.validate)} mazes x {config.validation_steps} steps")
    print(f"one generation's {len(genomes)} candidates: {best['one']:.2f} s each")
    print(f"{args.generations} generations' {len(batch)} in one batch: {best['batch']:.2f} s each")
    print(f"ratio: batched validation costs {best['batch'] / best['one']:.2f} times as much "
          f"per candidate")


if __name__ == "__main__":
    main()
