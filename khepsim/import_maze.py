"""Convert a micromouse maze text file to a world file.

``python -m khepsim.import_maze FILE --out world.json [--cell-mm 180] [--wall-mm 12]``

On bad input it prints one line (file:line:column: what was expected) and exits with
status 2; so does a --out that cannot be written (a full disk, a read-only folder, a name
too long; a missing folder is made). See ``khepsim.micromouse`` for the format and
conventions.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from khepsim.micromouse import MicromouseError, from_micromouse
from khepsim.options import (
    OneLineParser,
    check_output,
    command,
    float_option,
    one_line,
    plural,
    printable,
    write_failure,
)
from khepsim.worldcheck import MAX_SPAN_MM
from khepsim.worldfile import WorldError, save_world


def _parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="python -m khepsim.import_maze",
        description="Import a micromouse maze (posts 'o', walls '---' and '|', start 'S', "
                    "goal 'G') as a khepsim world JSON file in millimetres.")
    p.add_argument("file", metavar="FILE", type=Path, help="the maze text file")
    p.add_argument("--out", type=Path, required=True, help="the world JSON file to write")
    # a world spans at most MAX_SPAN_MM, so neither length can be larger
    p.add_argument("--cell-mm", type=float_option(0.0, MAX_SPAN_MM, lo_open=True),
                   default=180.0, metavar="MM",
                   help="cell pitch, post to post, in mm (default: 180, the classic maze)")
    p.add_argument("--wall-mm", type=float_option(0.0, MAX_SPAN_MM, lo_open=True),
                   default=12.0, metavar="MM",
                   help="wall and post thickness in mm (default: 12)")
    p.add_argument("--default-markers", action="store_true",
                   help="if the maze marks no start 'S', start in the bottom-left cell; if it "
                        "marks no goal 'G', put the goal in the reachable cell farthest from "
                        "the start (training mazes mark neither)")
    return p


def _fail(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return 2


@command
def main(argv: list[str] | None = None) -> int:
    """Run the importer; returns the exit status (0 written, 2 bad input)."""
    args = _parser().parse_args(argv)
    if args.wall_mm >= args.cell_mm:
        return _fail(f"--wall-mm {args.wall_mm:g}: expected less than --cell-mm "
                     f"{args.cell_mm:g}")
    problem = check_output("--out", args.out, None)  # before the maze is read
    if problem:
        return _fail(problem)
    try:
        world = from_micromouse(args.file, cell_mm=args.cell_mm, wall_mm=args.wall_mm,
                                default_markers=args.default_markers)
    except (MicromouseError, WorldError) as exc:
        return _fail(one_line(exc))
    except ValueError as exc:  # sizes that leave the robot no room
        return _fail(f"--cell-mm {args.cell_mm:g} and --wall-mm {args.wall_mm:g}: "
                     f"{one_line(exc)}")
    try:
        save_world(world, args.out)
    except WorldError as exc:  # e.g. a maze too large for a world at this cell size
        return _fail(one_line(exc))
    except OSError as exc:
        return _fail(write_failure("--out", args.out, exc))
    print(f"{printable(str(args.out))}: {printable(world.name)}, "
          f"{plural(len(set(world.wall_ids.tolist())), 'wall')}, {world.checkpoints_text()}, "
          f"start ({world.start.x_mm:g}, {world.start.y_mm:g}) heading "
          f"{world.start.heading_deg:g} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
