"""The named presets: bundles of `RunConfig` settings (``--preset NAME``).

"paper" is the paper's GA as it stands; "robust" the recipe of docs/generalization.md;
"robust-randomized" that recipe trained under randomization (docs/robustness.md).
"""

from __future__ import annotations

from dataclasses import replace

from controllers.fitness import FitnessWeights

from .config import ConfigError, RunConfig

# The recipe of docs/generalization.md as first shipped: many generated mazes, jittered
# starts, a collision term that outweighs the distance it buys, and the final controller
# chosen on held-out mazes among 6 restarts of 100 x 40. Every value is argued with
# measurements there; it made the shipped robust_seed0-2 controllers, and about 12
# minutes on 2 cores. (Validation in batches gives the same results as every generation.)
_FULL = {
    "worlds": ("seeds=1000-1031,cols=3-5,rows=3-4,cell=120-260",),
    "worlds_per_generation": 8,
    "validate": ("seeds=600-647,cols=4-6,rows=3-5,cell=120-260",),
    "validate_top": 3,
    "validate_steps": 5000,
    "validate_every": 10,
    "val_w_collisions": -16.0,
    "select_by": "validation",
    "restarts": 6,
    "jitter_mm": 15.0,
    "jitter_deg": 20.0,
    "init_toggle_p": 0.15,
    "population": 100,
    "generations": 40,
    "steps": 2000,
    "tournament": 3,
    "elite": 2,
    "mutpb": 0.01,
    "no_rule": "hold",
    "weights": FitnessWeights(collisions=-6.0, distance=0.2),
}

#: Named bundles of settings; a preset changes only what it names.
PRESETS: dict[str, dict] = {
    "paper": {},
    # The recipe of docs/generalization.md; its restarts chosen with a target on the
    # validation mazes first (seed 7 chose a wall scraper without it). The shipped
    # robust_seed0-2 were chosen alike: each already met it.
    "robust": {**_FULL, "restart_min_goal": 0.9, "restart_max_collisions": 10.0},
    # The first recipe as it was, without the target between restarts.
    "robust-full": _FULL,
    # The first recipe trained under randomization (docs/robustness.md): each generation
    # and training maze a robot drawn from the reality-gap targets' ranges, a dead sensor
    # included, and rules made cheap, so that a second rule doing what another does from
    # another sensor costs little (the paper's -100 per rule and -10 per condition punish
    # the redundancy a dead sensor needs). Measured on single runs: a dead sensor or all
    # the differences at once cost a tenth of the collision steps they cost the robust
    # recipe's. It made the shipped robust_randomized_seed0-1 controllers.
    "robust-randomized": {
        **_FULL,
        "randomize": "realistic",
        "weights": FitnessWeights(collisions=-6.0, distance=0.2, rules=-10.0,
                                  fuzzy_sets=-1.0),
    },
}


def preset(name: str, **overrides) -> RunConfig:
    """The RunConfig of a named preset, with ``overrides`` on top."""
    if name not in PRESETS:
        raise ConfigError(f"preset: expected one of {', '.join(PRESETS)}, got {name!r}")
    return replace(RunConfig(**PRESETS[name]), **overrides)
