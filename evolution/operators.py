"""The GA's operators as settings, a toolbox hook for your own, and what a run records.

`register_operators` puts the operators a `RunConfig` names on a DEAP toolbox: ``mate``
(crossover), ``mutate`` (bit flips), ``select`` (parent selection; with NSGA-II the
survivor selection, with ``parents`` the tournament that picks whom to breed). The
defaults are the paper's: two-point crossover, per-bit flips, tournaments of 2.

A toolbox hook, ``hook(toolbox)``, runs after the defaults are registered and may
register anything in their place. Python code cannot be restored from a file, so a run
records what its toolbox holds (`describe_toolbox`: every alias with its DEAP function's
name, module, arguments and keywords) and which aliases the hook changed; a resumed run
must rebuild exactly that toolbox (`check_resumed_toolbox`): a run started with a hook
is resumed from Python with the same hook, and refused without it.
"""

from __future__ import annotations

import math
import random
from bisect import bisect_right
from collections.abc import Callable
from functools import partial
from itertools import accumulate

from deap import base, tools

from .config import ConfigError, RunConfig

#: A toolbox hook: called once with the run's toolbox after the defaults are registered.
ToolboxHook = Callable[[base.Toolbox], object]

_CROSSOVER = {"two-point": tools.cxTwoPoint, "one-point": tools.cxOnePoint,
              "uniform": tools.cxUniform}


def sel_roulette(individuals: list, k: int, fit_attr: str = "fitness") -> list:
    """Fitness-proportionate selection of ``k`` individuals, each drawn with probability
    proportional to its fitness minus the lowest fitness among ``individuals``.

    DEAP's selRoulette needs positive fitness; eq. (18) is negative for most random
    controllers, so the values are shifted first (the worst is never drawn; if all are
    equal, every individual is equally likely). Draws from ``random`` (the GA's stream
    under `evolution.ga.ga_random`).
    """
    values = [getattr(ind, fit_attr).values[0] for ind in individuals]
    low = min(values)
    cumulative = list(accumulate(v - low for v in values))
    total = cumulative[-1]
    if not total > 0:
        return [random.choice(individuals) for _ in range(k)]
    # bisect_right skips the zero-width slots of the worst individuals
    return [individuals[min(bisect_right(cumulative, random.random() * total),
                            len(individuals) - 1)] for _ in range(k)]


def register_operators(tb: base.Toolbox, config: RunConfig, n_bits: int) -> None:
    """Register ``mate``, ``mutate`` and ``select`` (and ``parents`` for NSGA-II) on ``tb``
    as ``config`` names them; ``n_bits`` is the length of an individual."""
    if config.crossover == "uniform":
        tb.register("mate", tools.cxUniform, indpb=config.cx_indpb)
    else:
        tb.register("mate", _CROSSOVER[config.crossover])
    if config.mutation == "per-bit":
        tb.register("mutate", tools.mutFlipBit, indpb=config.mutpb)
    else:
        tb.register("mutate", tools.mutFlipBit, indpb=min(1.0, config.mut_bits / n_bits))
    if config.selection == "tournament":
        tb.register("select", tools.selTournament, tournsize=config.tournament)
    elif config.selection == "roulette":
        tb.register("select", sel_roulette)
    elif config.selection == "best":
        tb.register("select", tools.selBest)
    elif config.selection == "random":
        tb.register("select", tools.selRandom)
    else:  # nsga2: survivors from parents + offspring; parents by dominance and crowding
        tb.register("select", tools.selNSGA2)
        tb.register("parents", tools.selTournamentDCD)


def required_aliases(config: RunConfig) -> tuple[str, ...]:
    """The toolbox aliases the generation loop calls."""
    return ("population", "mate", "mutate", "select") + (
        ("parents",) if config.objectives else ())


# ------------------------------------------------------------------ what a toolbox holds
def _plain(value: object) -> object:
    """``value`` as JSON can hold it, the same in every process: callables by name, other
    objects by type (a repr may hold a memory address)."""
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if callable(value):
        return getattr(value, "__name__", type(value).__name__)
    return f"<{type(value).__name__}>"


