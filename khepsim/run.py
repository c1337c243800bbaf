"""Command line: simulate one controller in one world and picture or animate the episode.

    python -m khepsim.run --world worlds/training.json --controller braitenberg \
        --steps 2000 --out run.png

``--out run.gif`` (or ``run.mp4`` where ffmpeg is installed) writes an animation instead.
A controller object with a method ``step_labels(trace) -> list[str]`` (one string per
step) gets its labels shown in the animation's corner; khepsim does not interpret them.

Bad input (an option out of range, a bad world or controller file, an output that cannot
be written) ends in one line naming the option and the file and what was expected, with
exit status 2, before anything is simulated. The helpers for that (`OneLineParser`,
`int_option`, `float_option`) serve khepsim.show and controllers.analyze too.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path

from .controllers import ControllerError, load_controller
from .sim import simulate
from .worldfile import WorldError, load_world

MAX_STEPS = 1_000_000  # 28 hours of robot time; a trace costs ~100 bytes per step
MAX_SEED = 2**63 - 1  # numpy takes any non-negative seed; int64 keeps seeds storable
MAX_MOMENTS = 100  # each moment casts its rays anew: a picture, not a film
MAX_FPS = 100  # GIF frame times count in 10 ms


# ---------------------------------------------------------------- shared CLI helpers
class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, ``prog: error: ...``, exit status 2
    (argparse's own starts with the whole usage block)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {printable(message)} (see --help)\n")


def _quoted(text: str) -> str:
    return repr(text) if len(text) <= 40 else repr(text[:37] + "...")


def int_option(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse ``type`` for an integer in [lo, hi]; anything else is a one-line error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not lo <= value <= hi:
            raise argparse.ArgumentTypeError(
                f"expected an integer from {lo} to {hi}, got {_quoted(text)}")
        return value

    return parse


def float_option(lo: float, hi: float, *, lo_open: bool = False,
                 hi_open: bool = False) -> Callable[[str], float]:
    """An argparse ``type`` for a finite number in [lo, hi] (an end excluded if it is
    ``_open``): ``nan`` and ``inf``, which float() accepts, are errors."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        above = value > lo if lo_open else value >= lo
        below = value < hi if hi_open else value <= hi
        if not (math.isfinite(value) and above and below):
            span = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
            raise argparse.ArgumentTypeError(
                f"expected a finite number in {span}, got {_quoted(text)}")
        return value

    return parse


def printable(text: str) -> str:
    """``text`` with control and other unprintable characters (a newline, an escape
    sequence, a lone surrogate) shown as '?', so a message stays one clean line."""
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() or ch == " " else "?" for ch in text)


def one_line(exc: BaseException) -> str:
    """An exception's message as one line (a RuleSyntaxError adds the source line and a
    caret below it: the first line names file, line and column)."""
    text = str(exc).strip()
    return printable(text.splitlines()[0]) if text else type(exc).__name__


