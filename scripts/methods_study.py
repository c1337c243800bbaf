"""The comparison the paper asks for (section VII): the fuzzy GA against CMA-ES on a fixed
MLP, NEAT and PPO at equal budget, on the 24 held-out worlds none of them trained in.

    python scripts/methods_study.py --budget 3e7 --seeds 0-2 --out runs/methods

Per seed, one after another: the fuzzy GA (``--preset robust`` as one restart of 50 x G
in 6 mazes a generation, G the most generations the budget pays for), then
``python -m evolution.methods --method M`` for each other method with the same budget
(PPO, bounded by its network updates, also stops at the longest wall time of the other
methods of the same seed: it gets the same time instead). Then on the held-out worlds
(3 noise seeds, 5000 steps): every final controller, the shipped robust controllers (the
whole robust preset, about 5.6e8 robot-steps), the hand-made rows and each NN method's
learning-curve snapshots; and the final controllers with the robots of the robustness
study (`evolution.robustness`, the reality-gap grid's "all at once" levels, 2 seeds).
Writes OUT/methods.md (the tables), OUT/methods.json and OUT/learning_curve.png.
Rerun the same command after a kill: finished runs are kept, an interrupted one resumes.
"""

from __future__ import annotations

import csv
import hashlib
import importlib.util
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from evolution.compare import compare
from evolution.robustness import main as robustness
from khepsim import SimulationSettings, resolve_controller
from khepsim.atomic import write_text_atomic
from khepsim.options import OneLineParser, command, seed_range, use_file_backend
from khepsim.suites import load_worlds

ROOT = Path(__file__).resolve().parents[1]
WORLDS = ["heldout", "new1", "new2", "wide_loop", "room"]
FIXED = {"wall follower": "wall_follower", "avoider": "avoider", "Braitenberg": "braitenberg"}
SHIPPED = {f"fuzzy GA, robust preset (shipped seed {s})":
           str(ROOT / "controllers" / "evolved" / f"robust_seed{s}.genome.json") for s in range(3)}
#: The shipped robust controllers' cost: 6 restarts x (41 generations x 100 x 8 mazes x
#: 2000 steps + at most 3 x 41 validated x 48 mazes x 5000 steps).
SHIPPED_STEPS = 6 * (41 * 100 * 8 * 2000 + 3 * 41 * 48 * 5000)
#: The fuzzy GA at a given budget: the robust preset as one cheap restart.
FUZZY = ["--restarts", "1", "--population", "50", "--worlds-per-generation", "6",
         "--validate-top", "2"]
FUZZY_STEPS_PER_GENERATION = 50 * 6 * 2000 + 2 * 48 * 5000  # at most (validation dedupes)
GRID = ["ir_noise=1,3", "ir_range=50,40,60", "ir_gain=0,0.3", "ir_offset=0",
        "dead_sensors=0,1", "wheel_gain=1,0.85", "latency=0,1,2", "motor_noise=1,3"]


def _run(argv: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, *argv], check=True, cwd=ROOT)
    return round(time.perf_counter() - t, 1)


