"""Tables of a reproduction from its output folder: python scripts/summarize_reproduction.py

Reads runs/paper (written by scripts/reproduce.py; --runs and --glob for other folders,
e.g. ``--runs runs --glob 'hard_*'``) and prints Markdown: per seed, when a
robot first reached the goal, the final best rule base (rules, inputs per rule, fitness
terms), wall time, the rules the analysis saw used on the way, and the states it found.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

from khepsim.options import OneLineParser, command


def _seed(run: Path) -> int:
    """The seed a run folder's name ends in (seed0, hard_2)."""
    return int(re.search(r"(\d+)$", run.name).group(1))


@command
def main() -> None:
    p = OneLineParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", default="runs/paper")
    p.add_argument("--glob", default="seed*",
                   help="run folders in --runs, each name ending in its seed (seed*)")
    args = p.parse_args()
    runs = Path(args.runs)
    seeds = sorted((d for d in runs.glob(args.glob) if (d / "best.json").is_file()),
                   key=_seed)
    print("| seed | goal first reached (generation) | best found in generation | rules | "
          "inputs per rule | collisions | checkpoints | goal at step | fitness | wall time (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for run in seeds:
        best = json.loads((run / "best.json").read_text())
        ev = best["evaluation"]
        inputs = [r.split(" THEN")[0].count("=") for r in best["rules"]]
        print(f"| {_seed(run)} | {best['first_goal_generation']} | {best['generation_found']} "
              f"| {ev['rules']} | {', '.join(map(str, inputs))} | {ev['collisions']} | "
              f"{ev['checkpoints']} | {ev['goal_step']} | {ev['fitness']:.0f} | "
              f"{best['elapsed_s']:.0f} |")
    print("\n| seed | generations whose best reached the goal | average fitness, first 5 "
          "generations | average, last 5 | best, last 5 |")
    print("|---|---|---|---|---|")
    for run in seeds:
        rows = list(csv.DictReader((run / "logbook.csv").open()))
        avg = [float(r["avg"]) for r in rows]
        best = [float(r["max"]) for r in rows]
        goal = sum(r["goal"] == "True" for r in rows)
        print(f"| {_seed(run)} | {goal} of {len(rows)} | {sum(avg[:5]) / 5:.0f} | "
              f"{sum(avg[-5:]) / 5:.0f} | {', '.join(f'{b:.0f}' for b in best[-5:])} |")
    print("\n| seed | rules | rules used on the way | states (share of steps) |")
    print("|---|---|---|---|")
    for run in seeds:
        states = runs / f"analysis-{run.name}" / "states.json"
        if not states.exists():
            continue
        model = json.loads(states.read_text())
        best = json.loads((run / "best.json").read_text())
        top = sorted(model["states"], key=lambda s: -s["share"])[:4]
        shown = "; ".join(f"{s['label']} {s['share']:.0%}" for s in top)
        used = "+".join(map(str, model["rules_used"])) or "none"
        print(f"| {_seed(run)} | {best['evaluation']['rules']} | {used} | {shown} |")


if __name__ == "__main__":
    main()
