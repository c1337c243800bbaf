"""The robustness study's command: ``python -m evolution.robustness`` (the study itself is
`evolution.robustness_study`).

Writes into --out: ``robustness.json`` (the rows, after each one: a rerun resumes),
``robustness.md`` and ``robustness.csv`` (the tables, `evolution.robustness_tables`) and
``robustness.png`` (the degradation curves, `evolution.robustness_chart`). Bad input, a
controller that fails and output that cannot be written end in one line on stderr and
exit status 2; Ctrl-C in one line and 130.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from khepsim import Khepera
from khepsim.atomic import write_text_atomic
from khepsim.options import (
    MAX_SEED,
    MAX_STEPS,
    OneLineParser,
    check_folder,
    command,
    exit_status,
    int_option,
    plural,
    printable,
    use_file_backend,
    write_failure,
)
from khepsim.perturb import KINDS, check_magnitude

from .compare import UsageError, _load_controllers, _load_robot, _load_worlds
from .limits import MAX_POPULATION
from .robustness_data import AXES, DEFAULT_GRID, StudyError, StudySettings
from .robustness_study import study
from .robustness_tables import table_csv, table_markdown

#: The files written into --out besides robustness.json, in order; the chart last.
OUTPUTS = ("robustness.md", "robustness.csv", "robustness.png")
MAX_WORKERS = 512


def _axis(text: str) -> str:
    if text not in AXES:
        raise argparse.ArgumentTypeError(f"expected one of {', '.join(AXES)}, got "
                                         f"{printable(text)!r}")
    return text


def _grid_item(text: str) -> tuple[str, tuple[float, ...]]:
    """KIND=v1,v2,... as (kind, magnitudes), each checked for the kind."""
    kind, eq, values = text.partition("=")
    kind = kind.strip()
    if not eq or kind not in KINDS:
        raise argparse.ArgumentTypeError(
            f"expected KIND=v1,v2,... with KIND one of {', '.join(KINDS)}, got "
            f"{printable(text)!r}")
    out = []
    for v in values.split(","):
        try:
            out.append(check_magnitude(kind, float(v)))
        except ValueError as exc:
            msg = str(exc) if "expected" in str(exc) and v.strip() else \
                f"{kind}: expected numbers separated by commas, got {values!r}"
            raise argparse.ArgumentTypeError(printable(msg)) from None
    if len(set(out)) != len(out):
        raise argparse.ArgumentTypeError(f"{kind}: a magnitude is given twice in {values!r}")
    return kind, tuple(out)


def build_parser() -> argparse.ArgumentParser:
    """The command line; a usage error is one line and exit status 2."""
    grid = "; ".join(f"{k} {','.join(f'{v:g}' for v in g)}" for k, g in DEFAULT_GRID.items())
    p = OneLineParser(
        prog="python -m evolution.robustness",
        description="Drive controllers on robots unlike the model, over a grid of "
                    "magnitudes of each kind of difference (one kind at a time, and all "
                    "combined), and tabulate and plot how they degrade (docs/robustness.md).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--controllers", nargs="+", required=True,
                   help="controller specs as for evolution.compare: braitenberg, a rule-set "
                        "or genome file, a shipped rule set name, module:callable, "
                        "RUN/pareto.json#N; NAME=SPEC sets the name shown")
    p.add_argument("--worlds", nargs="+", required=True,
                   help="world files, shipped world names or maze suites ('heldout', a spec)")
    p.add_argument("--robot", default=None,
                   help="the base robot the differences are applied to: a robot file or a "
                        "shipped robot's name (nominal, worn); default the model")
    p.add_argument("--kinds", nargs="+", type=_axis, default=list(AXES), metavar="KIND",
                   help=f"the axes studied: some of {', '.join(AXES)}")
    p.add_argument("--grid", action="append", type=_grid_item, default=[],
                   metavar="KIND=v1,v2,...",
                   help=f"the magnitudes of one kind (repeatable), the nominal first by "
                        f"custom; defaults: {grid}")
    p.add_argument("--seeds", type=int_option(1, MAX_POPULATION), default=2,
                   help=f"noise seeds per world (0..N-1), each one episode per controller, "
                        f"1 to {MAX_POPULATION}")
    p.add_argument("--steps", type=int_option(1, MAX_STEPS), default=5000,
                   help=f"control steps of 100 ms per episode, 1 to {MAX_STEPS}")
    p.add_argument("--workers", type=int_option(1, MAX_WORKERS), default=1,
                   help="processes to run the (row, world) tasks in; no result depends on it")
    p.add_argument("--study-seed", type=int_option(0, MAX_SEED), default=0,
                   help="the seed every episode's robot is drawn from")
    p.add_argument("--out", default="runs/robustness",
                   help="output folder (created if missing); its robustness.json resumes")
    p.add_argument("--fresh", action="store_true",
                   help="replace another study's rows in --out instead of refusing")
    return p


def _settings(args: argparse.Namespace) -> StudySettings:
    grid: dict[str, tuple[float, ...]] = {}
    for kind, values in args.grid:
        if kind in grid:
            raise UsageError(f"--grid: {kind} given twice")
        grid[kind] = values
    return StudySettings(kinds=tuple(dict.fromkeys(args.kinds)), grid=grid,
                         seeds=args.seeds, steps=args.steps,
                         robot=_load_robot(args.robot) or Khepera(),
                         study_seed=args.study_seed)


def _write_outputs(out: Path, rows, settings: StudySettings, md: str) -> None:
    from .robustness_chart import plot_robustness  # matplotlib only when drawing

    texts = {"robustness.md": md, "robustness.csv": table_csv(rows, settings)}
    for name in OUTPUTS:
        path = out / name
        try:
            if name in texts:
                write_text_atomic(path, texts[name])
            else:
                plot_robustness(rows, settings, path)
        except OSError as exc:
            raise UsageError(write_failure("--out", out, exc, path)) from exc


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    settings = _settings(args)
    bad = check_folder("--out", out)
    if bad:
        raise UsageError(bad)
    worlds = _load_worlds(args.worlds)
    controllers = _load_controllers(args.controllers)
    t = time.perf_counter()
    try:
        rows = study(worlds, controllers, settings, args.workers, log=sys.stdout, out=out,
                     fresh=args.fresh)
    except StudyError as exc:
        raise UsageError(str(exc)) from exc
    except OSError as exc:  # robustness.json could not be written
        raise UsageError(write_failure("--out", out, exc)) from exc
    md = table_markdown(rows, settings)
    _write_outputs(out, rows, settings, md)
    print(f"\n{md}\n{plural(len(rows), 'row')} x {plural(len(worlds), 'world')} x "
          f"{plural(settings.seeds, 'seed')} x {plural(settings.steps, 'step')} in "
          f"{time.perf_counter() - t:.0f} s -> {printable(str(out))}")
    return 0


@command  # Ctrl-C: the line "interrupted", exit status 130 (every write is atomic)
def main(argv: list[str] | None = None) -> int:
    """Run the study; 0 when its files are written, 2 for one line on stderr (bad input or
    grid, a controller that fails, a folder holding another study), 130 for Ctrl-C."""
    use_file_backend()  # matplotlib draws files here, whatever MPLBACKEND says
    return exit_status(lambda: _main(argv), UsageError, ValueError)  # ValueError: the grid


if __name__ == "__main__":
    sys.exit(main())
