"""Does a recipe hold on seeds nobody tuned it on? One run per seed, timed, then every
final controller on the 24 held-out worlds, one row per seed.

    python scripts/seed_sweep.py --preset robust --seeds 100-109 --out runs/sweep
    python scripts/seed_sweep.py --seeds 100 101 --out runs/sweep2 -- --race-at 9 --race-keep 1

Each seed runs ``python -m evolution.run --preset P --seed S --out OUT/seedS`` (options
after ``--`` are passed on) one after another; its wall time, start to end of that
command, goes to ``OUT/seedS.time.json``. Rerun the same command after a kill: finished
seeds are kept, an interrupted one resumes (its time then counts only the part after the
resume, and the table says so). The held-out test is `scripts/heldout_table.py`'s: the
20 ``heldout`` mazes, ``new1``, ``new2``, ``wide_loop`` and ``room``, 3 noise seeds,
5000 steps. Writes ``OUT/seeds.md`` and ``OUT/seeds.json``: per seed the wall time, the
share of the 72 held-out episodes that reached the goal, the collision steps per
episode, and whether it meets the target (``--goal``, ``--collisions``).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from controllers import load_controller
from evolution.compare import compare
from khepsim import SimulationSettings
from khepsim.atomic import write_text_atomic
from khepsim.options import OneLineParser, command, seed_range
from khepsim.suites import load_worlds

ROOT = Path(__file__).resolve().parents[1]
WORLDS = ["heldout", "new1", "new2", "wide_loop", "room"]


def run_seed(preset: str, seed: int, out: Path, extra: list[str]) -> dict:
    """Run (or resume, or keep) one seed's run; its time record."""
    run, record = out / f"seed{seed}", out / f"seed{seed}.time.json"
    if record.exists() and (run / "best.json").exists():
        return json.loads(record.read_text())
    resumed = run.exists()
    argv = ["--resume", str(run)] if resumed else [
        "--preset", preset, "--seed", str(seed), "--out", str(run), *extra]
    print(f"seed {seed}: python -m evolution.run {' '.join(argv)}", flush=True)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "evolution.run", *argv, "--quiet"], check=True,
                   cwd=ROOT)
    result = {"seed": seed, "wall_s": round(time.perf_counter() - t, 1), "resumed": resumed}
    write_text_atomic(record, json.dumps(result))
    print(f"seed {seed}: {result['wall_s']:.0f} s", flush=True)
    return result


def held_out(runs: dict[int, Path]) -> dict[int, tuple[float, float]]:
    """Per seed: share of held-out episodes that reached the goal, collision steps per
    episode."""
    controllers = {str(s): load_controller(run / "best.rules") for s, run in runs.items()}
    cells = compare(load_worlds(WORLDS), controllers, seeds=3,
                    settings=SimulationSettings(steps=5000), log=sys.stdout)
    out = {}
    for s in runs:
        mine = [c for c in cells if c.controller == str(s)]
        out[s] = (float(np.mean(np.concatenate([c.values["goal"] for c in mine]))),
                  float(np.mean(np.concatenate([c.values["collisions"] for c in mine]))))
    return out


@command
def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    mine = argv[:argv.index("--")] if "--" in argv else argv
    p = OneLineParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--preset", default="robust", help="the preset every seed runs")
    p.add_argument("--seeds", nargs="+", type=seed_range, default=[seed_range("100-109")],
                   help="seeds: 100-109 or a list")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--goal", type=float, default=0.9, help="target: least held-out goal share")
    p.add_argument("--collisions", type=float, default=10.0,
                   help="target: most collision steps per episode")
    args = p.parse_args(mine)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = [seed for item in args.seeds for seed in item]
    times = {s: run_seed(args.preset, s, out, extra) for s in seeds}
    results = held_out({s: out / f"seed{s}" for s in seeds})
    rows = [{**times[s], "goal_share": g, "collisions": c,
             "meets": g >= args.goal and c <= args.collisions} for s, (g, c) in results.items()]
    lines = [f"`--preset {args.preset}` {' '.join(extra)}".strip(), "",
             "| seed | wall time (s) | held-out goal | collision steps | meets the target |",
             "|---|---|---|---|---|"]
    lines += [f"| {r['seed']} | {r['wall_s']:.0f}{' (resumed)' if r['resumed'] else ''} | "
              f"{r['goal_share']:.0%} | {r['collisions']:.1f} | {'yes' if r['meets'] else 'no'} |"
              for r in rows]
    n = sum(r["meets"] for r in rows)
    lines += ["", f"{n} of {len(rows)} seeds reach at least {args.goal:.0%} of the held-out "
              f"goals with at most {args.collisions:g} collision steps per episode; wall time "
              f"{min(r['wall_s'] for r in rows):.0f}-{max(r['wall_s'] for r in rows):.0f} s."]
    write_text_atomic(out / "seeds.md", "\n".join(lines) + "\n")
    write_text_atomic(out / "seeds.json", json.dumps(rows, indent=2))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
