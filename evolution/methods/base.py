"""What every method of the comparison shares: its settings, its budget, its choice of a
final controller by validation, its learning curve and its files.

A method is a function ``train(run: MethodRun) -> None`` (`METHODS`) that spends
``run.meter``'s budget in rounds of ``run.schedule.score`` and offers its candidates to
``run.offer``; `MethodRun` validates them as the fuzzy GA validates its own (the top of
every round, in batches of ``validate_every`` rounds, the best by
`generation.validation_key` kept), saves the learning curve's snapshots and writes:

    OUT/controller.json    the final controller (loadable by khepsim.run, evolution.compare)
    OUT/summary.json       method, seed, budget, robot-steps and seconds spent, validation
    OUT/curve/NN.json      the controller chosen so far, at each tenth of the budget
    OUT/curve.json         robot-steps, seconds and file of each snapshot
    OUT/state.pkl          the method's state after its last round (a killed run resumes)
"""

from __future__ import annotations

import json
import pickle
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TextIO

from khepsim.atomic import atomic_path, write_text_atomic

from ..config import ConfigError, RunConfig
from ..generation import validation_key
from ..presets import preset
from ..records import ValidationResult
from .schedule import BudgetMeter, PopulationController, Schedule

#: Each method's module (in this package): ``train(run)`` spends the budget,
#: ``stack(controllers)`` makes a population controller of its candidates.
METHODS = {"cmaes": ".cmaes", "ga-mlp": ".ga_mlp", "neat": ".neat_method", "ppo": ".ppo"}
#: The largest budget accepted: 1e12 robot-steps is weeks of simulation on any machine.
MAX_BUDGET = 10**12


class MethodError(ValueError):
    """A method setting that cannot work; one line naming it and what was expected."""


@dataclass(frozen=True)
class MethodSettings:
    """One training run of one method.

    method: a name of `METHODS` ("cmaes", "neat", "ppo").
    budget: robot-steps to spend, training and validation together (a robot advanced one
        100 ms step is one robot-step; the robust preset spends about 5.6e8).
    seed: seeds the method and the training schedule (the GA's worlds, starts and noise
        of the same seed).
    preset: the `evolution.presets` preset whose training and validation worlds, steps,
        start jitter, fitness weights and validation the method uses.
    population: candidates per round (CMA-ES lambda, NEAT population, PPO parallel
        robots); 0 = the method's default.
    hidden: hidden units of the fixed-topology network (CMA-ES).
    curve_points: snapshots of the learning curve, at equal shares of the budget.
    wall_s: stop starting rounds after this many seconds (0: no limit), for a method that
        cannot spend the budget in comparable time (PPO, bounded by its network updates);
        the comparison then gives it the same wall time instead.
    config: a `RunConfig` to train and validate as, instead of the preset's (your own
        worlds, steps or validation; its seed is replaced by ``seed``). It needs
        validation worlds: they choose the final controller.
    """

    method: str
    budget: int
    seed: int = 0
    preset: str = "robust"
    population: int = 0
    hidden: int = 8
    curve_points: int = 10
    wall_s: float = 0.0
    config: RunConfig | None = None

    def check(self) -> None:
        checks = [
            (self.method in METHODS, "method", f"one of {', '.join(sorted(METHODS))}"),
            (isinstance(self.budget, int) and 0 < self.budget <= MAX_BUDGET, "budget",
             f"a number of robot-steps in [1, {MAX_BUDGET:.0e}]"),
            (isinstance(self.population, int) and 0 <= self.population <= 100_000,
             "population", "0 (the method's default) or a count up to 100000"),
            (isinstance(self.hidden, int) and 1 <= self.hidden <= 1024, "hidden",
             "a count of hidden units in [1, 1024]"),
            (isinstance(self.curve_points, int) and 1 <= self.curve_points <= 100,
             "curve_points", "in [1, 100]"),
            (isinstance(self.wall_s, (int, float)) and 0 <= self.wall_s <= 1e7, "wall_s",
             "0 (no limit) or seconds up to 1e7"),
        ]
        for ok, name, expected in checks:
            if not ok:
                raise MethodError(f"{name}: expected {expected}, got {getattr(self, name)!r}")
        try:
            config = self.run_config()
            config.check()
        except ConfigError as exc:
            raise MethodError(str(exc)) from None
        if config.randomize:
            raise MethodError(f"preset: expected one without randomize (the methods drive "
                              f"the preset's robot only), got {self.preset!r}")
        if not config.validate:
            raise MethodError(f"preset: expected one with validation worlds (they choose the "
                              f"final controller), got {self.preset!r} without")

    def run_config(self) -> RunConfig:
        """The `RunConfig` whose training and validation the method uses (one restart)."""
        if self.config is not None:
            return replace(self.config, seed=self.seed)
        return preset(self.preset, seed=self.seed, restarts=1, race_at=0,
                      restart_max_collisions=None)

    def to_json(self) -> dict:
        data = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "config"}
        return {**data, "config": None if self.config is None else self.config.to_dict()}


