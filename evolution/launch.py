"""The public `evolve`: one run or R restarts, new or resumed, chosen here.

`runner.run_single` is one run; `restarts.run_restarts` is R of them and the choice among
them (it runs each with `runner.run_single`). This module is the floor above both, so that
neither knows the other's caller: runner <- restarts <- launch, and runner <- launch.
`evolve(config, out)` is what ``python -m evolution.run`` calls.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TextIO

from .checkpoint import RESTARTS_FILE
from .config import ConfigError, RunConfig
from .operators import ToolboxHook
from .parallel import Backend
from .progress import OnStart
from .restarts import run_restarts
from .result import RunResult
from .runfolder import out_path
from .runner import run_single


def evolve(config: RunConfig | None, out: str | Path | None = None, *,
           workers: int | None = None, dask: str | None = None, resume: bool = False,
           log: TextIO | None = sys.stdout, backend: Backend | None = None,
           toolbox_hook: ToolboxHook | None = None,
           on_start: OnStart | None = None) -> RunResult:
    """Evolve controllers with ``config``, writing logbook, checkpoint and best to ``out``.

    Args:
        config: the run's settings. With ``resume``, None continues the run as it was
            started; a config must then equal the saved one but for ``generations``,
            which extends the run.
        out: the run's folder: new or empty for a new run (None: a new folder
            ``runs/run-YYYYMMDD-HHMMSS``, `runfolder.claim`), the run's own with
            ``resume``. It is locked while the run lasts: a second run on it is refused.
        workers: local processes (None: one per core; 1: in this process); more than
            the run can use are capped, and a cap of an explicit number said on stderr.
        dask: address of a Dask scheduler to evaluate on instead.
        resume: continue the run whose checkpoint is in ``out``.
        log: where the per-generation lines go (None: silent).
        backend: an evaluation backend to use instead of workers/dask (left open).
        toolbox_hook: ``hook(toolbox)``, called once after the operators of ``config`` are
            registered, to register your own (e.g. ``toolbox.register("mate",
            tools.cxUniform, indpb=0.1)``). What the toolbox then holds is recorded in the
            checkpoint and best.json; a run started with a hook resumes only with a hook
            that registers the same (`operators.check_resumed_toolbox`).
        on_start: ``fn(RunStart)``, called once the folder is claimed and the settings
            checked, before any worker starts (the command line prints where the run
            writes, or where it picks up).

    Raises:
        ConfigError: bad settings, folder or checkpoint (before any generation runs).
        progress.RunInterrupted: Ctrl-C (a KeyboardInterrupt); the checkpoint is intact.
    """
    out = out_path(out)
    if resume and out is None:
        raise ConfigError("resume: expected the folder of the run to resume")
    restarted = (isinstance(config, RunConfig) and config.restarts != 1) or (
        resume and (out / RESTARTS_FILE).exists())
    run = run_restarts if restarted else run_single
    return run(config, out, workers=workers, dask=dask, resume=resume, log=log,
               backend=backend, toolbox_hook=toolbox_hook, on_start=on_start)
