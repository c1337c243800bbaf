"""Generate random maze worlds (see ``khepsim.mazes`` and docs/mazes.md).

One maze::

    python -m khepsim.make_maze --cols 6 --rows 4 --cell-mm 150 --seed 3 --out maze.json \\
        [--loops 0.2] [--rooms 1] [--curved] [--name NAME] [--png maze.png]

Every world of a suite (a name in ``khepsim.suites.SUITES`` or a spec string)::

    python -m khepsim.make_maze --suite heldout --out-dir mazes/ [--png]
    python -m khepsim.make_maze --suite seeds=0-9,cols=4-6,rows=3-5,cell=120-260 --out-dir m/

Files are written atomically; a missing folder is created. Bad arguments, and files that
cannot be written (a full disk, a read-only folder, a name too long, a --png name without
a picture suffix), print one line naming the option and the file and exit with status 2;
Ctrl-C prints "interrupted" and exits with status 130.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from khepsim.mazes import MazeParameterError, make_maze
from khepsim.options import (
    OneLineParser,
    check_folder,
    check_output,
    command,
    picture_formats,
    printable,
    use_file_backend,
    write_failure,
)
from khepsim.suites import SUITES, suite_named
from khepsim.world import World
from khepsim.worldfile import WorldError, save_world

_OPTION = {"cols": "--cols", "rows": "--rows", "cell_mm": "--cell-mm", "seed": "--seed",
           "loops": "--loops", "rooms": "--rooms", "name": "--name"}


class _Failed(Exception):
    """A one-line error naming the option and the file: exit status 2."""


def _parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m khepsim.make_maze",
                      description="Write random maze worlds (JSON, millimetres) for training "
                                  "and testing controllers.")
    one = p.add_argument_group("one maze")
    one.add_argument("--cols", type=int, metavar="N", help="cells across (1..50)")
    one.add_argument("--rows", type=int, metavar="N", help="cells up (1..50)")
    one.add_argument("--cell-mm", type=float, metavar="MM",
                     help="cell pitch = corridor width in mm (100..1000)")
    one.add_argument("--seed", type=int, default=0, help="random seed >= 0 (default: 0)")
    one.add_argument("--loops", type=float, default=0.0, metavar="SHARE",
                     help="share 0..1 of the spare interior walls to remove (default: 0, a "
                          "perfect maze)")
    one.add_argument("--rooms", type=int, default=0, metavar="N",
                     help="open 2 x 2 rooms (default: 0)")
    one.add_argument("--curved", action="store_true",
                     help="round the outer corner of every turn (quarter-circle arcs)")
    one.add_argument("--name", help="the world's name (default: maze-COLSxROWS-CELLmm-sSEED)")
    one.add_argument("--out", type=Path, metavar="FILE",
                     help="the world JSON file to write (a missing folder is made)")
    many = p.add_argument_group("a suite")
    many.add_argument("--suite", metavar="NAME_OR_SPEC",
                      help=f"a named suite ({', '.join(SUITES)}) or a spec like "
                           "seeds=0-19,cols=4-6,rows=3-5,cell=120-260[,loops=0.1,rooms=1,"
                           "curved=true]")
    many.add_argument("--out-dir", type=Path, metavar="DIR",
                      help="folder for the suite's files, NAME.json each (made if missing)")
    p.add_argument("--png", nargs="?", const=True, default=None, metavar="FILE",
                   help="also draw a picture: FILE for one maze; with --suite, no FILE, and "
                        "DIR/NAME.png beside each world")
    return p


def _png(world: World, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from khepsim.atomic import atomic_path
    from khepsim.worldplot import draw_world

    x0, y0, x1, y1 = world.bounds_mm()
    scale = 7.0 / max(x1 - x0, y1 - y0)
    fig, ax = plt.subplots(figsize=(max(3.0, (x1 - x0) * scale + 1.2),
                                    max(3.0, (y1 - y0) * scale + 1.0)))
    draw_world(ax, world)
    ax.set_title(world.name, fontsize=9, parse_math=False)
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format=path.suffix[1:].lower() or "png")
    finally:
        plt.close(fig)


def _summary(path: Path, world: World) -> str:
    return (f"{printable(str(path))}: {printable(world.name)}, "
            f"{world.checkpoints_text()}, start ({world.start.x_mm:g}, "
            f"{world.start.y_mm:g}) heading {world.start.heading_deg:g} deg, goal "
            f"({world.goal.x_mm:g}, {world.goal.y_mm:g})")


def _write(world: World, out: Path, option: str, png: Path | None, png_option: str) -> None:
    """Write the world (and its picture); an OSError becomes _Failed naming the option."""
    try:
        save_world(world, out)
    except OSError as exc:
        raise _Failed(write_failure(option, out, exc)) from None
    if png is not None:
        try:
            _png(world, png)
        except OSError as exc:
            raise _Failed(write_failure(png_option, png, exc)) from None
    print(_summary(out, world))


@command
def main(argv: list[str] | None = None) -> int:
    """Run the generator; returns the exit status (0 written, 2 bad arguments)."""
    use_file_backend()  # before matplotlib is imported: MPLBACKEND must not matter
    try:
        return _run(argv)
    except SystemExit as exc:  # argparse's errors and --help: a status, not an exception
        return exc.code if isinstance(exc.code, int) else 2
    except _Failed as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except WorldError as exc:  # a generator bug: say so plainly
        print(f"error: generated world is invalid: {exc}", file=sys.stderr)
        return 1


def _suite(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    for opt in ("cols", "rows", "cell_mm", "out", "name"):
        if getattr(args, opt) is not None:
            parser.error(f"argument --{opt.replace('_', '-')}: not allowed with "
                         "--suite (the suite sets it)")
    if args.out_dir is None:
        parser.error("argument --out-dir: required with --suite")
    if isinstance(args.png, str):
        parser.error("argument --png: takes no FILE with --suite")
    try:
        suite = suite_named(args.suite)
    except ValueError as exc:
        parser.error(f"argument --suite: {exc}")
    worlds = suite.worlds()
    problem = check_folder("--out-dir", args.out_dir)
    if problem:
        raise _Failed(problem)
    for world in worlds:
        out = args.out_dir / f"{world.name}.json"
        _write(world, out, "--out-dir", out.with_suffix(".png") if args.png else None,
               "--out-dir")
    return 0


def _one(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    for opt in ("cols", "rows", "cell_mm", "out"):
        if getattr(args, opt) is None:
            parser.error(f"argument {_OPTION.get(opt, '--out')}: required (or --suite)")
    if args.out_dir is not None:
        parser.error("argument --out-dir: only with --suite (use --out for one maze)")
    if args.png is True:
        parser.error("argument --png: expected a FILE for one maze")
    try:
        world = make_maze(args.cols, args.rows, args.cell_mm, args.seed, loops=args.loops,
                          rooms=args.rooms, curved=args.curved, name=args.name)
    except MazeParameterError as exc:
        parser.error(f"argument {_OPTION[exc.parameter]}: {exc.reason}")
    # before anything is written: like khepsim.run, a missing folder is made
    problem = check_output("--out", args.out, None) or (
        check_output("--png", args.png, picture_formats()) if args.png else None)
    if problem:
        raise _Failed(problem)
    _write(world, args.out, "--out", Path(args.png) if args.png else None, "--png")
    return 0


def _run(argv: list[str] | None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    return _suite(parser, args) if args.suite is not None else _one(parser, args)


if __name__ == "__main__":
    sys.exit(main())