@dataclass(frozen=True)
class Trained:
    """A method's final controller, what it cost and how it validated."""

    controller: object
    robot_steps: int
    wall_s: float
    validation: ValidationResult
    path: Path


@dataclass
class Candidate:
    """A controller offered for validation, with the round it was found in."""

    controller: object
    round: int


@dataclass
class RunState:
    """What a `MethodRun` keeps between rounds (pickled with the method's own state)."""

    round: int = 0
    spent: int = 0
    elapsed_s: float = 0.0
    best: Candidate | None = None
    best_validation: ValidationResult | None = None
    pending: list[Candidate] = field(default_factory=list)
    curve: list[dict] = field(default_factory=list)
    method_state: object = None
    settings: MethodSettings | None = None
    offered: set[str] = field(default_factory=set)


class MethodRun:
    """One method's training: its schedule, budget, validation, curve and files."""

    def __init__(self, settings: MethodSettings, out: Path, log: TextIO | None = sys.stderr,
                 resume: bool = False) -> None:
        settings.check()
        self.settings, self.out, self.log = settings, Path(out), log
        self.config = settings.run_config()
        self.meter = BudgetMeter(settings.budget)
        self.schedule = Schedule(self.config, self.meter)
        least = self.schedule.round_cost(1) + self.schedule.validation_cost(1)
        if settings.budget < least:
            raise MethodError(f"budget: expected at least {least:.3g} robot-steps (one round "
                              f"of one candidate and its validation), got {settings.budget:.3g}")
        self.out.mkdir(parents=True, exist_ok=True)
        self.state = self._resumed() if resume else RunState(settings=settings)
        self.meter.spent = self.state.spent
        self._t0 = time.perf_counter() - self.state.elapsed_s

    # -- what a method calls --------------------------------------------------------------

    def offer(self, candidates: list[object], stack: Callable[[list], PopulationController]
              ) -> None:
        """Queue a round's best candidates (best first) for validation; ``stack`` makes one
        population controller of a list of them. Validates every ``validate_every``
        rounds; what is pending when the run stops, `finish` validates (`can_go_on`
        starts no round whose pending candidates the budget could not then validate)."""
        top = [c for c in candidates[:self.config.validate_top] if self._new(c)]
        self.state.pending += [Candidate(c, self.state.round) for c in top]
        if len({c.round for c in self.state.pending}) >= self.config.validate_every:
            self.validate_pending(stack)

    def _new(self, controller: object) -> bool:
        """Whether ``controller`` was never offered before: validation depends on the
        controller alone, so each distinct one is validated once (an elite that comes
        back unchanged is not paid for again), as the GA validates each genome once."""
        key = json.dumps(controller.to_json(), sort_keys=True)
        if key in self.state.offered:
            return False
        self.state.offered.add(key)
        return True

    #: Robot-steps of the method's next round (set by the method; 0 until it is), which
    #: `can_go_on` asks the budget for.
    next_round_cost: int = 0

    def validate_pending(self, stack: Callable[[list], PopulationController]) -> None:
        pending, self.state.pending = self.state.pending, []
        if not pending or not self.meter.can_afford(self.schedule.validation_cost(len(pending))):
            return
        results = self.schedule.validate(stack([c.controller for c in pending]), len(pending))
        for cand, res in zip(pending, results, strict=True):
            if self.state.best is None or validation_key(res) > validation_key(
                    self.state.best_validation):
                self.state.best, self.state.best_validation = cand, res
        v = self.state.best_validation
        self.say(f"validated {len(pending)}: best so far {v.goal_share:.0%} of the goals, "
                  f"{v.collisions:.1f} collision steps (round {self.state.best.round})")

    def round_done(self, method_state: object) -> None:
        """End of a round: snapshots of the curve that are due, the checkpoint, progress.

        ``method_state`` is pickled as it is; pickling must not change it (neat-python's
        config advances its counters when pickled: `neat_method` keeps bytes)."""
        self.state.round += 1
        self.state.spent = self.meter.spent
        self.state.elapsed_s = time.perf_counter() - self._t0
        self._snapshots()
        self.state.method_state = method_state
        with atomic_path(self.out / "state.pkl") as tmp:
            tmp.write_bytes(pickle.dumps(self.state))
        share = self.meter.spent / self.meter.budget
        eta = self.state.elapsed_s / share * (1 - share) if share else 0.0
        self.say(f"round {self.state.round - 1} done: {self.meter.spent:.3g} of "
                  f"{self.meter.budget:.3g} robot-steps, {self.state.elapsed_s:.0f} s, "
                  f"ETA {eta:.0f} s -> {self.out}")

    def can_go_on(self) -> bool:
        """Whether the budget pays for the method's next round (``next_round_cost``) and
        for validating what would then be pending (the next round's top too: else that
        round's candidates would be trained for and dropped unvalidated), and the time
        limit (``wall_s``), if any, is not reached."""
        limit = self.settings.wall_s
        pending = len(self.state.pending) + self.config.validate_top
        return self.meter.can_afford(
            self.next_round_cost + self.schedule.validation_cost(pending)) and not (
            limit and time.perf_counter() - self._t0 >= limit)

    @property
    def method_state(self) -> object:
        """The method's state saved by the last `round_done` (None at the start)."""
        return self.state.method_state

    # -- the end ----------------------------------------------------------------------------

    def finish(self, stack: Callable[[list], PopulationController]) -> Trained:
        """Validate what is pending, write the final controller and the summary."""
        self.validate_pending(stack)
        if self.state.best is None:
            least = self.next_round_cost + self.schedule.validation_cost(1)
            raise MethodError(f"budget: {self.meter.budget:.3g} robot-steps paid for no "
                              f"validated controller; expected at least {least:.3g}")
        self.state.elapsed_s = time.perf_counter() - self._t0
        self._snapshots(final=True)
        save_json(self.out / "controller.json", self.state.best.controller.to_json())
        v = self.state.best_validation
        summary = {"settings": self.settings.to_json(), "robot_steps": self.meter.spent,
                   "wall_s": round(self.state.elapsed_s, 1), "rounds": self.state.round,
                   "found_in_round": self.state.best.round,
                   "validation": {"goal_share": v.goal_share, "collisions": v.collisions,
                                  "fitness": v.fitness},
                   "size": self.state.best.controller.size}
        save_json(self.out / "summary.json", summary)
        self.say(f"done: {v.goal_share:.0%} of the validation goals, {v.collisions:.1f} "
                  f"collision steps, {self.meter.spent:.3g} robot-steps, "
                  f"{self.state.elapsed_s:.0f} s -> {self.out / 'controller.json'}")
        return Trained(self.state.best.controller, self.meter.spent, self.state.elapsed_s,
                       v, self.out / "controller.json")

    # -- inside ---------------------------------------------------------------------------

    def _snapshots(self, final: bool = False) -> None:
        n = self.settings.curve_points
        while self.state.best is not None and (
                len(self.state.curve) < n and self.meter.spent >= (len(self.state.curve) + 1)
                * self.meter.budget / n or final and not self._last_is_current()):
            k = len(self.state.curve)
            name = f"curve/{k:02d}.json"
            (self.out / "curve").mkdir(exist_ok=True)
            save_json(self.out / name, self.state.best.controller.to_json())
            self.state.curve.append({"robot_steps": self.meter.spent,
                                     "wall_s": round(time.perf_counter() - self._t0, 1),
                                     "file": name})
            save_json(self.out / "curve.json", self.state.curve)

    def _last_is_current(self) -> bool:
        return bool(self.state.curve) and self.state.curve[-1]["robot_steps"] == self.meter.spent

    def _resumed(self) -> RunState:
        path = self.out / "state.pkl"
        if not path.exists():
            return RunState(settings=self.settings)
        state = pickle.loads(path.read_bytes())
        if not isinstance(state, RunState):
            raise MethodError(f"{path}: expected a method run's state")
        if state.settings != self.settings:
            raise MethodError(f"{path}: expected a run of {self.settings.to_json()}, got "
                              f"one of {state.settings.to_json()} (use another --out)")
        return state

    def say(self, text: str) -> None:
        """One progress line on the run's log (none if it has none)."""
        if self.log is not None:
            print(f"{self.settings.method} seed {self.settings.seed}: {text}", file=self.log,
                  flush=True)


def save_json(path: Path, data: object) -> None:
    write_text_atomic(path, json.dumps(data, indent=1) + "\n")

