"""Convert a micromouse maze text file to a world file.

``python -m khepsim.import_maze FILE --out world.json [--cell-mm 180] [--wall-mm 12]``

On bad input it prints one line (file:line:column: what was expected) and exits with
status 2. See ``khepsim.micromouse`` for the format and conventions.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from khepsim.micromouse import MicromouseError, from_micromouse
from khepsim.options import OneLineParser, float_option, one_line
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


def main(argv: list[str] | None = None) -> int:
    """Run the importer; returns the exit status (0 written, 2 bad input)."""
    args = _parser().parse_args(argv)
    if args.wall_mm >= args.cell_mm:
        print(f"error: --wall-mm {args.wall_mm:g}: expected less than --cell-mm "
              f"{args.cell_mm:g}", file=sys.stderr)
        return 2
    if args.out.is_dir():
        print(f"error: --out {args.out}: expected a file to write, got a directory",
              file=sys.stderr)
        return 2
    try:
        world = from_micromouse(args.file, cell_mm=args.cell_mm, wall_mm=args.wall_mm,
                                default_markers=args.default_markers)
    except (MicromouseError, WorldError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:
        print(f"error: {args.file}: {one_line(exc)}", file=sys.stderr)
        return 2
    try:
        save_world(world, args.out)
    except WorldError as exc:  # e.g. a maze too large for a world at this cell size
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: --out {args.out}: cannot write it: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    print(f"{args.out}: {world.name}, {len(set(world.wall_ids.tolist()))} walls, "
          f"{len(world.gates)} gates, start ({world.start.x_mm:g}, {world.start.y_mm:g}) "
          f"heading {world.start.heading_deg:g} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
