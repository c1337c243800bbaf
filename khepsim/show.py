"""View and check a world file: ``python -m khepsim.show WORLD [--out world.png]``.

Prints every validation problem at once, one per line as ``file: $.json.path: expected
..., got ...``, and exits with status 2 if there is any (or the file is missing). A valid
world gets a one-line summary. The picture (walls with their entry indices, numbered
gates, goal, start pose, a millimetre grid) is written in either case when enough of the
world could be read, so a bad wall can be found in it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from khepsim.world import World
from khepsim.worldfile import inspect_world_file


def _resolve(arg: str) -> Path:
    """A file path, or the name of a shipped world (``training``) when no such file exists."""
    p = Path(arg)
    if p.exists() or p.suffix or "/" in arg:
        return p
    try:
        import worlds  # the top-level folder of shipped worlds, present in a checkout

        return worlds.path(arg)
    except (ImportError, FileNotFoundError):
        return p


def summary(world: World) -> str:
    """One line: name, walls, gates and size in mm."""
    x0, y0, x1, y1 = world.bounds_mm()
    entries = len(set(world.wall_ids.tolist()))
    s, g = world.start, world.goal
    return (f"{world.name}: {entries} walls ({len(world.walls)} segments), "
            f"{len(world.gates)} gates, {x1 - x0:.0f} x {y1 - y0:.0f} mm, "
            f"start ({s.x_mm:g}, {s.y_mm:g}) heading {s.heading_deg:g} deg, "
            f"goal ({g.x_mm:g}, {g.y_mm:g}) radius {g.radius_mm:g} mm")


def render(world: World, out: Path, grid_mm: float | None) -> None:
    """Draw the world with wall indices and grid to a PNG file."""
    import matplotlib

    matplotlib.use("Agg")  # files only: never open a window
    import matplotlib.pyplot as plt

    from khepsim.worldplot import draw_world

    x0, y0, x1, y1 = world.bounds_mm()
    aspect = (y1 - y0 + 1.0) / (x1 - x0 + 1.0)
    fig, ax = plt.subplots(figsize=(9.0, max(3.0, min(14.0, 9.0 * aspect)) + 0.8))
    try:
        draw_world(ax, world, indices=True, grid_mm=grid_mm or None)
        ax.set_title(world.name)
        fig.tight_layout()
        fig.savefig(out, dpi=120)
    finally:
        plt.close(fig)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m khepsim.show",
        description="Check a world file and draw it to a PNG. Prints every problem (file, "
                    "JSON path, what was expected) and exits with status 2 if there is any.")
    p.add_argument("world", metavar="WORLD",
                   help="a world JSON file, or the name of a shipped world such as 'training'")
    p.add_argument("--out", type=Path, default=None,
                   help="the PNG to write (default: WORLD's name with .png, in the current "
                        "folder)")
    p.add_argument("--grid-mm", type=float, default=100.0, metavar="MM",
                   help="spacing of the grid lines in millimetres; 0 for no grid "
                        "(default: 100)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the viewer; returns the exit status (0 valid, 2 problems or missing file)."""
    args = _parser().parse_args(argv)
    path = _resolve(args.world)
    out = args.out if args.out is not None else Path(path.stem + ".png")
    world, problems = inspect_world_file(path)
    for prob in problems:
        print(prob)
    if world is not None:
        try:
            render(world, out, args.grid_mm)
        except (OSError, ValueError) as exc:
            print(f"{out}: cannot write the picture: {exc}", file=sys.stderr)
            return 2
        if problems:
            print(f"drew what could be read to {out}", file=sys.stderr)
    if problems:
        return 2
    print(f"{summary(world)} -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
