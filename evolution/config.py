"""The settings of one evolution run, checked before any work starts."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

from controllers.engine import NO_RULE
from controllers.fitness import FitnessWeights
from khepsim import Khepera, RobotFileError
from khepsim.options import MAX_SEED, MAX_STEPS
from khepsim.perturb import RobotRanges
from khepsim.robotfile import robot_from_dict, robot_to_dict

from . import limits
from .limits import MAX_WEIGHT


class ConfigError(ValueError):
    """A setting that cannot work; the message names it and what was expected."""


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines a run's result (with the seed, everything).

    The defaults are the paper's experiment (section V, docs/model.md): one training world,
    no validation.

    Attributes:
        worlds: the training worlds: world files, shipped world names, or generated-maze
            suites (a name from `khepsim.suites.SUITES` or a spec such as
            ``"seeds=0-9,cols=3-5,rows=3-4,cell=120-260"``), expanded in order.
        worlds_per_generation: evaluate each individual in this many training worlds,
            drawn anew each generation from the run's seed (the same draw for the whole
            generation); 0 = all of them.
        aggregate: how an individual's per-world fitness values combine: "mean" or "min".
        jitter_mm, jitter_deg: the start pose in each (generation, world) is moved by up
            to this much (uniform), the same for every individual of the generation;
            0 = the world's own start. jitter_mm may not exceed any training world's
            distance from its start to the edge of its walls (`worldset.check_jitter`).
        validate: validation worlds (as ``worlds``) in which each generation's ``validate_top``
            best (1 to population) are driven, never trained on; logged per generation.
        val_w_collisions: the collision weight of the fitness that ranks validation
            results (`generation.validation_key`); None = the training weight
            (``weights.collisions``). Stronger than in training, it prefers, of two
            controllers that reach as many held-out goals, the one that touches walls less
            (docs/generalization.md) without the standing still that so strong a weight
            breeds in training.
        validate_steps: control steps of a validation episode; 0 = ``steps``. Longer
            than training's, validation sees what the held-out test measures: a slow but
            sure controller reaches goals that a 2000-step episode cuts off.
        validate_seeds: noise seeds per validation world (each world driven that many
            times); one episode per world judges by luck (docs/generalization.md).
        validate_every: validate the candidates of this many generations together, in one
            batch (and at the last generation); each distinct genome once. The results
            are those of validating every generation as it comes (validation never feeds
            back into the GA and its episodes do not depend on the generation), only the
            logbook's validation columns fill in later; it is cheaper because an episode's
            cost per step hardly grows with the robots stepped together (3 genomes in 48
            mazes: 7.1 s; 15: 7.9 s, docs/generalization.md). 1 = every generation.
        select_by: "training" (the best training fitness ever evaluated) or "validation"
            (the validated individual with the best validation result) picks the run's
            final controller.
        collision_ends_episode: a robot's training episode ends when it first touches a
            wall (the paper: False, collisions are counted and the robot drives on).
            Validation episodes always run their full length.
        fix_rules: the rule bits (290 characters '0'/'1', genome bits 60-349) held fixed:
            only the 60 membership-function bits evolve. None: the whole genome evolves.
        init_toggle_p: the chance that a toggle bit of the random first generation is 1
            (an input takes part in a rule's condition); 0.5 = uniform random genomes
            (the paper), smaller = rules with fewer conditions.
        population, generations: GA sizes; generation 0 is the random population.
        steps: control steps (100 ms) per evaluation, in each world.
        cxpb: probability that a pair of parents is crossed over (by ``crossover``).
        crossover: "two-point" (the default, DEAP's cxTwoPoint), "one-point" or "uniform"
            (cxUniform: each bit swapped with probability ``cx_indpb``).
        cx_indpb: uniform crossover's per-bit swap probability (other crossovers ignore it).
        mutpb: "mutation 0.05". With ``mutation="per-bit"`` (the default: it reached the
            goal sooner on every seed of the comparison in docs/results/mutation.md) every
            bit of every offspring flips with probability mutpb; with ``"per-individual"``
            it is the probability that an offspring is mutated, and a mutated one flips
            each evolving bit with probability ``mut_bits / (evolving bits)``.
        tournament: tournament size of the selection (1 to population).
        selection: how parents are chosen: "tournament" (of ``tournament``, the default),
            "roulette" (fitness-proportionate on fitness minus the population's worst, since
            eq. (18) is often negative), "best" (truncation), "random", or "nsga2" (DEAP's
            selNSGA2 over parents and offspring, with selTournamentDCD for the parents;
            needs ``objectives`` and a population divisible by 4).
        objectives: terms of eq. (18) evolved as separate objectives by NSGA-II (two or more
            of `limits.OBJECTIVES`: checkpoints and distance maximized, collisions, rules,
            fuzzy_sets, wheel_change and spin minimized); () = the scalar fitness of
            eq. (18) (the paper).
        hall_of_fame: keep the best K distinct controllers (by eq. (18)) of the run; 0 = none.
        elite: how many of the best survive unchanged into the next generation (not used
            by "nsga2", whose survivors are chosen from parents and offspring together).
        islands, migrate_every: an island model (1 = one population, the paper): the
            population is split into ``islands`` equal demes, each bred on its own (its
            own elite, selection and crossover); every ``migrate_every`` generations
            (0 = never) each deme's best replaces the worst of the next deme along a ring
            (DEAP's migRing). Validation takes ``validate_top`` of each deme. A run's
            restarts in one population: what each deme finds stays apart long enough to
            be validated.
        seed: seeds the GA and, with generation and index, each evaluation's noise.
        noise: sensor and motor noise during evaluation.
        no_rule: a wheel command where no rule fires: "zero" (the default, docs/model.md) or
            "hold" (the controller's last command).
        weights: the fitness weights of eq. (18) and of the smoothness terms
            (``wheel_change``, ``spin``; 0 by default), each within ±`MAX_WEIGHT`.
        w_collisions_final: ramp the training collision weight linearly from
            ``weights.collisions`` in generation 0 to this in the last, and this after it
            (the rounds of `evolution.methods` may outnumber the generations; None: no ramp).
            A strong weight from the start breeds controllers that stand still; once the
            population drives, a stronger one makes scraping lose (`training_weights`).
        robot: how the simulated Khepera differs from the model, as a robot file's object
            (docs/model.md, "Robot differences"; a `khepsim.Khepera` given here is stored
            so); None = the model. Kept in the run's config, so a resume needs no file.
        randomize: train under randomization: a `khepsim.perturb.RobotRanges` spec (e.g.
            "realistic" or "ir_noise=1-3,latency=0-2"); each (generation, training world)
            drives a robot drawn from these ranges around ``robot``, from the run's seed,
            the same for every individual of the generation, and each validation episode
            (world, noise seed) one drawn once for the run. None = always ``robot``.
        restarts: independent runs of the GA with these settings, restart k seeded
            ``seed * restarts + k`` (restart 0 of seed 0 is the plain run with seed 0);
            the final controller is the restarts' best on the validation worlds
            (`evolution.restarts`). 1 = one run (the paper).
        restart_min_goal, restart_max_collisions: a target for the restarts' final
            controllers on the validation worlds: those that reach at least this share of
            the goals with at most this many collision steps per episode rank above every
            one that does not (`restarts.restart_key`); None = no target, goal share
            first whatever the collisions. It keeps a wall scraper that reaches one more
            goal from being chosen over a clean driver (docs/generalization.md, seed 7),
            and a controller that stands still from counting as clean.
        race_at, race_keep: race the restarts (0 = no race): every restart runs to
            generation ``race_at``, then only the ``race_keep`` best by their validation
            so far (`generation.validation_key`) run on to ``generations``; the final
            choice is among all of them, each with its final controller. A survivor's run
            is exactly the run it would have been unraced.
    """

    worlds: tuple[str, ...] = ("worlds/training.json",)
    worlds_per_generation: int = 0
    aggregate: str = "mean"
    jitter_mm: float = 0.0
    jitter_deg: float = 0.0
    validate: tuple[str, ...] = ()
    validate_top: int = 1
    val_w_collisions: float | None = None
    validate_steps: int = 0
    validate_seeds: int = 1
    validate_every: int = 1
    select_by: str = "training"
    collision_ends_episode: bool = False
    fix_rules: str | None = None
    init_toggle_p: float = 0.5
    population: int = 200
    generations: int = 100
    steps: int = 5000
    cxpb: float = 0.5
    mutpb: float = 0.05
    mutation: str = "per-bit"
    mut_bits: float = 5.0
    tournament: int = 2
    crossover: str = "two-point"
    cx_indpb: float = 0.5
    selection: str = "tournament"
    objectives: tuple[str, ...] = ()
    hall_of_fame: int = 0
    elite: int = 1
    islands: int = 1
    migrate_every: int = 0
    seed: int = 0
    noise: bool = True
    no_rule: str = "zero"
    weights: FitnessWeights = field(default_factory=FitnessWeights)
    w_collisions_final: float | None = None
    robot: dict | None = None
    randomize: str | None = None
    restarts: int = 1
    restart_min_goal: float = 0.0
    restart_max_collisions: float | None = None
    race_at: int = 0
    race_keep: int = 1

    def __post_init__(self) -> None:
        # A single world given as a string is a one-element list, not its characters.
        for name in ("worlds", "validate", "objectives"):
            value = getattr(self, name)
            if isinstance(value, str):
                object.__setattr__(self, name, (value,))
            elif isinstance(value, list):
                object.__setattr__(self, name, tuple(value))
        if isinstance(self.robot, Khepera):
            object.__setattr__(self, "robot", robot_to_dict(self.robot))

    def check(self) -> None:
        """Raise ConfigError naming the first setting that cannot work."""
        ints = ("worlds_per_generation", "validate_top", "population", "generations", "steps",
                "tournament", "elite", "islands", "migrate_every", "seed", "hall_of_fame",
                "restarts", "race_at", "race_keep", "validate_steps", "validate_seeds",
                "validate_every")
        for name in ints:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{name}: expected a whole number, got {value!r}")
        floats = ("jitter_mm", "jitter_deg", "init_toggle_p", "cxpb", "mutpb", "mut_bits",
                  "cx_indpb")
        for name in floats:
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value)):
                raise ConfigError(f"{name}: expected a finite number, got {value!r}")
        deme = self.population // max(self.islands, 1)
        checks = [  # the sizes first: later bounds are given in terms of them
            (2 <= self.population <= limits.MAX_POPULATION, "population",
             f"in [2, {limits.MAX_POPULATION}]"),
            (0 <= self.generations <= limits.MAX_GENERATIONS, "generations",
             f"in [0, {limits.MAX_GENERATIONS}]"),
            (1 <= self.steps <= MAX_STEPS, "steps", f"in [1, {MAX_STEPS}]"),
            (len(self.worlds) >= 1, "worlds", "at least one world"),
            (all(isinstance(w, str) and w for w in self.worlds), "worlds",
             "file names, shipped world names or suite specs"),
            (all(isinstance(w, str) and w for w in self.validate), "validate",
             "file names, shipped world names or suite specs"),
            (self.worlds_per_generation >= 0, "worlds_per_generation", "0 (all) or more"),
            (self.aggregate in limits.AGGREGATES, "aggregate", " or ".join(limits.AGGREGATES)),
            (0 <= self.jitter_mm <= 1000, "jitter_mm", "in [0, 1000] mm"),
            (0 <= self.jitter_deg <= 180, "jitter_deg", "in [0, 180] deg"),
            (1 <= self.validate_top <= self.population,
             "validate_top", f"in [1, population = {self.population}]"),
            (0 <= self.validate_steps <= MAX_STEPS, "validate_steps",
             f"0 (= steps) or up to {MAX_STEPS}"),
            (1 <= self.validate_seeds <= limits.MAX_VALIDATE_SEEDS, "validate_seeds",
             f"in [1, {limits.MAX_VALIDATE_SEEDS}]"),
            (1 <= self.validate_every <= limits.MAX_GENERATIONS + 1, "validate_every",
             f"in [1, {limits.MAX_GENERATIONS + 1}] generations"),
            *[(getattr(self, n) is None or (
                not isinstance(getattr(self, n), bool)
                and isinstance(getattr(self, n), (int, float))
                and math.isfinite(getattr(self, n))
                and abs(getattr(self, n)) <= MAX_WEIGHT), n,
             f"a number in [-{MAX_WEIGHT:g}, {MAX_WEIGHT:g}] or none")
              for n in ("val_w_collisions", "w_collisions_final")],
            (0 <= self.init_toggle_p <= 1, "init_toggle_p", "a probability in [0, 1]"),
            (self.select_by in limits.SELECT_BY, "select_by", " or ".join(limits.SELECT_BY)),
            (self.select_by == "training" or bool(self.validate), "select_by",
             "'training' unless validation worlds are given"),
            (self.fix_rules is None or (isinstance(self.fix_rules, str)
                                        and len(self.fix_rules) == 290
                                        and set(self.fix_rules) <= {"0", "1"}),
             "fix_rules", "290 characters '0'/'1' (genome bits 60-349)"),
            (0.0 <= self.cxpb <= 1.0, "cxpb", "a probability in [0, 1]"),
            (0.0 <= self.mutpb <= 1.0, "mutpb", "a probability in [0, 1]"),
            (self.mutation in limits.MUTATION_READINGS, "mutation",
             " or ".join(limits.MUTATION_READINGS)),
            (0.0 < self.mut_bits <= 350, "mut_bits", "in (0, 350]"),
            (1 <= self.tournament <= self.population, "tournament",
             f"in [1, population = {self.population}]"),
            (self.crossover in limits.CROSSOVERS, "crossover", " or ".join(limits.CROSSOVERS)),
            (0.0 <= self.cx_indpb <= 1.0, "cx_indpb", "a probability in [0, 1]"),
            (self.selection in limits.SELECTIONS, "selection", " or ".join(limits.SELECTIONS)),
            (isinstance(self.objectives, tuple)
             and all(isinstance(o, str) and o in limits.OBJECTIVES for o in self.objectives)
             and len(set(self.objectives)) == len(self.objectives) != 1, "objectives",
             f"none, or two or more different terms of {', '.join(limits.OBJECTIVES)}"),
            (not self.objectives or self.selection == "nsga2", "selection",
             "'nsga2' when objectives are given"),
            (self.selection != "nsga2" or bool(self.objectives), "objectives",
             "two or more terms of eq. (18) with selection 'nsga2'"),
            (self.selection != "nsga2" or self.population % 4 == 0, "population",
             "a multiple of 4 with nsga2 (DEAP's selTournamentDCD draws parents in fours)"),
            (0 <= self.hall_of_fame <= limits.MAX_HALL_OF_FAME, "hall_of_fame",
             f"in [0, {limits.MAX_HALL_OF_FAME}]"),
            (0 <= self.elite < self.population, "elite", "in [0, population)"),
            (1 <= self.islands <= self.population // 2 and self.population % self.islands == 0,
             "islands", f"a divisor of population = {self.population}, demes of 2 or more"),
            (self.islands == 1 or not self.objectives, "islands", "1 with objectives (NSGA-II)"),
            (self.islands <= 1 or (self.elite < deme and self.tournament <= deme),
             "islands", "demes larger than the elite and no smaller than the tournament"),
            (self.validate_top * max(self.islands, 1) <= self.population, "validate_top",
             "at most a deme's size (it is taken from every deme)"),
            (0 <= self.migrate_every <= limits.MAX_GENERATIONS, "migrate_every",
             f"0 (never) or up to {limits.MAX_GENERATIONS} generations"),
            (0 <= self.seed <= MAX_SEED, "seed", f"in [0, {MAX_SEED}]"),
            (isinstance(self.noise, bool), "noise", "true or false"),
            (isinstance(self.collision_ends_episode, bool), "collision_ends_episode",
             "true or false"),
            (self.no_rule in NO_RULE, "no_rule", " or ".join(NO_RULE)),
            (isinstance(self.weights, FitnessWeights), "weights", "FitnessWeights"),
            (not isinstance(self.weights, FitnessWeights) or all(
                abs(getattr(self.weights, n)) <= MAX_WEIGHT
                for n in ("collisions", "distance", "rules", "fuzzy_sets", "checkpoints",
                          "wheel_change", "spin")),
             "weights", f"fitness weights in [-{MAX_WEIGHT:g}, {MAX_WEIGHT:g}]"),
            (1 <= self.restarts <= limits.MAX_RESTARTS, "restarts",
             f"in [1, {limits.MAX_RESTARTS}]"),
            (self.restarts == 1 or bool(self.validate), "restarts",
             "1 unless validation worlds are given (they choose among the restarts)"),
            (self.restart_max_collisions is None or (
                not isinstance(self.restart_max_collisions, bool)
                and isinstance(self.restart_max_collisions, (int, float))
                and 0 <= self.restart_max_collisions <= MAX_STEPS), "restart_max_collisions",
             f"a number of collision steps in [0, {MAX_STEPS}] or none"),
            (not isinstance(self.restart_min_goal, bool)
             and isinstance(self.restart_min_goal, (int, float))
             and 0 <= self.restart_min_goal <= 1, "restart_min_goal", "a share in [0, 1]"),
            (self.race_at == 0 or (0 < self.race_at < self.generations and self.restarts > 1),
             "race_at", f"0 (no race) or, with restarts, a generation in [1, generations - 1 = "
             f"{self.generations - 1}]"),
            (self.race_at == 0 or 1 <= self.race_keep < self.restarts, "race_keep",
             f"in [1, restarts - 1 = {self.restarts - 1}] (the restarts that race on)"),
            (self.restarts == 1 or self.seed * self.restarts + self.restarts - 1 <= MAX_SEED,
             "seed", f"at most {MAX_SEED} for every restart's seed (seed * restarts + k)"),
        ]
        for ok, name, expected in checks:
            if not ok:
                raise ConfigError(f"{name}: expected {expected}, got {getattr(self, name)!r}")
        self.robot_model  # noqa: B018 (raises ConfigError for a bad robot)
        if self.randomize is not None:
            if not isinstance(self.randomize, str):
                raise ConfigError(f"randomize: expected a spec of robot ranges, got "
                                  f"{self.randomize!r}")
            try:
                RobotRanges.parse(self.randomize)
            except ValueError as exc:
                raise ConfigError(str(exc)) from None

    @property
    def robot_model(self) -> Khepera:
        """The robot of ``robot`` (the model's Khepera for None); ConfigError if bad."""
        if self.robot is None:
            return Khepera()
        try:
            return robot_from_dict(self.robot, "config.robot")
        except (RobotFileError, ValueError) as exc:
            raise ConfigError(str(exc).removeprefix("config.")) from None

    @property
    def robot_ranges(self) -> RobotRanges | None:
        """The ranges robots are drawn from (``randomize``), or None."""
        return RobotRanges.parse(self.randomize) if self.randomize else None

    @property
    def validation_steps(self) -> int:
        """Control steps of a validation episode (`validate_steps`, 0 = ``steps``)."""
        return self.validate_steps or self.steps

    def training_weights(self, generation: int) -> FitnessWeights:
        """The fitness weights of generation ``generation``'s training episodes."""
        if self.w_collisions_final is None:
            return self.weights
        t = min(1.0, generation / max(1, self.generations - 1))  # a method's rounds go on
        w = self.weights.collisions
        return replace(self.weights, collisions=w + (self.w_collisions_final - w) * t)

    @property
    def validation_weights(self) -> FitnessWeights:
        """The fitness weights of validation episodes (`val_w_collisions`)."""
        if self.val_w_collisions is None:
            return self.weights
        return replace(self.weights, collisions=float(self.val_w_collisions))

    def to_dict(self) -> dict:
        data = asdict(self)
        data["worlds"], data["validate"] = list(self.worlds), list(self.validate)
        data["objectives"] = list(self.objectives)
        return data

    @classmethod
    def from_dict(cls, data: dict) -> RunConfig:
        """The inverse of `to_dict`; also reads checkpoints of version 1 (``"world"``)."""
        if not isinstance(data, dict):
            raise ConfigError(f"config: expected an object, got {type(data).__name__}")
        data = dict(data)
        if "world" in data and "worlds" not in data:
            data["worlds"] = [data.pop("world")]
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ConfigError(f"config: unknown settings {sorted(unknown)}")
        if "weights" in data:
            if not isinstance(data["weights"], dict):
                raise ConfigError("config.weights: expected an object of fitness weights")
            try:
                data["weights"] = FitnessWeights(**data["weights"])
            except TypeError as exc:
                raise ConfigError(f"config.weights: {exc}") from None
        for name, what in (("worlds", "worlds"), ("validate", "worlds"),
                           ("objectives", "objective names")):
            if name in data and not isinstance(data[name], (list, tuple)):
                raise ConfigError(f"config.{name}: expected a list of {what}")
        config = cls(**data)
        config.check()
        return config
