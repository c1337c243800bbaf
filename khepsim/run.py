"""Command line: simulate one controller in one world and picture or animate the episode.

    python -m khepsim.run --world worlds/training.json --controller braitenberg \
        --steps 2000 --out run.png

``--out run.gif`` (or ``run.mp4`` where ffmpeg is installed) writes an animation instead.
A controller object with a method ``step_labels(trace) -> list[str]`` (one string per
step) gets its labels shown in the animation's corner; khepsim does not interpret them.

Bad input (an option out of range, a bad world or controller file, an output that cannot
be written) ends in one line naming the option and the file and what was expected, with
exit status 2, before anything is simulated (helpers in `khepsim.options`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .controller_spec import ControllerError, resolve_controller
from .options import (
    MAX_SEED,
    MAX_STEPS,
    OneLineParser,
    check_output,
    int_option,
    one_line,
    picture_formats,
    printable,
)
from .sim import simulate
from .worldfile import WorldError, load_world

MAX_MOMENTS = 100  # each moment casts its rays anew: a picture, not a film
MAX_FPS = 100  # GIF frame times count in 10 ms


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
        controller = resolve_controller(args.controller)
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