def picture_formats() -> set[str]:
    """File suffixes matplotlib can write a picture in (.png, .pdf, .svg, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return {f".{ext}" for ext in FigureCanvasBase.get_supported_filetypes()}


def check_output(option: str, out: str | Path, suffixes: set[str]) -> str | None:
    """Why the file ``out`` cannot be written, or None; creates its folder if missing.

    ``suffixes`` are the lower-case extensions accepted, "" for none.
    """
    path = Path(out)
    try:
        if not str(out):
            return f"{option}: expected a file name, got an empty string"
        if path.is_dir():
            return f"{option} {out}: expected a file to write, got a directory"
        if path.suffix.lower() not in suffixes:
            got = f"{path.suffix!r}" if path.suffix else "no extension"
            listed = ", ".join(sorted(suffixes - {""})) + (" (or none)" if "" in suffixes else "")
            return f"{option} {out}: expected a file name ending in {listed}; got {got}"
        path.parent.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
        reason = getattr(exc, "strerror", None) or str(exc)
        return f"{option} {out}: cannot create the folder {path.parent}: {reason}"
    return None


# ---------------------------------------------------------------- the command
def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="python -m khepsim.run",
        description="Drive a simulated Khepera I through a world and write a picture or an "
                    "animation of it.",
    )
    p.add_argument("--world", required=True,
                   help="world JSON file (millimetres, degrees), e.g. worlds/training.json")
    p.add_argument("--controller", default="braitenberg",
                   help="'braitenberg', a rule-set file (.rules), a genome file, the name of a "
                        "shipped rule set (e.g. table2), or module:callable (default: braitenberg)")
    p.add_argument("--steps", type=int_option(1, MAX_STEPS), default=2000,
                   help=f"control steps of 100 ms, 1 to {MAX_STEPS} (default: 2000)")
    p.add_argument("--seed", type=int_option(0, MAX_SEED), default=0,
                   help="noise seed, a non-negative integer (default: 0)")
    p.add_argument("--no-noise", action="store_true", help="turn sensor and motor noise off")
    p.add_argument("--keep-going", action="store_true",
                   help="keep driving after the goal is reached (default: stop there)")
    p.add_argument("--moments", type=int_option(0, MAX_MOMENTS), default=4,
                   help=f"how many times to draw the robot with its rays, 0 to {MAX_MOMENTS} "
                        f"(default: 4)")
    p.add_argument("--out", default="run.png",
                   help="output file: .png (or another picture format: .pdf, .svg, ...) for "
                        "a picture, .gif or .mp4 (needs ffmpeg) for an animation; a missing "
                        "folder is created (default: run.png)")
    p.add_argument("--fps", type=int_option(1, MAX_FPS), default=20,
                   help=f"animation frames per second, 1 to {MAX_FPS} (default: 20)")
    p.add_argument("--stride", type=int_option(1, MAX_STEPS), default=None,
                   help="control steps per animation frame (default: at most 300 frames)")
    return p


def _step_labels(controller, trace) -> list[str] | None:
    """The controller's per-step labels, if it offers any (duck-typed)."""
    step_labels = getattr(controller, "step_labels", None)
    return list(step_labels(trace)) if callable(step_labels) else None


def _error(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    animated = Path(args.out).suffix.lower() in (".gif", ".mp4")
    if animated:
        from .animate import AnimationError, check_format  # matplotlib only when drawing

        try:
            check_format(args.out)  # before simulating: ffmpeg may be missing
        except AnimationError as exc:
            return _error(f"--out: {one_line(exc)}")
    problem = check_output("--out", args.out, picture_formats() | {".gif", ".mp4"})
    if problem:
        return _error(problem)
    try:
        world = load_world(args.world)
    except (WorldError, ValueError, OSError) as exc:
        return _error(f"--world: {one_line(exc)}")
    try:
        controller = load_controller(args.controller)
    except (ControllerError, ValueError, OSError) as exc:
        return _error(f"--controller: {one_line(exc)}")
    try:
        trace = simulate(world, controller, steps=args.steps, seed=args.seed,
                         noise=not args.no_noise, stop_at_goal=not args.keep_going)
    except ValueError as exc:  # a controller that commands NaN part-way through
        return _error(f"--controller: {one_line(exc)}")
    try:
        if animated:
            from .animate import animate_trace

            try:
                animate_trace(world, trace, args.out, labels=_step_labels(controller, trace),
                              fps=args.fps, stride=args.stride)
            except ValueError as exc:  # e.g. a controller's labels of the wrong length
                return _error(one_line(exc))
        else:
            from .plot import plot_trace  # matplotlib only when drawing

            plot_trace(world, trace, args.out, moments=args.moments)
    except OSError as exc:
        return _error(f"--out {args.out}: cannot write it: {exc.strerror or exc}")
    goal = f"goal at step {trace.goal_step}" if trace.reached_goal else "goal not reached"
    print(f"{printable(world.name)}: {len(trace.pose)} steps, {goal}, {trace.checkpoints}/"
          f"{world.n_checkpoints} checkpoints, {trace.collision_steps} collision steps, "
          f"{trace.distance_cm:.1f} cm -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
