"""Operators as settings and toolbox hooks: what they change, what a run records, and
that resuming keeps them (evolution.operators)."""

from __future__ import annotations

import json
import random
from dataclasses import replace
from pathlib import Path

import pytest
from deap import base, creator, tools
from support import interrupted, kill_run_after

from evolution import ConfigError, RunConfig, evolve
from evolution.cli import main
from evolution.ga import make_toolbox
from evolution.operators import apply_hook, sel_roulette

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = str(ROOT / "worlds" / "corridor.json")
SMALL = RunConfig(worlds=(CORRIDOR,), population=8, generations=3, steps=150, seed=5)
#: A run that takes long enough to be killed in the middle (as test_evolution's).
ARGS = ["--world", CORRIDOR, "--population", "10", "--generations", "5", "--steps", "250",
        "--seed", "9", "--workers", "1", "--quiet"]


def toolbox_of(config: RunConfig) -> dict:
    return apply_hook(make_toolbox(config), config, None)["toolbox"]


def test_the_default_operators_are_the_papers():
    tb = toolbox_of(RunConfig())
    assert (tb["mate"]["function"], tb["mate"]["keywords"]) == ("cxTwoPoint", {})
    assert (tb["mutate"]["function"], tb["mutate"]["keywords"]) == ("mutFlipBit",
                                                                    {"indpb": 0.05})
    assert (tb["select"]["function"], tb["select"]["keywords"]) == ("selTournament",
                                                                    {"tournsize": 2})
    assert "parents" not in tb


@pytest.mark.parametrize("change, alias, function, keywords", [
    ({"crossover": "one-point"}, "mate", "cxOnePoint", {}),
    ({"crossover": "uniform", "cx_indpb": 0.2}, "mate", "cxUniform", {"indpb": 0.2}),
    ({"selection": "roulette"}, "select", "sel_roulette", {}),
    ({"selection": "best"}, "select", "selBest", {}),
    ({"selection": "random"}, "select", "selRandom", {}),
    ({"selection": "tournament", "tournament": 5}, "select", "selTournament",
     {"tournsize": 5}),
    ({"selection": "nsga2", "objectives": ("checkpoints", "rules")}, "select", "selNSGA2", {}),
    ({"selection": "nsga2", "objectives": ("checkpoints", "rules")}, "parents",
     "selTournamentDCD", {}),
    ({"mutation": "per-individual", "mut_bits": 7.0}, "mutate", "mutFlipBit",
     {"indpb": 7 / 350}),
])
def test_each_setting_registers_its_deap_operator(change, alias, function, keywords):
    entry = toolbox_of(replace(RunConfig(), **change))[alias]
    assert entry["function"] == function and entry["keywords"] == pytest.approx(keywords)


def test_roulette_draws_in_proportion_to_fitness_above_the_worst():
    cls = creator.Genome
    pop = [cls([k]) for k in range(3)]
    for ind, f in zip(pop, (-900.0, -600.0, -300.0), strict=True):  # eq. (18) is negative
        ind.fitness.values = (f,)
    random.seed(1)
    counts = [0, 0, 0]
    for ind in sel_roulette(pop, 6000):
        counts[ind[0]] += 1
    assert counts[0] == 0  # the worst has weight 0
    assert counts[2] / counts[1] == pytest.approx(2.0, rel=0.1)  # 600 : 300
    for ind in pop:
        ind.fitness.values = (-5.0,)
    assert {ind[0] for ind in sel_roulette(pop, 300)} == {0, 1, 2}  # all equal: uniform


def _rows(result) -> list[dict]:
    return [dict(r) for r in result.logbook]


def test_each_operator_changes_the_run(tmp_path):
    base_run = evolve(SMALL, tmp_path / "paper", workers=1, log=None)
    population = json.loads((tmp_path / "paper" / "checkpoint.json").read_text())["population"]
    for name, change in [("uniform", {"crossover": "uniform"}),
                         ("one-point", {"crossover": "one-point"}),
                         ("roulette", {"selection": "roulette"})]:
        other = evolve(replace(SMALL, **change), tmp_path / name, workers=1, log=None)
        final = json.loads((tmp_path / name / "checkpoint.json").read_text())["population"]
        assert final != population, name
        assert _rows(other)[0] == _rows(base_run)[0]  # generation 0 is the same random one
        assert _rows(other) != _rows(base_run), name


def test_uniform_crossover_survives_a_kill_and_resume(tmp_path, capsys):
    uniform = [*ARGS, "--crossover", "uniform", "--cx-indpb", "0.3"]
    assert main([*uniform, "--out", str(tmp_path / "whole")]) == 0
    assert main([*ARGS, "--out", str(tmp_path / "two-point")]) == 0
    killed = tmp_path / "killed"
    assert kill_run_after(uniform, killed) < 5, "the run finished before it could be killed"
    # the checkpoint says how it was bred; resume must not fall back to two-point
    saved = json.loads((killed / "checkpoint.json").read_text())
    assert saved["config"]["crossover"] == "uniform"
    assert saved["operators"]["toolbox"]["mate"]["function"] == "cxUniform"
    assert main(["--resume", str(killed), "--crossover", "two-point", "--quiet"]) == 2
    assert "--crossover" in capsys.readouterr().err
    assert main(["--resume", str(killed), "--quiet"]) == 0
    logbook = (killed / "logbook.csv").read_text()
    assert logbook == (tmp_path / "whole" / "logbook.csv").read_text()
    assert logbook != (tmp_path / "two-point" / "logbook.csv").read_text()
    best = json.loads((killed / "best.json").read_text())
    assert best["genome"] == json.loads((tmp_path / "whole" / "best.json").read_text())["genome"]
    assert best["config"]["crossover"] == "uniform" and best["config"]["cx_indpb"] == 0.3
    assert best["operators"]["toolbox"]["mate"] == {
        "function": "cxUniform", "module": "deap.tools.crossover", "args": [],
        "keywords": {"indpb": 0.3}}


