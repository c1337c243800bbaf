"""Regenerate the pictures the README and docs show: python scripts/figures.py

Each picture comes from the shipped code and worlds, noise seed 0, so anyone can
check it. Writes into docs/img/. The two Table II pictures are of the membership
functions first assumed (``table2_assumed.rules``), as the README says of them.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from khepsim import Braitenberg, load_world, simulate
from khepsim.animate import animate_trace
from khepsim.options import OneLineParser, command
from khepsim.plot import plot_sensor_response, plot_trace

ROOT = Path(__file__).resolve().parents[1]
IMG = ROOT / "docs" / "img"


@command
def main() -> None:
    OneLineParser(description=__doc__.split("\n\n")[0]).parse_args()
    IMG.mkdir(parents=True, exist_ok=True)
    plot_sensor_response(IMG / "sensor_response.png")
    world = load_world(ROOT / "worlds" / "training.json")
    trace = simulate(world, Braitenberg(), steps=3000, seed=0)
    plot_trace(world, trace, IMG / "braitenberg_training.png")
    short = simulate(world, Braitenberg(), steps=600, seed=0)
    animate_trace(world, short, IMG / "braitenberg_training.gif", stride=6, width_px=360)
    for world_file, png in (("training", "show_training"), ("maze-aamc15", "maze_aamc15")):
        subprocess.run([sys.executable, "-m", "khepsim.show", f"worlds/{world_file}.json",
                        "--out", str(IMG / f"{png}.png")], check=True, cwd=ROOT)
    # the README's make_maze example, drawn by the command itself
    maze = ROOT / "runs" / "docs-maze.json"
    subprocess.run([sys.executable, "-m", "khepsim.make_maze", "--cols", "7", "--rows", "5",
                    "--cell-mm", "150", "--seed", "3", "--curved", "--out", str(maze),
                    "--png", str(IMG / "maze_generated.png")], check=True, cwd=ROOT)
    analysis = ROOT / "runs" / "docs-analysis-table2"
    subprocess.run([sys.executable, "-m", "controllers.analyze", "--world", "worlds/training.json",
                    "--controller", "controllers/rulesets/table2_assumed.rules",
                    "--names", "controllers/rulesets/table2_states.json",
                    "--out", str(analysis)], check=True, cwd=ROOT)
    shutil.copy(analysis / "states.png", IMG / "table2_states.png")
    shutil.copy(analysis / "segment-turn-around-1-signals.png", IMG / "table2_turn_around.png")
    print(f"wrote {IMG}")


if __name__ == "__main__":
    main()
