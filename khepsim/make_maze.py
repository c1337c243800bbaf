"""Generate random maze worlds (see ``khepsim.mazes`` and docs/mazes.md).

One maze::

    python -m khepsim.make_maze --cols 6 --rows 4 --cell-mm 150 --seed 3 --out maze.json \\
        [--loops 0.2] [--rooms 1] [--curved] [--name NAME] [--png maze.png]

Every world of a suite (a name in ``khepsim.mazes.SUITES`` or a spec string)::

    python -m khepsim.make_maze --suite heldout --out-dir mazes/ [--png]
    python -m khepsim.make_maze --suite seeds=0-9,cols=4-6,rows=3-5,cell=120-260 --out-dir m/

Files are written atomically. Bad arguments print one line naming the option and exit
with status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NoReturn

from khepsim.mazes import SUITES, MazeParameterError, make_maze, suite_named
from khepsim.world import World
from khepsim.worldfile import WorldError, save_world

_OPTION = {"cols": "--cols", "rows": "--rows", "cell_mm": "--cell-mm", "seed": "--seed",
           "loops": "--loops", "rooms": "--rooms", "name": "--name"}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, not usage + message
        self.exit(2, f"error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m khepsim.make_maze",
                description="Write random maze worlds (JSON, millimetres) for training and "
                            "testing controllers.")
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
    one.add_argument("--out", type=Path, metavar="FILE", help="the world JSON file to write")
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
    ax.set_title(world.name, fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def _summary(path: Path, world: World) -> str:
    return (f"{path}: {world.name}, {len(world.gates)} gates, start ({world.start.x_mm:g}, "
            f"{world.start.y_mm:g}) heading {world.start.heading_deg:g} deg, goal "
            f"({world.goal.x_mm:g}, {world.goal.y_mm:g})")


def main(argv: list[str] | None = None) -> int:
    """Run the generator; returns the exit status (0 written, 2 bad arguments)."""
    try:
        return _run(argv)
    except SystemExit as exc:  # argparse's errors and --help: a status, not an exception
        return exc.code if isinstance(exc.code, int) else 2


def _run(argv: list[str] | None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        if args.suite is not None:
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
            args.out_dir.mkdir(parents=True, exist_ok=True)
            for world in worlds:
                out = save_world(world, args.out_dir / f"{world.name}.json")
                if args.png:
                    _png(world, out.with_suffix(".png"))
                print(_summary(out, world))
            return 0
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
        save_world(world, args.out)
        if args.png:
            _png(world, Path(args.png))
        print(_summary(args.out, world))
        return 0
    except WorldError as exc:  # a generator bug: say so plainly
        print(f"error: generated world is invalid: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
