"""View and check a world file: ``python -m khepsim.show WORLD [--out world.png]``.

Prints every validation problem at once, one per line as ``file: $.json.path: expected
..., got ...``, and exits with status 2 if there is any (or the file is missing). A valid
world gets a one-line summary, after a line ``warning: ...`` for each gate and the goal
if the robot cannot reach it from the start (sealed off by walls: `khepsim.worldreach`;
not an error). The picture (walls with their entry indices, numbered
gates, goal, start pose, a millimetre grid) is written in either case when enough of the
world could be read, so a bad wall can be found in it. A grid that would draw more than
200 lines across the picture is drawn coarser, with a note on stderr; a bad option ends
in one line on stderr and exit status 2 before the world is read; so does a picture
that cannot be written (a full disk, a read-only folder).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from khepsim.options import (
    OneLineParser,
    check_output,
    command,
    float_option,
    one_line,
    picture_formats,
    plural,
    printable,
    use_file_backend,
    write_failure,
)
from khepsim.world import World
from khepsim.worldfile import inspect_world_file
from khepsim.worldreach import reach_problems


def _resolve(arg: str) -> Path:
    """A file path, or the name of a shipped world (``training``) when no such file exists."""
    p = Path(arg)
    try:
        if p.exists() or p.suffix or "/" in arg:
            return p
    except (OSError, ValueError):  # a name too long, or with a NUL: the reader says so
        return p
    try:
        import worlds  # the top-level folder of shipped worlds, present in a checkout

        return worlds.path(arg)
    except (ImportError, FileNotFoundError):
        return p


def summary(world: World) -> str:
    """One line: name, walls, checkpoints and size in mm."""
    x0, y0, x1, y1 = world.bounds_mm()
    entries = len(set(world.wall_ids.tolist()))
    s, g = world.start, world.goal
    return (f"{printable(world.name)}: {plural(entries, 'wall')} "
            f"({plural(len(world.walls), 'segment')}), {world.checkpoints_text()}, "
            f"{x1 - x0:.0f} x {y1 - y0:.0f} mm, "
            f"start ({s.x_mm:g}, {s.y_mm:g}) heading {s.heading_deg:g} deg, "
            f"goal ({g.x_mm:g}, {g.y_mm:g}) radius {g.radius_mm:g} mm")


def render(world: World, out: Path, grid_mm: float | None) -> list[str]:
    """Draw the world with wall indices and grid to a PNG file; returns the drawing's
    notes (a grid made coarser, labels left out)."""
    import matplotlib

    matplotlib.use("Agg")  # files only: never open a window
    import matplotlib.pyplot as plt

    from khepsim.atomic import atomic_path
    from khepsim.worldplot import draw_world, safe_text

    x0, y0, x1, y1 = world.bounds_mm()
    aspect = (y1 - y0 + 1.0) / (x1 - x0 + 1.0)
    fig, ax = plt.subplots(figsize=(9.0, max(3.0, min(14.0, 9.0 * aspect)) + 0.8))
    try:
        notes = draw_world(ax, world, indices=True, grid_mm=grid_mm or None)
        ax.set_title(safe_text(world.name), parse_math=False)
        fig.tight_layout()
        with atomic_path(out) as tmp:  # a failed write leaves no half picture
            fig.savefig(tmp, dpi=120, format=out.suffix[1:].lower() or "png")
    finally:
        plt.close(fig)
    return notes


def _parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="python -m khepsim.show",
        description="Check a world file and draw it to a PNG. Prints every problem (file, "
                    "JSON path, what was expected) and exits with status 2 if there is any.")
    p.add_argument("world", metavar="WORLD",
                   help="a world JSON file, or the name of a shipped world such as 'training'")
    p.add_argument("--out", type=Path, default=None,
                   help="the PNG to write (default: WORLD's name with .png, in the current "
                        "folder)")
    p.add_argument("--grid-mm", type=float_option(0.0, 1e9), default=100.0, metavar="MM",
                   help="spacing of the grid lines in millimetres; 0 for no grid; a spacing "
                        "that would draw more than 200 lines is made coarser, with a note "
                        "(default: 100)")
    return p


@command
def main(argv: list[str] | None = None) -> int:
    """Run the viewer; returns the exit status (0 valid, 2 problems or missing file)."""
    use_file_backend()  # before matplotlib is imported: MPLBACKEND must not matter
    args = _parser().parse_args(argv)
    path = _resolve(args.world)
    out = args.out if args.out is not None else Path((path.stem or "world") + ".png")
    # checked before the world is read: a bad --out should not wait for a big file
    problem = check_output("--out", out, picture_formats() | {""})  # "": savefig's PNG
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    world, problems = inspect_world_file(path)
    for prob in problems:
        print(printable(str(prob)))
    if world is not None:
        try:
            notes = render(world, out, args.grid_mm)
        except OSError as exc:  # a full disk, a read-only folder
            print(f"error: {write_failure('--out', out, exc)}", file=sys.stderr)
            return 2
        except ValueError as exc:
            print(f"error: --out {printable(str(out))}: cannot write the picture: "
                  f"{one_line(exc)}", file=sys.stderr)
            return 2
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
        if problems:
            print(f"drew what could be read to {out}", file=sys.stderr)
    if problems:
        return 2
    for warning in reach_problems(world):
        print(f"warning: {printable(str(warning))}")
    print(f"{summary(world)} -> {printable(str(out))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