def uniform_hook(tb: base.Toolbox) -> None:
    tb.register("mate", tools.cxUniform, indpb=0.5)


def other_hook(tb: base.Toolbox) -> None:
    tb.register("mate", tools.cxUniform, indpb=0.3)


def test_a_hook_gives_the_run_its_setting_would_and_is_recorded(tmp_path):
    hooked = evolve(SMALL, tmp_path / "hooked", workers=1, log=None, toolbox_hook=uniform_hook)
    setting = evolve(replace(SMALL, crossover="uniform"), tmp_path / "setting", workers=1,
                  log=None)
    plain = evolve(SMALL, tmp_path / "plain", workers=1, log=None)
    assert _rows(hooked) == _rows(setting) != _rows(plain)
    assert hooked.best_genome == setting.best_genome
    ops = json.loads((tmp_path / "hooked" / "best.json").read_text())["operators"]
    assert ops["hook"] == {"name": f"{__name__}.uniform_hook", "registered": ["mate"],
                           "unregistered": []}
    assert ops["toolbox"]["mate"]["function"] == "cxUniform"
    assert ops["toolbox"]["mate"]["keywords"] == {"indpb": 0.5}
    saved = json.loads((tmp_path / "hooked" / "checkpoint.json").read_text())["operators"]
    assert saved == ops


def test_a_hooked_run_resumes_only_with_the_same_hook(tmp_path, capsys):
    evolve(SMALL, tmp_path / "whole", workers=1, log=None, toolbox_hook=uniform_hook)
    cut = tmp_path / "cut"
    interrupted(SMALL, cut, 2, toolbox_hook=uniform_hook)
    with pytest.raises(ConfigError, match=r"toolbox hook .*uniform_hook \(mate=cxUniform\("
                                          r"indpb=0.5\)\).*toolbox_hook="):
        evolve(None, cut, resume=True, log=None)
    assert main(["--resume", str(cut), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "toolbox hook" in err and "Traceback" not in err
    with pytest.raises(ConfigError, match=r"mate was cxUniform\(indpb=0.5\), got "
                                          r"cxUniform\(indpb=0.3\)"):
        evolve(None, cut, resume=True, log=None, toolbox_hook=other_hook)
    resumed = evolve(None, cut, resume=True, log=None, workers=1, toolbox_hook=uniform_hook)
    assert (cut / "logbook.csv").read_text() == (tmp_path / "whole" / "logbook.csv").read_text()
    assert resumed.best_genome == json.loads((tmp_path / "whole" / "best.json").read_text())[
        "genome"]


def test_a_run_started_without_a_hook_refuses_one_on_resume(tmp_path):
    interrupted(SMALL, tmp_path, 1)
    with pytest.raises(ConfigError, match="mate was cxTwoPoint"):
        evolve(None, tmp_path, resume=True, log=None, toolbox_hook=uniform_hook)


def test_a_hook_may_not_remove_what_the_ga_calls(tmp_path):
    with pytest.raises(ConfigError, match="toolbox_hook: it removed 'mate'"):
        evolve(SMALL, tmp_path / "r", log=None, toolbox_hook=lambda tb: tb.unregister("mate"))
    assert not (tmp_path / "r").exists()


def test_a_format_2_checkpoint_resumes_with_the_papers_operators(tmp_path):
    whole = evolve(SMALL, tmp_path / "whole", workers=1, log=None)
    cut = tmp_path / "cut"
    interrupted(SMALL, cut, 2)
    path = cut / "checkpoint.json"
    data = json.loads(path.read_text())
    data["format"] = "khepsim-evolution-checkpoint/2"
    for name in ("operators", "pareto", "hall_of_fame"):
        del data[name]
    for name in ("crossover", "cx_indpb", "selection", "objectives", "hall_of_fame"):
        del data["config"][name]
    path.write_text(json.dumps(data))
    resumed = evolve(None, cut, resume=True, workers=1, log=None)
    assert _rows(resumed) == _rows(whole) and resumed.best_genome == whole.best_genome
    assert json.loads(path.read_text())["format"] == "khepsim-evolution-checkpoint/3"


@pytest.mark.parametrize("extra, needle", [
    (["--selection", "nsga2"], "objectives"),
    (["--objectives", "rules"], "objectives"),
    (["--objectives", "rules", "rules"], "objectives"),
    (["--objectives", "rules", "checkpoints", "--selection", "tournament"], "selection"),
    (["--objectives", "rules", "checkpoints", "--population", "6"], "multiple of 4"),
    (["--cx-indpb", "1.5"], "cx_indpb"),
    (["--cx-indpb", "nan"], "cx_indpb"),
    (["--hall-of-fame", "-1"], "hall_of_fame"),
    (["--hall-of-fame", str(10**6)], "hall_of_fame"),
])
def test_bad_operator_settings_are_one_line(tmp_path, capsys, extra, needle):
    argv = ["--world", CORRIDOR, "--population", "8", "--generations", "0", "--steps", "5",
            "--workers", "1", "--quiet", "--out", str(tmp_path / "r"), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and needle in err, err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("option", ["--crossover", "--selection", "--objectives"])
def test_unknown_operator_names_are_refused_by_the_parser(capsys, option):
    with pytest.raises(SystemExit) as exit_:
        main([option, "bogus"])
    assert exit_.value.code == 2 and "invalid choice" in capsys.readouterr().err
