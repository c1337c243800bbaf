"""The names and bounds a run's settings are checked against (`config.RunConfig.check`)."""

MUTATION_READINGS = ("per-bit", "per-individual")
#: Crossover operators by name (DEAP's cxTwoPoint, cxOnePoint, cxUniform; `evolution.operators`).
CROSSOVERS = ("two-point", "one-point", "uniform")
#: Parent selections by name; "nsga2" (DEAP's selNSGA2) is the multi-objective one.
SELECTIONS = ("tournament", "roulette", "best", "random", "nsga2")
#: The terms of eq. (18) that a multi-objective run may take as objectives, each with its
#: sense: +1 maximized (DEAP fitness weight 1.0), -1 minimized (weight -1.0); with the
#: revised fitness' smoothness terms (wheel_change and spin, means per step in speed
#: units, docs/model.md "The revised fitness (smoothness)"), both minimized.
OBJECTIVES = {"checkpoints": 1, "collisions": -1, "distance": 1, "rules": -1, "fuzzy_sets": -1,
              "wheel_change": -1, "spin": -1}
AGGREGATES = ("mean", "min")
SELECT_BY = ("training", "validation")
#: Bounds that keep a typo from filling the machine's memory or running for a year
#: (steps and seeds: the bounds every command line shares).
MAX_POPULATION = 100_000
MAX_GENERATIONS = 100_000
MAX_HALL_OF_FAME = 10_000
MAX_RESTARTS = 100
MAX_VALIDATE_SEEDS = 100
#: A fitness weight's largest magnitude: the paper's are 3-100, and one near float's
#: largest would overflow eq. (18) to infinity, which no selection can rank.
MAX_WEIGHT = 1e9
