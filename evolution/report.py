"""Pictures and files of a finished run: fitness curve, best trajectory, best rules."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from controllers import FuzzyController, decode_genome, save_rules
from khepsim import World, simulate

if TYPE_CHECKING:
    from .runner import RunResult


def plot_fitness(logbook, path: Path, first_goal: int | None = None) -> None:
    """Best and average fitness by generation, like the paper's Fig. 12."""
    import matplotlib.pyplot as plt

    from khepsim.plot import save_figure

    gen = np.array(logbook.select("gen"))
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(gen, logbook.select("max"), label="best", color="tab:red")
    ax.plot(gen, logbook.select("avg"), label="average", color="tab:blue")
    if first_goal is not None:
        ax.axvline(first_goal, color="tab:green", ls="--", lw=1,
                   label=f"goal first reached (gen {first_goal})")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness, eq. (18)")
    ax.grid(alpha=0.3)
    ax.legend()
    save_figure(fig, path)


def write_report(result: RunResult, world: World) -> None:
    """best.rules, fitness.png and trajectory.png (the best episode replayed exactly)."""
    out = result.out
    rb = decode_genome([int(c) for c in result.best_genome])
    save_rules(rb, out / "best.rules")
    plot_fitness(result.logbook, out / "fitness.png", result.first_goal_generation)
    from khepsim.plot import plot_trace

    trace = simulate(world, FuzzyController(rb, no_rule=result.config.no_rule),
                     steps=result.config.steps,
                     seed=result.best_noise_seed, noise=result.config.noise)
    goal = f"at step {trace.goal_step}" if trace.reached_goal else "not reached"
    plot_trace(world, trace, out / "trajectory.png",
               title=f"best, found in generation {result.best_generation}: "
                     f"{trace.checkpoints}/{world.n_checkpoints} checkpoints, goal {goal}")
