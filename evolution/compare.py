"""Compare controllers across worlds over noise seeds: ``python -m evolution.compare``.

    python -m evolution.compare --worlds worlds/training.json worlds/new1.json \
        --controllers table2 avoider braitenberg --seeds 10 --out runs/compare

Every controller runs in every world once per noise seed, all seeds of a pair at once
(one batched population). Writes ``comparison.md``, ``summary.md``, ``comparison.csv``
and ``comparison.png`` (`evolution.compare_tables`, `evolution.compare_chart`: a panel
per metric): goal reached
(share of seeds), the step of reaching it, checkpoints, collision steps, distance and
fitness (eq. 18), with mean and spread. Bad input, a controller that fails mid-episode
and output that cannot be written end in one line on stderr and exit status 2; Ctrl-C
in one line and 130.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from controllers.fitness import FitnessWeights, score_episode
from khepsim import (
    RobotFileError,
    SimulationSettings,
    World,
    WorldError,
    load_robot,
    simulate,
    simulate_population,
)
from khepsim.atomic import write_text_atomic
from khepsim.controller_spec import ControllerError, resolve_controller
from khepsim.options import (
    MAX_STEPS,
    OneLineParser,
    command,
    exit_status,
    int_option,
    one_line,
    plural,
    printable,
    use_file_backend,
    write_failure,
)
from khepsim.suites import load_worlds

from .compare_tables import METRICS, Cell, summary_markdown, table_csv, table_markdown
from .limits import MAX_POPULATION


class ControllerRunError(Exception):
    """A controller that failed part-way through an episode (the user's code raised, or
    it returned something that is not two finite wheel commands): one line naming the
    controller, the world and the exception."""

    def __init__(self, controller: str, world: str, exc: BaseException):
        step = getattr(exc, "control_step", None)  # set by the simulator where it can
        at = f" in control step {step}" if step is not None else ""
        what = type(exc).__name__ + (f": {one_line(exc)}" if str(exc).strip() else "")
        super().__init__(f"--controllers {printable(controller)}: failed in world "
                         f"{printable(world)}{at}: {what}")


def _stateful(controller) -> bool:
    """Whether ``controller`` keeps state between calls (the simulator's convention: it
    has ``reset()``) and takes one robot's readings at a time. One instance driving every
    seed row by row would mix their states, so such a controller runs one seed at a time."""
    return (callable(getattr(controller, "reset", None))
            and getattr(controller, "rulebase", None) is None
            and not getattr(controller, "batched", False))


def population_of(controller, n: int) -> Callable[[np.ndarray], np.ndarray]:
    """A readings (n, 8) -> commands (n, 2) function driving n copies of ``controller``.

    Rule bases become one batched fuzzy population; controllers that accept a batch
    (a ``batched`` attribute, like the Braitenberg vehicle) are used as they are;
    anything else is called row by row (so it must be stateless: see `_stateful`).
    """
    rulebase = getattr(controller, "rulebase", None)
    if rulebase is not None:
        from controllers import FuzzyPopulation

        return FuzzyPopulation([rulebase] * n, no_rule=getattr(controller, "no_rule", "zero"))
    if getattr(controller, "batched", False):
        return controller
    return lambda readings: np.array([_command(controller(r)) for r in readings])


def _command(out) -> np.ndarray:
    """One robot's command (v0, v1) as floats; anything else is a ValueError saying what
    came instead (numpy's own message speaks of inhomogeneous shapes)."""
    try:
        v = np.asarray(out, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        v = None
    if v is None or v.shape != (2,):
        text = repr(out)
        raise ValueError("expected two wheel commands (v0, v1), got "
                         + (text if len(text) <= 60 else text[:57] + "..."))
    return v


def _cell(world: World, name: str, rulebase, traces: list, weights: FitnessWeights) -> Cell:
    vals = {m: np.empty(len(traces)) for m in METRICS}
    for i, tr in enumerate(traces):
        vals["goal"][i] = float(tr.reached_goal)
        vals["goal_step"][i] = np.nan if tr.goal_step is None else tr.goal_step
        vals["checkpoints"][i] = tr.checkpoints
        vals["collisions"][i] = tr.collision_steps
        vals["distance_cm"][i] = tr.distance_cm
        vals["fitness"][i] = score_episode(weights, tr, rulebase).fitness
    return Cell(name, world.name, world.n_checkpoints, vals)


def run_cell(world: World, name: str, controller, seeds: list[int],
             settings: SimulationSettings, weights: FitnessWeights) -> Cell:
    """One controller in one world, its episodes run by ``settings`` (steps, robot): all
    seeds in one batch, or one seed at a time (with a ``reset()`` before each) for a
    stateful controller that takes one robot at a time.

    Raises:
        ControllerRunError: the controller failed mid-episode (any exception of its code).
        WorldError: the world itself cannot be driven (its start pose is in a wall).
    """
    try:
        if _stateful(controller):
            traces = [simulate(world, controller, seed=s, settings=settings, record=False)
                      for s in seeds]
        else:
            traces = simulate_population(world, population_of(controller, len(seeds)), seeds,
                                         settings=settings, record=False)
        return _cell(world, name, getattr(controller, "rulebase", None), traces, weights)
    except WorldError:
        raise  # the world's fault, not the controller's: reported as the world's
    except (Exception, SystemExit) as exc:  # user code: a sys.exit() in it is a failure too
        raise ControllerRunError(name, world.name, exc) from exc


def _run_rulebases(world: World, controllers: dict[str, object], names: list[str],
                   no_rule: str, seeds: list[int], settings: SimulationSettings,
                   weights: FitnessWeights) -> list[Cell]:
    """The rule bases ``names`` (one ``no_rule`` setting) as one batched population."""
    from controllers import FuzzyPopulation

    try:
        rbs = [controllers[n].rulebase for n in names]
        pop = FuzzyPopulation([rb for rb in rbs for _ in seeds], no_rule=no_rule)
        traces = simulate_population(world, pop, seeds * len(names), settings=settings,
                                     record=False)
        return [_cell(world, name, rb, traces[k * len(seeds):(k + 1) * len(seeds)], weights)
                for k, (name, rb) in enumerate(zip(names, rbs, strict=True))]
    except WorldError:
        raise
    except Exception as exc:  # a module:callable may bring its own rule base
        raise ControllerRunError(", ".join(names), world.name, exc) from exc


def run_world(world: World, controllers: dict[str, object], seeds: list[int],
              settings: SimulationSettings, weights: FitnessWeights) -> list[Cell]:
    """Every controller in one world, episodes run by ``settings``. The rule bases that
    share a ``no_rule`` setting run as one batched population (every controller x seed at
    once: the per-step cost is
    paid once, not once per controller); other controllers run one by one. A robot's
    episode depends only on its own seed, so the batching changes no result.

    Raises:
        ControllerRunError: a controller failed mid-episode.
    """
    groups: dict[str, list[str]] = {}
    cells: dict[str, Cell] = {}
    for name, ctl in controllers.items():
        if getattr(ctl, "rulebase", None) is not None:
            groups.setdefault(getattr(ctl, "no_rule", "zero"), []).append(name)
        else:
            cells[name] = run_cell(world, name, ctl, seeds, settings, weights)
    for no_rule, names in groups.items():
        row = _run_rulebases(world, controllers, names, no_rule, seeds, settings, weights)
        cells.update(zip(names, row, strict=True))
    return [cells[name] for name in controllers]


def compare(worlds: list[World], controllers: dict[str, object], seeds: int = 10,
            settings: SimulationSettings | None = None, weights: FitnessWeights | None = None,
            log=None) -> list[Cell]:
    """Every controller in every world over noise seeds 0..seeds-1, episodes run by
    ``settings`` (default: 5000 steps, the model's robot, with noise); ``log``: a text
    file that gets one line per world, its goal shares and seconds."""
    weights = weights or FitnessWeights()
    settings = settings or SimulationSettings()
    cells = []
    for world in worlds:
        t = time.perf_counter()
        row = run_world(world, controllers, list(range(seeds)), settings, weights)
        cells += row
        if log is not None:
            goals = ", ".join(f"{c.controller} {c.mean_sd('goal')[0]:.0%}" for c in row)
            print(f"{world.name:>20}: goal {goals} ({time.perf_counter() - t:.1f} s)",
                  file=log, flush=True)
    return cells


def plot_comparison(cells: list[Cell], path: Path) -> None:
    """The chart of every metric (see `evolution.compare_chart`), written to ``path``."""
    from .compare_chart import plot_comparison as plot  # matplotlib only when drawing

    plot(cells, path)


def build_parser() -> argparse.ArgumentParser:
    """The command line; a usage error is one line and exit status 2."""
    p = OneLineParser(
        prog="python -m evolution.compare",
        description="Run controllers in worlds over noise seeds and tabulate the results.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--worlds", nargs="+", required=True,
                   help="world files, shipped world names or generated-maze suites "
                        "(a name such as 'heldout' or a spec; see docs/mazes.md)")
    p.add_argument("--controllers", nargs="+", required=True,
                   help="controller specs: braitenberg, a rule-set or genome file, a shipped "
                        "rule set name (table2, avoider, wall_follower), module:callable, "
                        "RUN/pareto.json#N or RUN/hall_of_fame.json#N (member N of a run's "
                        "front or hall of fame); NAME=SPEC sets the name shown in the table")
    # Bounded like a run's settings: a typo must not run for a year or fill the memory
    # (the seeds of every rule base run as one population).
    p.add_argument("--seeds", type=int_option(1, MAX_POPULATION), default=10,
                   help=f"noise seeds per pair (0..N-1), 1 to {MAX_POPULATION}")
    p.add_argument("--steps", type=int_option(1, MAX_STEPS), default=5000,
                   help=f"control steps of 100 ms per episode, 1 to {MAX_STEPS}")
    p.add_argument("--robot", default=None,
                   help="a robot file (docs/model.md, 'Robot differences') or a shipped "
                        "robot's name (nominal, worn): how the simulated Khepera differs "
                        "from the model; default the model")
    p.add_argument("--out", default="runs/compare", help="output folder (created if missing)")
    return p


class UsageError(Exception):
    """Input that cannot run or output that cannot be written: one line, exit status 2."""


def _default_name(spec: str) -> str:
    """The name a controller gets in the table: its file's stem; a member of a run's
    pareto.json or hall_of_fame.json (``FILE.json#N``) keeps its number."""
    base, hash_, index = spec.rpartition("#")
    return f"{Path(base).stem}#{index}" if hash_ and base.lower().endswith(".json") \
        else Path(spec).stem


def _os_reason(exc: OSError) -> str:
    """Why reading a file failed, in a few words ("File name too long")."""
    return printable(exc.strerror or one_line(exc))


def _load_worlds(items: list[str]) -> list[World]:
    try:
        return load_worlds(items)
    except (WorldError, ValueError) as exc:
        raise UsageError(one_line(exc)) from exc
    except OSError as exc:  # a name over the system's limit, a folder given as a file
        name = printable(str(exc.filename)) if exc.filename else "a world"
        raise UsageError(f"--worlds {name}: cannot read it: {_os_reason(exc)}") from exc


def _load_controllers(specs: list[str]) -> dict[str, object]:
    """Controllers by the name shown in the table (NAME=SPEC, else the spec's stem)."""
    controllers: dict[str, object] = {}
    for spec in specs:
        name, _, target = spec.rpartition("=") if "=" in spec else ("", "", spec)
        name = name or _default_name(target)
        if name in controllers:  # two files of one stem would share a row
            raise UsageError(f"--controllers: two controllers named {printable(name)!r}; name "
                             f"them apart as NAME=SPEC, e.g. {printable(name)}-2={target}")
        try:
            controllers[name] = resolve_controller(target)
        except (ControllerError, ValueError) as exc:
            raise UsageError(one_line(exc)) from exc
        except OSError as exc:
            raise UsageError(f"--controllers {printable(target)}: cannot read it: "
                             f"{_os_reason(exc)}") from exc
    return controllers


def _load_robot(spec: str | None):
    try:
        return load_robot(spec) if spec else None
    except RobotFileError as exc:
        raise UsageError(f"--robot: {one_line(exc)}") from exc


#: The files written into --out, in order; the chart last (the slowest to make).
OUTPUTS = ("comparison.md", "summary.md", "comparison.csv", "comparison.png")


def _prepare_out(out: Path) -> None:
    """Create ``out`` and check a file can be made in it, before any simulating (a read-
    only folder or a name over the system's limit must not cost the whole comparison).
    The probe has the name of the longest temporary file a write makes there."""
    if "\0" in str(out):
        raise UsageError(f"--out {printable(str(out))}: expected a folder name, got one with "
                         f"a NUL character")
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".comparison.png.", suffix=".tmp.png")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:  # the error names the probe: write_failure names comparison.png
        raise UsageError(write_failure("--out", out, exc)) from exc


def _write_outputs(out: Path, cells: list[Cell], md: str, summary: str) -> None:
    """The tables and the chart, each written atomically (a full disk leaves the old file)."""
    texts = {"comparison.md": md, "summary.md": summary, "comparison.csv": table_csv(cells)}
    for name in OUTPUTS:
        path = out / name
        try:
            if name in texts:
                write_text_atomic(path, texts[name])
            else:
                plot_comparison(cells, path)
        except OSError as exc:  # a full disk, a folder where the file goes, a long name
            raise UsageError(write_failure("--out", out, exc, path)) from exc


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    worlds = _load_worlds(args.worlds)
    controllers = _load_controllers(args.controllers)
    settings = SimulationSettings(steps=args.steps, robot=_load_robot(args.robot))
    _prepare_out(out)
    t = time.perf_counter()
    try:
        cells = compare(worlds, controllers, args.seeds, settings, log=sys.stdout)
    except WorldError as exc:  # e.g. a start pose in a wall, found only when driving
        raise UsageError(f"--worlds: {one_line(exc)}") from exc
    md = table_markdown(cells)
    summary = summary_markdown(cells)
    _write_outputs(out, cells, md, summary)
    print(f"\n{md}\n{summary}\n{plural(len(cells), 'pair')} x {plural(args.seeds, 'seed')} "
          f"x {plural(args.steps, 'step')} in {time.perf_counter() - t:.0f} s -> "
          f"{printable(str(out))}")
    return 0


@command  # Ctrl-C: the line "interrupted", exit status 130 (every write is atomic)
def main(argv: list[str] | None = None) -> int:
    """The command: exit status 0, 2 (bad input, a failing controller, output that cannot
    be written: one line on stderr) or 130 (Ctrl-C)."""
    use_file_backend()  # before matplotlib is imported: MPLBACKEND must not matter
    return exit_status(lambda: _main(argv), UsageError, ControllerRunError)


if __name__ == "__main__":
    sys.exit(main())
