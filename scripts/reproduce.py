"""Reproduce the paper end to end: python scripts/reproduce.py [--seeds 0 1 2]

1. The paper's experiment (``python -m evolution.run`` with its defaults) once per seed,
   in runs/paper/seedS (resumed if a checkpoint is there).
2. Each run's best controller shipped as controllers/evolved/seedS.rules and
   controllers/evolved/seedS.genome.json, with the command that produced it.
3. Every evolved controller, the paper's Table II, the hand-made avoider and wall
   follower and the Braitenberg vehicle in every shipped world over 10 noise seeds
   (``python -m evolution.compare``), into runs/paper/compare.
4. The behaviour analysis of each evolved controller in the training world
   (``python -m controllers.analyze``), into runs/paper/analysis-seedS.
About 10 minutes per seed on 2 cores, plus a few minutes for steps 3 and 4.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from khepsim.atomic import write_text_atomic

ROOT = Path(__file__).resolve().parents[1]
WORLDS = ["training", "new1", "new2", "wide_loop", "room", "corridor", "corner", "arena",
          "maze-aamc15"]


def sh(*args: str) -> None:
    print("$", " ".join(args), flush=True)
    subprocess.run([sys.executable, *args], check=True, cwd=ROOT)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--out", default="runs/paper")
    args = p.parse_args()
    out = ROOT / args.out
    evolved = ROOT / "controllers" / "evolved"
    evolved.mkdir(exist_ok=True)
    for seed in args.seeds:
        run = out / f"seed{seed}"
        command = ["-m", "evolution.run", "--seed", str(seed), "--out", str(run)]
        if (run / "checkpoint.json").exists():
            command = ["-m", "evolution.run", "--resume", str(run)]
        sh(*command)
        best = json.loads((run / "best.json").read_text())
        made_by = f"python -m evolution.run --seed {seed}"
        rules = (run / "best.rules").read_text()
        write_text_atomic(evolved / f"seed{seed}.rules",
                          f"# Evolved by: {made_by} (paper defaults, {best['elapsed_s']:.0f} s)\n"
                          f"# Found in generation {best['generation_found']}; goal first "
                          f"reached in generation {best['first_goal_generation']}.\n{rules}")
        write_text_atomic(evolved / f"seed{seed}.genome.json", json.dumps({
            "genome": best["genome"], "command": made_by, "evaluation": best["evaluation"],
            "generation_found": best["generation_found"],
            "first_goal_generation": best["first_goal_generation"],
        }, indent=2) + "\n")
    ctls = [f"evolved-seed{s}={evolved / f'seed{s}.rules'}" for s in args.seeds]
    ctls += ["table2", "avoider", "wall_follower", "braitenberg"]
    sh("-m", "evolution.compare", "--worlds", *[f"worlds/{w}.json" for w in WORLDS],
       "--controllers", *ctls, "--seeds", "10", "--out", str(out / "compare"))
    for seed in args.seeds:
        sh("-m", "controllers.analyze", "--world", "worlds/training.json",
           "--controller", str(evolved / f"seed{seed}.rules"),
           "--out", str(out / f"analysis-seed{seed}"))


if __name__ == "__main__":
    main()