def describe(fn: object) -> dict:
    """One registered alias: {"function", "module", "args", "keywords"}. For a toolbox
    partial, the function it wraps (``toolbox.mate.func``) and its bound arguments."""
    args, keywords = (), {}
    while isinstance(fn, partial):  # register() wraps; a user may wrap again
        args, keywords = fn.args + args, {**fn.keywords, **keywords}
        fn = fn.func
    return {"function": getattr(fn, "__name__", type(fn).__name__),
            "module": str(getattr(fn, "__module__", None) or ""),
            "args": _plain(list(args)), "keywords": _plain(keywords)}


def describe_toolbox(tb: base.Toolbox) -> dict[str, dict]:
    """Every alias of ``tb`` (DEAP's own ``clone`` and ``map`` included), by name."""
    return {alias: describe(fn) for alias, fn in sorted(vars(tb).items()) if callable(fn)}


def shown(entry: dict) -> str:
    """An alias's entry as a call, e.g. ``cxUniform(indpb=0.5)``."""
    parts = [repr(a) for a in entry["args"]] + [f"{k}={v!r}" for k, v in entry["keywords"].items()]
    return f"{entry['function']}({', '.join(parts)})"


def apply_hook(tb: base.Toolbox, config: RunConfig, hook: ToolboxHook | None) -> dict:
    """Run ``hook`` on ``tb`` (if any) and return what the run records of its operators:
    {"toolbox": describe_toolbox, "hook": None or {"name", "registered", "unregistered"}}.

    Raises ConfigError if the hook removed an alias the GA calls.
    """
    before = describe_toolbox(tb)
    record: dict = {"toolbox": before, "hook": None}
    if hook is None:
        return record
    if not callable(hook):
        raise ConfigError(f"toolbox_hook: expected a function hook(toolbox), got "
                          f"{type(hook).__name__}")
    hook(tb)
    after = describe_toolbox(tb)
    for alias in required_aliases(config):
        if alias not in after:
            raise ConfigError(f"toolbox_hook: it removed {alias!r}, which the GA calls")
    name = f"{getattr(hook, '__module__', '?')}.{getattr(hook, '__qualname__', '?')}"
    record["toolbox"] = after
    record["hook"] = {"name": name,
                      "registered": sorted(a for a in after if after[a] != before.get(a)),
                      "unregistered": sorted(set(before) - set(after))}
    return record


def check_resumed_toolbox(saved: dict | None, now: dict, where: str) -> None:
    """Refuse to resume with a toolbox other than the run's (``saved`` is the checkpoint's
    record; None for checkpoints of format 1 and 2, which had no hook and no choice of
    operators but the config's).

    Raises ConfigError naming the first alias that differs and what to do.
    """
    hook = (saved or {}).get("hook")
    if saved is None:
        if now["hook"] is not None:
            raise ConfigError(f"resume: {where} was started without a toolbox hook; "
                              f"resume it without toolbox_hook")
        return
    if hook is not None and now["hook"] is None:
        changed = ", ".join(f"{a}={shown(saved['toolbox'][a])}" for a in hook["registered"]
                            if a in saved["toolbox"]) or "no alias changed"
        raise ConfigError(f"resume: {where} was started with the toolbox hook {hook['name']} "
                          f"({changed}); Python code cannot be restored from a file: resume "
                          f"it from Python with evolve(None, out, resume=True, "
                          f"toolbox_hook=<the same hook>)")
    old, new = saved["toolbox"], now["toolbox"]
    for alias in sorted(set(old) | set(new)):
        if old.get(alias) != new.get(alias):
            was = shown(old[alias]) if alias in old else "not registered"
            got = shown(new[alias]) if alias in new else "not registered"
            raise ConfigError(f"resume: {where} keeps the operators it was started with; "
                              f"{alias} was {was}, got {got} (pass the run's own "
                              f"toolbox_hook, or start a new run with another --out)")
