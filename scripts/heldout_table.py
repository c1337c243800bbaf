"""The held-out table: every shipped controller in worlds none of them was shaped by.

    python scripts/heldout_table.py --out runs/heldout   # 45 s on the quiet 2-core machine

The worlds are the 20 generated mazes of the ``heldout`` suite (seeds 0-19, 4-6 x 3-5
cells of 120-260 mm; never used for training) and the shipped ``new1``, ``new2``,
``wide_loop`` and ``room``; every controller runs in each with 3 noise seeds for 5000
steps. Writes ``comparison.md`` (every world) and ``summary.md`` (one row per
controller: goal share, steps to goal, collision steps, distance), through
``python -m evolution.compare``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from evolution.compare import main as compare
from khepsim.options import OneLineParser, command

EVOLVED = Path(__file__).resolve().parents[1] / "controllers" / "evolved"
WORLDS = ["heldout", "new1", "new2", "wide_loop", "room"]


def shipped_controllers() -> list[str]:
    """NAME=SPEC for every shipped controller: evolved (paper mode, robust), hand-made.

    Evolved ones load from their genome files, which record the no_rule setting they
    were evolved with."""
    evolved = [f"{p.name.split('.')[0]}={p}" for p in sorted(EVOLVED.glob("*.genome.json"))]
    return evolved + ["table2", "wall_follower", "avoider", "braitenberg"]


@command
def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=3, help="noise seeds per world")
    p.add_argument("--steps", type=int, default=5000, help="control steps per episode")
    p.add_argument("--out", default="runs/heldout", help="output folder")
    p.add_argument("--controllers", nargs="+", default=None,
                   help="instead of every shipped controller")
    args = p.parse_args(argv)
    return compare(["--worlds", *WORLDS, "--controllers",
                    *(args.controllers or shipped_controllers()), "--seeds", str(args.seeds),
                    "--steps", str(args.steps), "--out", args.out])


if __name__ == "__main__":
    sys.exit(main())
