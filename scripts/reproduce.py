"""Reproduce the paper end to end: python scripts/reproduce.py [--seeds 0 1 2]

1. The paper's experiment (``python -m evolution.run`` with its defaults) once per seed,
   in runs/paper/seedS (resumed if a checkpoint is there).
2. Each run's best controller shipped as controllers/evolved/paper_seedS.rules and
   controllers/evolved/paper_seedS.genome.json, with the command that produced it.
3. Every evolved controller, the paper's Table II, the hand-made avoider and wall
   follower and the Braitenberg vehicle in every shipped world over 10 noise seeds
   (``python -m evolution.compare``), into runs/paper/compare.
4. The behaviour analysis of each evolved controller in the training world
   (``python -m controllers.analyze``), into runs/paper/analysis-seedS.
About 10 minutes per seed on 2 cores, plus a few minutes for steps 3 and 4.

``--preset robust`` does steps 1 and 2 with the recipe that generalizes
(docs/generalization.md), shipping controllers/evolved/robust_seedS.*; its held-out
table is ``python scripts/heldout_table.py``. ``--preset robust-full``: with that recipe's
first, slower form, shipping controllers/evolved/robust_full_seedS.*.
``--preset robust-randomized`` does them with that first form trained under randomization
(docs/robustness.md), shipping controllers/evolved/robust_randomized_seedS.*.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from evolution.checkpoint import FILENAME, RESTARTS_FILE
from khepsim.atomic import write_text_atomic
from khepsim.options import OneLineParser, command

ROOT = Path(__file__).resolve().parents[1]
WORLDS = ["training", "new1", "new2", "wide_loop", "room", "corridor", "corner", "arena",
          "maze-aamc15"]


def sh(*args: str) -> None:
    print("$", " ".join(args), flush=True)
    subprocess.run([sys.executable, *args], check=True, cwd=ROOT)


def ship(preset: str, seed: int, run: Path, evolved: Path) -> None:
    """Run (or resume) one seed and ship its final controller as PRESET_seedS.*."""
    made_by = "python -m evolution.run" + (f" --preset {preset}" if preset != "paper" else "")
    made_by += f" --seed {seed}"
    command = made_by.split()[1:] + ["--out", str(run)]
    if (run / FILENAME).exists() or (run / RESTARTS_FILE).exists():
        command = ["-m", "evolution.run", "--resume", str(run)]
    sh(*command)
    best = json.loads((run / "best.json").read_text())
    rules = (run / "best.rules").read_text()
    how = f"selected by {best['selected_by']}"
    if "restart" in best:
        k = best["restart"]
        how = (f"restart {k} of {len(best['restarts'])} (seed {best['restarts'][k]['seed']}), "
               f"{how}")
    if "validation" in best:
        v = best["validation"]
        how += (f": goal in {v['goal_share']:.0%} of its validation worlds, "
                f"{v['collisions']:.1f} collision steps per episode")
    name = f"{preset.replace('-', '_')}_seed{seed}"
    write_text_atomic(evolved / f"{name}.rules",
                      f"# Evolved by: {made_by} ({preset} preset, {best['elapsed_s']:.0f} s)\n"
                      f"# Found in generation {best['generation_found']}, {how}; goal first "
                      f"reached in generation {best['first_goal_generation']}.\n{rules}")
    write_text_atomic(evolved / f"{name}.genome.json", json.dumps({
        "genome": best["genome"], "command": made_by, "evaluation": best["evaluation"],
        "generation_found": best["generation_found"],
        "first_goal_generation": best["first_goal_generation"],
        "validation": best.get("validation"), "no_rule": best["config"]["no_rule"],
        **({"restart": best["restart"]} if "restart" in best else {}),
    }, indent=2) + "\n")


@command
def main() -> None:
    p = OneLineParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--preset", choices=["paper", "robust", "robust-full", "robust-randomized"],
                   default="paper")
    p.add_argument("--out", default=None, help="default: runs/PRESET")
    args = p.parse_args()
    out = ROOT / (args.out or f"runs/{args.preset}")
    evolved = ROOT / "controllers" / "evolved"
    evolved.mkdir(exist_ok=True)
    for seed in args.seeds:
        ship(args.preset, seed, out / f"seed{seed}", evolved)
    if args.preset != "paper":
        return
    ctls = [f"evolved-seed{s}={evolved / f'paper_seed{s}.rules'}" for s in args.seeds]
    # the comparison the docs show was measured with Table II's first, assumed membership
    # functions (docs/table2.md recovered the shipped table2.rules later)
    ctls += ["controllers/rulesets/table2_assumed.rules", "avoider", "wall_follower",
             "braitenberg"]
    sh("-m", "evolution.compare", "--worlds", *[f"worlds/{w}.json" for w in WORLDS],
       "--controllers", *ctls, "--seeds", "10", "--out", str(out / "compare"))
    for seed in args.seeds:
        sh("-m", "controllers.analyze", "--world", "worlds/training.json",
           "--controller", str(evolved / f"paper_seed{seed}.rules"),
           "--out", str(out / f"analysis-seed{seed}"))


if __name__ == "__main__":
    main()
