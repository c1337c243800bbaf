"""What a run tells the person waiting for it: where it writes, where it picks up, how
long it will take, and where it stopped when it was interrupted.

`RunStart` is handed to ``evolve(..., on_start=fn)`` once the run's folder is claimed
(`evolution.runfolder`) and before any worker starts; `RunInterrupted` is the
KeyboardInterrupt a run ends in when Ctrl-C (or SIGTERM, on the command line) stops it;
`Eta` estimates the time left.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from khepsim.options import plural


@dataclass(frozen=True)
class RunStart:
    """Where a run starts: its folder, and for a resumed run where it picks up.

    generation: the first generation this process evaluates (0 for a new run); it is
    ``generations + 1`` when every generation is done and only the files are rewritten.
    generations: the run's last generation. restart, restarts: the restart it picks up in
    (0-based) and how many there are (restart None: not a restarted run, or every restart
    is done and only the choice among them is left).
    """

    out: Path
    resumed: bool
    generation: int
    generations: int
    restart: int | None = None
    restarts: int = 1

    def describe(self) -> str:
        """One line: "writing to OUT" or "resuming OUT at generation 7 of 100"."""
        if not self.resumed:
            return f"writing to {self.out}"
        where = f"resuming {self.out} "
        if self.restarts > 1 and self.restart is None:
            return where + f"after its {plural(self.restarts, 'restart')}, to choose among them"
        at = f"restart {self.restart + 1} of {self.restarts}, " if self.restarts > 1 else ""
        if self.generation > self.generations:
            return where + (f"at {at}after" if at else "after") + (
                f" generation {self.generations} of {self.generations} (complete); "
                f"rewriting its files")
        return where + f"at {at}generation {self.generation} of {self.generations}"


#: ``on_start(RunStart)``: called once the run's folder is claimed, before any worker starts.
OnStart = Callable[[RunStart], None]


@dataclass(frozen=True)
class Interruption:
    """Where a run was when it was interrupted; the checkpoint holds the generation
    before ``generation`` (None: after the last one, while the final files were written)."""

    out: Path
    generation: int | None
    restart: int | None = None
    restarts: int = 1

    def describe(self) -> str:
        at = (f"restart {self.restart + 1} of {self.restarts}, "
              if self.restart is not None and self.restarts > 1 else "")
        if self.generation is None:
            return f"interrupted in {at}writing the run's files" if at else \
                "interrupted while writing the run's files"
        return f"interrupted in {at}generation {self.generation}"


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C (a KeyboardInterrupt, so that code that catches those
    still does); ``where`` says where, and its checkpoint is intact."""

    def __init__(self, where: Interruption) -> None:
        super().__init__(where.describe())
        self.where = where


class Eta:
    """The time left, from the generations this process has run.

    The first generation is left out of the rate once a second one is done: it pays for
    starting the workers and, with a cold numba cache, compiling the step kernel in each
    of them, which no later generation does.
    """

    def __init__(self) -> None:
        self._t0 = time.perf_counter()
        self._first: float | None = None
        self._done = 0

    def generation_done(self) -> None:
        self._done += 1
        if self._done == 1:
            self._first = time.perf_counter()

    def seconds_left(self, generations_left: int) -> float:
        now = time.perf_counter()
        if self._done >= 2:
            per = (now - self._first) / (self._done - 1)
        else:
            per = (now - self._t0) / max(self._done, 1)
        return per * generations_left


@dataclass(frozen=True)
class WholeRun:
    """Where one restart stands in a restarted run, for the progress line of the whole:
    restart (0-based) of restarts, the `Eta` that all of them share (so that its rate is
    the whole run's) and how many generations the run has left once this restart's
    current leg is done (``later``)."""

    restart: int
    restarts: int
    eta: Eta
    later: int

    def describe(self, generation: int, generations: int) -> str:
        """"run: restart 2 of 6, ETA 812 s" after ``generation`` of a leg that ends at
        ``generations``."""
        left = self.later + generations - generation
        return (f"run: restart {self.restart + 1} of {self.restarts}, "
                f"ETA {self.eta.seconds_left(left):5.0f} s")
