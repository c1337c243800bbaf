"""Command line: simulate one controller in one world and picture or animate the episode.

    python -m khepsim.run --world worlds/training.json --controller braitenberg \
        --steps 2000 --out run.png

``--out run.gif`` (or ``run.mp4`` where ffmpeg is installed) writes an animation instead.
A controller object with a method ``step_labels(trace) -> list[str]`` (one string per
step) gets its labels shown in the animation's corner; khepsim does not interpret them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .controllers import ControllerError, load_controller
from .sim import simulate
from .worldfile import WorldError, load_world


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m khepsim.run",
        description="Drive a simulated Khepera I through a world and write a picture or an "
                    "animation of it.",
    )
    p.add_argument("--world", required=True,
                   help="world JSON file (millimetres, degrees), e.g. worlds/training.json")
    p.add_argument("--controller", default="braitenberg",
                   help="'braitenberg', a rule-set file (.rules), a genome file, the name of a "
                        "shipped rule set (e.g. table2), or module:callable (default: braitenberg)")
    p.add_argument("--steps", type=int, default=2000,
                   help="control steps of 100 ms (default: 2000)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default: 0)")
    p.add_argument("--no-noise", action="store_true", help="turn sensor and motor noise off")
    p.add_argument("--keep-going", action="store_true",
                   help="keep driving after the goal is reached (default: stop there)")
    p.add_argument("--moments", type=int, default=4,
                   help="how many times to draw the robot with its rays (default: 4)")
    p.add_argument("--out", default="run.png",
                   help="output file: .png for a picture, .gif or .mp4 (needs ffmpeg) for an "
                        "animation (default: run.png)")
    p.add_argument("--fps", type=int, default=20,
                   help="animation frames per second (default: 20)")
    p.add_argument("--stride", type=int, default=None,
                   help="control steps per animation frame (default: at most 300 frames)")
    return p


def _step_labels(controller, trace) -> list[str] | None:
    """The controller's per-step labels, if it offers any (duck-typed)."""
    step_labels = getattr(controller, "step_labels", None)
    return list(step_labels(trace)) if callable(step_labels) else None


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.steps < 1:
        print("error: --steps must be at least 1", file=sys.stderr)
        return 2
    if args.fps < 1 or (args.stride is not None and args.stride < 1):
        print("error: --fps and --stride must be at least 1", file=sys.stderr)
        return 2
    animated = Path(args.out).suffix.lower() in (".gif", ".mp4")
    if animated:
        from .animate import AnimationError, check_format  # matplotlib only when drawing

        try:
            check_format(args.out)  # before simulating: ffmpeg may be missing
        except AnimationError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    try:
        world = load_world(args.world)
        controller = load_controller(args.controller)
    except (WorldError, ControllerError, FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    trace = simulate(world, controller, steps=args.steps, seed=args.seed,
                     noise=not args.no_noise, stop_at_goal=not args.keep_going)
    try:
        if animated:
            from .animate import animate_trace

            try:
                animate_trace(world, trace, args.out, labels=_step_labels(controller, trace),
                              fps=args.fps, stride=args.stride)
            except ValueError as exc:  # e.g. a controller's labels of the wrong length
                print(f"error: {exc}", file=sys.stderr)
                return 2
        else:
            from .plot import plot_trace  # matplotlib only when drawing

            plot_trace(world, trace, args.out, moments=args.moments)
    except OSError as exc:
        print(f"error: cannot write {args.out}: {exc}", file=sys.stderr)
        return 2
    goal = f"goal at step {trace.goal_step}" if trace.reached_goal else "goal not reached"
    print(f"{world.name}: {len(trace.pose)} steps, {goal}, {trace.checkpoints}/"
          f"{world.n_checkpoints} checkpoints, {trace.collision_steps} collision steps, "
          f"{trace.distance_cm:.1f} cm -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
