"""Compare controllers across worlds over noise seeds: ``python -m evolution.compare``.

    python -m evolution.compare --worlds worlds/training.json worlds/new1.json \
        --controllers table2 avoider braitenberg --seeds 10 --out runs/compare

Every controller runs in every world once per noise seed, all seeds of a pair at once
(one batched population). Writes ``comparison.md``, ``comparison.csv`` and
``comparison.png``: goal reached (share of seeds), the step of reaching it,
checkpoints, collision steps, distance and fitness (eq. 18), with mean and spread.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.fitness import FitnessWeights, score_episode
from khepsim import World, WorldError, simulate_population
from khepsim.atomic import write_text_atomic
from khepsim.controller_spec import ControllerError, resolve_controller
from khepsim.mazes import load_worlds

METRICS = ("goal", "goal_step", "checkpoints", "collisions", "distance_cm", "fitness")


@dataclass
class Cell:
    """One controller in one world: a value per seed for each metric."""

    controller: str
    world: str
    n_checkpoints: int
    values: dict[str, np.ndarray]

    def mean_sd(self, metric: str) -> tuple[float, float]:
        v = self.values[metric]
        v = v[~np.isnan(v)]
        return (float(v.mean()), float(v.std())) if len(v) else (float("nan"), float("nan"))


def population_of(controller, n: int):
    """A readings (n, 8) -> commands (n, 2) function driving n copies of ``controller``.

    Rule bases become one batched fuzzy population; controllers that accept a batch
    (a ``batched`` attribute, like the Braitenberg vehicle) are used as they are;
    anything else is called row by row.
    """
    rulebase = getattr(controller, "rulebase", None)
    if rulebase is not None:
        from controllers import FuzzyPopulation

        return FuzzyPopulation([rulebase] * n, no_rule=getattr(controller, "no_rule", "zero"))
    if getattr(controller, "batched", False):
        return controller
    return lambda readings: np.array([controller(r) for r in readings], dtype=float)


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


def run_cell(world: World, name: str, controller, seeds: list[int], steps: int,
             weights: FitnessWeights) -> Cell:
    """One controller in one world, all seeds in one batch."""
    traces = simulate_population(world, population_of(controller, len(seeds)), seeds, steps,
                                 record=False)
    return _cell(world, name, getattr(controller, "rulebase", None), traces, weights)


def run_world(world: World, controllers: dict[str, object], seeds: list[int], steps: int,
              weights: FitnessWeights) -> list[Cell]:
    """Every controller in one world. The rule bases that share a ``no_rule`` setting run
    as one batched population (every controller x seed at once: the per-step cost is
    paid once, not once per controller); other controllers run one by one. A robot's
    episode depends only on its own seed, so the batching changes no result."""
    from controllers import FuzzyPopulation

    groups: dict[str, list[str]] = {}
    cells: dict[str, Cell] = {}
    for name, ctl in controllers.items():
        if getattr(ctl, "rulebase", None) is not None:
            groups.setdefault(getattr(ctl, "no_rule", "zero"), []).append(name)
        else:
            cells[name] = run_cell(world, name, ctl, seeds, steps, weights)
    for no_rule, names in groups.items():
        rbs = [controllers[n].rulebase for n in names]
        pop = FuzzyPopulation([rb for rb in rbs for _ in seeds], no_rule=no_rule)
        traces = simulate_population(world, pop, seeds * len(names), steps, record=False)
        for k, (name, rb) in enumerate(zip(names, rbs, strict=True)):
            cells[name] = _cell(world, name, rb, traces[k * len(seeds):(k + 1) * len(seeds)],
                                weights)
    return [cells[name] for name in controllers]


def compare(worlds: list[World], controllers: dict[str, object], seeds: int = 10,
            steps: int = 5000, weights: FitnessWeights | None = None,
            log=None) -> list[Cell]:
    """Every controller in every world over noise seeds 0..seeds-1."""
    weights = weights or FitnessWeights()
    cells = []
    for world in worlds:
        t = time.perf_counter()
        row = run_world(world, controllers, list(range(seeds)), steps, weights)
        cells += row
        if log is not None:
            goals = ", ".join(f"{c.controller} {c.mean_sd('goal')[0]:.0%}" for c in row)
            print(f"{world.name:>20}: goal {goals} ({time.perf_counter() - t:.1f} s)",
                  file=log, flush=True)
    return cells


def _fmt(cell: Cell, metric: str) -> str:
    m, sd = cell.mean_sd(metric)
    if metric == "goal":
        return f"{m:.0%}"
    if np.isnan(m):
        return "-"
    return f"{m:.0f} ± {sd:.0f}" if metric != "checkpoints" else (
        f"{m:.1f} ± {sd:.1f} / {cell.n_checkpoints}")


def table_markdown(cells: list[Cell]) -> str:
    head = ("| world | controller | goal reached | step of reaching it | checkpoints | "
            "collision steps | distance (cm) | fitness |")
    rows = [head, "|" + "---|" * 8]
    for c in cells:
        rows.append(f"| {c.world} | {c.controller} | "
                    + " | ".join(_fmt(c, m) for m in METRICS) + " |")
    return "\n".join(rows) + "\n"


def table_csv(cells: list[Cell]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["world", "controller", "seeds"]
               + [f"{m}_{s}" for m in METRICS for s in ("mean", "sd")])
    for c in cells:
        w.writerow([c.world, c.controller, len(c.values["goal"])]
                   + [f"{x:.6g}" for m in METRICS for x in c.mean_sd(m)])
    return buf.getvalue()


def summary_markdown(cells: list[Cell]) -> str:
    """One row per controller over all its worlds and seeds: goal share, steps to the
    goal (of the episodes that reached it), collision steps and distance per episode."""
    head = ("| controller | worlds | episodes | goal reached | steps to goal | "
            "collision steps per episode | distance per episode (cm) |")
    rows = [head, "|" + "---|" * 7]
    for name in dict.fromkeys(c.controller for c in cells):
        mine = [c for c in cells if c.controller == name]

        def pooled(metric: str, mine=mine) -> np.ndarray:
            v = np.concatenate([c.values[metric] for c in mine])
            return v[~np.isnan(v)]

        steps = pooled("goal_step")
        rows.append(f"| {name} | {len(mine)} | {len(pooled('goal'))} | "
                    f"{pooled('goal').mean():.0%} | "
                    f"{f'{steps.mean():.0f}' if len(steps) else '-'} | "
                    f"{pooled('collisions').mean():.1f} | {pooled('distance_cm').mean():.0f} |")
    return "\n".join(rows) + "\n"


def plot_comparison(cells: list[Cell], path: Path) -> None:
    """Grouped bars: goal share and mean checkpoint share per world and controller."""
    import matplotlib.pyplot as plt

    from khepsim.plot import save_figure

    worlds = list(dict.fromkeys(c.world for c in cells))
    names = list(dict.fromkeys(c.controller for c in cells))
    fig, axes = plt.subplots(2, 1, figsize=(max(7, 1.4 * len(worlds) * len(names) / 3), 7),
                             sharex=True)
    width = 0.8 / len(names)
    x = np.arange(len(worlds))
    for k, name in enumerate(names):
        by_world = {c.world: c for c in cells if c.controller == name}
        goal = [by_world[w].mean_sd("goal")[0] for w in worlds]
        ck = [by_world[w].mean_sd("checkpoints")[0] / by_world[w].n_checkpoints
              for w in worlds]
        ck_sd = [by_world[w].mean_sd("checkpoints")[1] / by_world[w].n_checkpoints
                 for w in worlds]
        axes[0].bar(x + k * width, goal, width, label=name)
        axes[1].bar(x + k * width, ck, width, yerr=ck_sd, capsize=2)
    axes[0].set_ylabel("goal reached (share of seeds)")
    axes[1].set_ylabel("checkpoints (share, mean ± sd)")
    for ax in axes:
        ax.set_ylim(0, 1.05)
        ax.grid(axis="y", alpha=0.3)
    axes[1].set_xticks(x + 0.4 - width / 2, worlds, rotation=20)
    axes[0].legend(fontsize=8, ncol=min(3, len(names)))
    save_figure(fig, path)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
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
    p.add_argument("--seeds", type=int, default=10, help="noise seeds per pair (0..N-1)")
    p.add_argument("--steps", type=int, default=5000, help="control steps per episode")
    p.add_argument("--out", default="runs/compare", help="output folder")
    return p


def _default_name(spec: str) -> str:
    """The name a controller gets in the table: its file's stem; a member of a run's
    pareto.json or hall_of_fame.json (``FILE.json#N``) keeps its number."""
    base, hash_, index = spec.rpartition("#")
    return f"{Path(base).stem}#{index}" if hash_ and base.lower().endswith(".json") \
        else Path(spec).stem


def main(argv: list[str] | None = None) -> int:
    from khepsim.options import MAX_STEPS

    from .config import MAX_POPULATION

    args = build_parser().parse_args(argv)
    # Bounded like a run's settings: a typo must not run for a year or fill the memory
    # (the seeds of every rule base run as one population).
    for option, value, most in (("--seeds", args.seeds, MAX_POPULATION),
                                ("--steps", args.steps, MAX_STEPS)):
        if not 1 <= value <= most:
            print(f"error: {option}: expected 1 to {most}, got {value}", file=sys.stderr)
            return 2
    try:
        worlds = load_worlds(args.worlds)
        controllers = {}
        for spec in args.controllers:
            name, _, target = spec.rpartition("=") if "=" in spec else ("", "", spec)
            name = name or _default_name(target)
            if name in controllers:  # two files of one stem would share a row
                raise ValueError(f"--controllers: two controllers named {name!r}; name them "
                                 f"apart as NAME=SPEC, e.g. {name}-2={target}")
            controllers[name] = resolve_controller(target)
    except (WorldError, ControllerError, FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"error: --out: cannot create the folder {out} ({exc.strerror})", file=sys.stderr)
        return 2
    t = time.perf_counter()
    cells = compare(worlds, controllers, args.seeds, args.steps, log=sys.stdout)
    md = table_markdown(cells)
    summary = summary_markdown(cells)
    write_text_atomic(out / "comparison.md", md)
    write_text_atomic(out / "summary.md", summary)
    write_text_atomic(out / "comparison.csv", table_csv(cells))
    plot_comparison(cells, out / "comparison.png")
    print(f"\n{md}\n{summary}\n{len(cells)} pairs x {args.seeds} seeds x {args.steps} steps in "
          f"{time.perf_counter() - t:.0f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