def train_fuzzy(seed: int, budget: int, out: Path) -> dict:
    """The fuzzy GA's run of ``seed`` (kept if done): its controller, cost and time."""
    folder, record = out / f"fuzzy-s{seed}", out / f"fuzzy-s{seed}.json"
    if record.exists():
        return json.loads(record.read_text())
    generations = max(1, budget // FUZZY_STEPS_PER_GENERATION - 1)
    argv = (["--resume", str(folder)] if folder.exists() else
            ["--preset", "robust", "--seed", str(seed), *FUZZY, "--generations",
             str(generations), "--out", str(folder)])
    print(f"fuzzy GA, seed {seed}: {generations} generations -> {folder}", flush=True)
    wall = _run(["-m", "evolution.run", *argv, "--quiet"])
    result = {"method": "fuzzy", "seed": seed, "wall_s": wall,
              "robot_steps": (generations + 1) * FUZZY_STEPS_PER_GENERATION,
              "controller": str(folder / "best.json")}
    write_text_atomic(record, json.dumps(result))
    return result


def train_other(method: str, seed: int, budget: int, out: Path, wall_s: float) -> dict:
    """``method``'s run of ``seed`` (kept if done, resumed if interrupted)."""
    folder = out / f"{method}-s{seed}"
    if not (folder / "summary.json").exists():
        print(f"{method}, seed {seed} -> {folder}", flush=True)
        _run(["-m", "evolution.methods", "--method", method, "--budget", str(budget),
              "--seed", str(seed), "--out", str(folder), "--quiet",
              *(["--wall-s", str(wall_s)] if wall_s else []),
              *(["--resume"] if (folder / "state.pkl").exists() else [])])
    summary = json.loads((folder / "summary.json").read_text())
    curve = json.loads((folder / "curve.json").read_text())
    return {"method": method, "seed": seed, "wall_s": summary["wall_s"],
            "robot_steps": summary["robot_steps"], "size": summary["size"],
            "controller": str(folder / "controller.json"),
            "curve": [{**p, "file": str(folder / p["file"])} for p in curve]}


def _key(spec: str) -> str:
    """A controller spec with its file's size and time: a cache key."""
    path = Path(spec)
    return f"{spec}|{path.stat().st_size}|{path.stat().st_mtime_ns}" if path.exists() else spec


def held_out(controllers: dict[str, str], cache: Path | None = None) -> dict[str, dict]:
    """Per controller: goal share, collision steps and steps to goal per episode on the
    held-out worlds, and the worlds where it missed a goal (kept in ``cache`` per file:
    a rerun measures only what is new)."""
    known = json.loads(cache.read_text()) if cache and cache.exists() else {}
    todo = {n: spec for n, spec in controllers.items() if _key(spec) not in known}
    if todo:
        known.update({_key(todo[n]): r for n, r in _measure(todo).items()})
        if cache:
            write_text_atomic(cache, json.dumps(known))
    return {n: known[_key(spec)] for n, spec in controllers.items()}


def _measure(controllers: dict[str, str]) -> dict[str, dict]:
    ctls = {name: resolve_controller(spec) for name, spec in controllers.items()}
    cells = compare(load_worlds(WORLDS), ctls, seeds=3, settings=SimulationSettings(steps=5000))
    out = {}
    for name in ctls:
        mine = [c for c in cells if c.controller == name]
        goal = np.concatenate([c.values["goal"] for c in mine])
        steps = np.concatenate([c.values["goal_step"] for c in mine])
        out[name] = {"goal_share": float(goal.mean()),
                     "collisions": float(np.mean(np.concatenate(
                         [c.values["collisions"] for c in mine]))),
                     "steps_to_goal": float(np.nanmean(steps)) if goal.any() else None,
                     "missed": {c.world: float(c.values["goal"].mean()) for c in mine
                                if c.values["goal"].mean() < 1}}
    return out


def perturbed(controllers: dict[str, str], out: Path) -> dict[str, dict[str, list[float]]]:
    """Per controller and "all at once" level (1, 2): goal share and collision steps (a
    study per set of controllers, in OUT-<its hash>: it resumes, and another set starts
    its own)."""
    digest = hashlib.sha256(json.dumps(controllers, sort_keys=True).encode()).hexdigest()
    out = out.with_name(f"{out.name}-{digest[:8]}")
    status = robustness(["--controllers", *[f"{n}={p}" for n, p in controllers.items()],
                         "--worlds", *WORLDS, "--kinds", "combined", "--seeds", "2",
                         "--steps", "5000", "--workers", "2", "--out", str(out),
                         *[a for g in GRID for a in ("--grid", g)]])
    if status:
        sys.exit(status)
    rows: dict[str, dict[str, list[float]]] = {}
    with open(out / "robustness.csv", newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            if r["kind"] == "combined":
                rows.setdefault(r["controller"], {})[r["magnitude"]] = [
                    float(r["goal_share"]), float(r["collision_steps_per_episode"])]
    return rows


def learning_curve(runs: list[dict], cache: Path) -> list[dict]:
    """Held-out goal share of every distinct snapshot of every NN run."""
    points = {}
    for run in runs:
        for p in run.get("curve", []):
            key = (run["method"], run["seed"], p["robot_steps"])
            points[key] = p["file"]
    shares = held_out({f"{m}|{s}|{n}": f for (m, s, n), f in points.items()}, cache)
    return [{"method": m, "seed": s, "robot_steps": n,
             "goal_share": shares[f"{m}|{s}|{n}"]["goal_share"]} for (m, s, n) in points]


def plot(curve: list[dict], finals: list[dict], path: Path) -> None:
    use_file_backend()
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for k, method in enumerate(sorted({p["method"] for p in curve})):
        for seed in sorted({p["seed"] for p in curve if p["method"] == method}):
            pts = sorted((p["robot_steps"], p["goal_share"]) for p in curve
                         if p["method"] == method and p["seed"] == seed)
            ax.plot(*zip(*pts, strict=True), "o-", color=f"C{k}", alpha=0.7, ms=3,
                    label=method if seed == min(p["seed"] for p in curve
                                                if p["method"] == method) else None)
    seen = set()
    for f in finals:
        marker = "s" if "equal" in f["label"] else "D"
        ax.plot(f["robot_steps"], f["goal_share"], marker, color="black", ms=6,
                mfc="white" if marker == "D" else "black",
                label=None if f["label"] in seen else f["label"])
        seen.add(f["label"])
    ax.set_xscale("log")
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set(xlabel="robot-steps spent (training and validation)",
           ylabel="held-out goal share (24 worlds x 3 seeds)", ylim=(-0.02, 1.02))
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _size(run: dict) -> str:
    size = run.get("size")
    if size is None:  # the fuzzy GA's rule base
        rb = resolve_controller(run["controller"]).rulebase
        n, c = rb.n_rules, rb.count_fuzzy_sets(False)
        return f"{n} rule{'s' * (n != 1)}, {c} condition{'s' * (c != 1)}"
    return ", ".join(f"{v} {k}" for k, v in size.items())


def _cells(h: dict) -> str:
    steps = "-" if h["steps_to_goal"] is None else f"{h['steps_to_goal']:.0f}"
    return f"{h['goal_share']:.0%} | {h['collisions']:.1f} | {steps}"


def report(runs: list[dict], ho: dict, pert: dict, budget: int) -> str:
    lines = [f"Budget {budget:.3g} robot-steps per run; held-out: {', '.join(WORLDS)} "
             "(24 worlds), 3 noise seeds, 5000 steps.", "",
             "| method | seed | held-out goal | collision steps | steps to goal | "
             "robot-steps | wall time (s) | size | all at once, level 1 | level 2 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        name = f"{r['method']} s{r['seed']}"
        p = pert.get(name, {})
        lv = [f"{p[m][0]:.0%} / {p[m][1]:.1f}" if m in p else "-" for m in ("1", "2")]
        lines.append(f"| {r['method']} | {r['seed']} | {_cells(ho[name])} | "
                     f"{r['robot_steps']:.3g} | {r['wall_s']:.0f} | {_size(r)} | "
                     f"{lv[0]} | {lv[1]} |")
    for name in [*SHIPPED, *FIXED]:
        p = pert.get(name, {})
        lv = [f"{p[m][0]:.0%} / {p[m][1]:.1f}" if m in p else "-" for m in ("1", "2")]
        steps = f"{SHIPPED_STEPS:.3g}" if name in SHIPPED else "-"
        lines.append(f"| {name} | | {_cells(ho[name])} | {steps} | | | {lv[0]} | {lv[1]} |")
    lines += ["", "Worlds where a goal was missed (share of its 3 episodes reached):", ""]
    for name, h in ho.items():
        missed = h["missed"]
        if "|" in name or not missed:
            continue
        if len(missed) > 8:
            lines.append(f"- {name}: {len(missed)} of the 24 worlds")
        else:
            lines.append(f"- {name}: " + ", ".join(f"{w} {g:.0%}" for w, g in missed.items()))
    return "\n".join(lines) + "\n"


@command
def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--budget", type=float, default=3e7, help="robot-steps per run")
    p.add_argument("--seeds", type=seed_range, default=seed_range("0-2"), help="e.g. 0-2")
    p.add_argument("--methods", nargs="+", default=["fuzzy", "cmaes", "ga-mlp", "neat", "ppo"])
    p.add_argument("--out", required=True, help="output folder")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    out, budget = Path(args.out), int(args.budget)
    out.mkdir(parents=True, exist_ok=True)
    methods = list(args.methods)
    if "ppo" in methods and importlib.util.find_spec("stable_baselines3") is None:
        print("ppo left out: pip install -e '.[rl]' for Stable-Baselines3", flush=True)
        methods.remove("ppo")
    runs = []
    for seed in args.seeds:
        fuzzy = train_fuzzy(seed, budget, out) if "fuzzy" in methods else None
        runs += [fuzzy] if fuzzy else []
        for m in [m for m in methods if m != "fuzzy"]:
            # PPO is bounded by its network updates: it also stops at the longest time
            # any other method of this seed took
            wall = max((r["wall_s"] for r in runs if r["seed"] == seed), default=0.0)
            runs.append(train_other(m, seed, budget, out, wall if m == "ppo" else 0.0))
    finals = {f"{r['method']} s{r['seed']}": r["controller"] for r in runs}
    cache = out / "held_out_cache.json"
    ho = held_out({**finals, **SHIPPED, **FIXED}, cache)
    pert = perturbed({**finals, **SHIPPED, **FIXED}, out / "robustness")
    curve = learning_curve(runs, cache)
    marks = [{"label": "fuzzy GA, equal budget", "robot_steps": r["robot_steps"],
              "goal_share": ho[f"fuzzy s{r['seed']}"]["goal_share"]}
             for r in runs if r["method"] == "fuzzy"]
    marks += [{"label": "fuzzy GA, robust preset (shipped)", "robot_steps": SHIPPED_STEPS,
               "goal_share": ho[n]["goal_share"]} for n in SHIPPED]
    plot(curve, marks, out / "learning_curve.png")
    text = report(runs, ho, pert, budget)
    write_text_atomic(out / "methods.md", text)
    write_text_atomic(out / "methods.json", json.dumps(
        {"runs": runs, "held_out": ho, "perturbed": pert, "curve": curve}, indent=1))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
