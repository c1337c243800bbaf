"""Multi-objective evolution (NSGA-II over terms of eq. (18)), its Pareto front and the
hall of fame: what they hold, and that they are reproducible and survive a kill."""

from __future__ import annotations

import json
from dataclasses import asdict, replace
from pathlib import Path

import pytest
from support import interrupted, kill_run_after

from controllers import decode_genome, encode_genome, load_controller
from evolution import ConfigError, RunConfig, evolve
from evolution.cli import main
from evolution.ga import individual_class
from evolution.parallel import SerialBackend

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = str(ROOT / "worlds" / "corridor.json")
OBJECTIVES = ("checkpoints", "collisions", "distance", "rules", "fuzzy_sets")
NSGA = RunConfig(worlds=(CORRIDOR,), population=12, generations=3, steps=200, seed=3,
                 objectives=("checkpoints", "distance", "collisions", "rules"), selection="nsga2")
#: Each objective's Evaluation field and sense, written out here rather than taken from
#: the code under test: +1 more is better, -1 less is better.
SENSE = {"checkpoints": ("checkpoints", 1), "collisions": ("collisions", -1),
         "distance": ("distance_cm", 1), "rules": ("rules", -1), "fuzzy_sets": ("fuzzy_sets", -1)}


class Recording(SerialBackend):
    """Evaluates in this process and keeps every (genome, Evaluation) it returned."""

    def __init__(self) -> None:
        self.seen: list[tuple[object, object]] = []  # (genome (350,), Evaluation)

    def submit_all(self, fn, tasks):
        results = super().submit_all(fn, tasks)
        for task, evs in zip(tasks, results, strict=True):
            self.seen += list(zip((g.copy() for g in task.genomes), evs, strict=True))
        return results


def oriented(values: dict, objectives) -> tuple[float, ...]:
    """An evaluation's objectives, each turned so that more is better."""
    return tuple(SENSE[o][1] * values[SENSE[o][0]] for o in objectives)


def dominates(a: tuple, b: tuple) -> bool:
    return all(x >= y for x, y in zip(a, b, strict=True)) and a != b


def controller(genome) -> bytes:
    """Genomes that decode to the same rule base give the same key."""
    return encode_genome(decode_genome(genome)).tobytes()


def test_deap_fitness_weights_maximize_and_minimize_the_right_terms():
    fitness = individual_class(OBJECTIVES)().fitness
    assert fitness.weights == (1.0, -1.0, 1.0, -1.0, -1.0)
    a, b = individual_class(OBJECTIVES)(), individual_class(OBJECTIVES)()
    a.fitness.values = (3, 0, 50.0, 2, 4)  # more checkpoints and distance, fewer of the rest
    b.fitness.values = (2, 5, 40.0, 3, 6)
    assert a.fitness.dominates(b.fitness) and not b.fitness.dominates(a.fitness)


def test_the_front_holds_every_non_dominated_point_and_nothing_else(tmp_path):
    backend = Recording()
    result = evolve(NSGA, tmp_path, log=None, backend=backend)
    assert len(backend.seen) == NSGA.population * (NSGA.generations + 1)
    doc = json.loads((tmp_path / "pareto.json").read_text())
    assert [o["name"] for o in doc["objectives"]] == list(NSGA.objectives)
    assert [o["sense"] for o in doc["objectives"]] == ["max", "max", "min", "min"]
    members = doc["members"]
    assert len(members) >= 3 and result.pareto is not None and len(result.pareto) == len(members)
    evaluated = [oriented(vars(ev), NSGA.objectives) for _, ev in backend.seen]
    front = [oriented(m["evaluation"], NSGA.objectives) for m in members]
    for k, m in enumerate(front):
        assert not any(dominates(e, m) for e in evaluated), f"member {k} is dominated"
    for e in evaluated:  # and the front misses nothing: each evaluation is matched or beaten
        assert any(m == e or dominates(m, e) for m in front)
    assert len(set(front)) == len(front), "two members at one point"
    for m in members:
        assert m["objectives"] == {o: m["evaluation"][SENSE[o][0]] for o in NSGA.objectives}
        assert m["rules"] == str(decode_genome(m["genome"])).splitlines()
    text = (tmp_path / "pareto.md").read_text()
    assert all(f"## Member {k}:" in text for k in range(len(members)))
    assert (tmp_path / "pareto.png").stat().st_size > 0
    rows = list(result.logbook)
    assert rows[-1]["front"] == len(members) and all(r["evals"] == 12 for r in rows)


def test_nsga2_runs_are_the_same_with_1_and_2_workers(tmp_path):
    one = evolve(NSGA, tmp_path / "one", workers=1, log=None)
    two = evolve(NSGA, tmp_path / "two", workers=2, log=None)
    for name in ("pareto.json", "logbook.csv", "pareto.md"):
        assert (tmp_path / "one" / name).read_text() == (tmp_path / "two" / name).read_text()
    assert one.best_genome == two.best_genome
    other = evolve(replace(NSGA, seed=4), tmp_path / "other", workers=1, log=None)
    assert other.pareto != one.pareto


def test_nsga2_is_not_the_weighted_sum(tmp_path):
    nsga = evolve(NSGA, tmp_path / "nsga", workers=1, log=None)
    scalar = evolve(replace(NSGA, objectives=(), selection="tournament"), tmp_path / "sum",
                 workers=1, log=None)

    def rows(result):
        return [{k: v for k, v in r.items() if k != "front"} for r in result.logbook]

    assert rows(nsga)[0] == rows(scalar)[0]  # the same random generation 0
    assert rows(nsga) != rows(scalar)
    assert not (tmp_path / "sum" / "pareto.json").exists() and scalar.pareto is None


def test_an_nsga2_run_killed_and_resumed_ends_as_the_whole_run(tmp_path):
    args = ["--world", CORRIDOR, "--objectives", "checkpoints", "distance", "rules",
            "--population", "12", "--generations", "5", "--steps", "250", "--seed", "9",
            "--workers", "1", "--hall-of-fame", "3", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "whole")]) == 0
    killed = tmp_path / "killed"
    assert kill_run_after(args, killed) < 5, "the run finished before it could be killed"
    assert main(["--resume", str(killed), "--quiet"]) == 0
    for name in ("logbook.csv", "pareto.json", "pareto.md", "hall_of_fame.json"):
        assert (killed / name).read_text() == (tmp_path / "whole" / name).read_text(), name
    whole = json.loads((tmp_path / "whole" / "best.json").read_text())
    resumed = json.loads((killed / "best.json").read_text())
    assert resumed["genome"] == whole["genome"]
    assert resumed["config"]["selection"] == "nsga2"
    assert resumed["operators"]["toolbox"]["select"]["function"] == "selNSGA2"


def test_the_hall_of_fame_holds_the_best_distinct_controllers(tmp_path):
    backend = Recording()
    config = RunConfig(worlds=(CORRIDOR,), population=8, generations=4, steps=150, seed=5,
                       hall_of_fame=4)
    result = evolve(config, tmp_path, log=None, backend=backend)
    best_of: dict[bytes, float] = {}
    for genome, ev in backend.seen:
        key = controller(genome)
        best_of[key] = max(best_of.get(key, -float("inf")), ev.fitness)
    expected = sorted(best_of.values(), reverse=True)[:4]
    doc = json.loads((tmp_path / "hall_of_fame.json").read_text())
    members = doc["members"]
    assert [m["evaluation"]["fitness"] for m in members] == expected
    assert len({controller(m["genome"]) for m in members}) == 4
    assert members[0]["evaluation"] == asdict(result.best.evaluation)
    assert [m["genome"] for m in members] == [r.genome for r in result.hall_of_fame]


def test_front_and_hall_of_fame_members_load_by_number(tmp_path, capsys):
    evolve(replace(NSGA, hall_of_fame=2), tmp_path / "r", workers=1, log=None)
    doc = json.loads((tmp_path / "r" / "pareto.json").read_text())
    last = len(doc["members"]) - 1
    ctl = load_controller(f"{tmp_path / 'r' / 'pareto.json'}#{last}")
    assert ctl.rulebase == decode_genome(doc["members"][last]["genome"])
    hall = json.loads((tmp_path / "r" / "hall_of_fame.json").read_text())
    assert load_controller(f"{tmp_path / 'r' / 'hall_of_fame.json'}#1").rulebase == \
        decode_genome(hall["members"][1]["genome"])
    from khepsim import ControllerError, resolve_controller

    front = tmp_path / "r" / "pareto.json"
    for spec, needle in [(f"{front}#x", "member number from 0"),
                         (f"{tmp_path / 'r' / 'best.json'}#0", "list 'members'"),
                         (f"{tmp_path / 'none.json'}#0", "is not a file")]:
        with pytest.raises(ControllerError, match=needle):
            resolve_controller(spec)
    from evolution.compare import main as compare

    assert compare(["--worlds", CORRIDOR, "--controllers", f"{front}#0", f"{front}#{last}",
                    "--seeds", "1", "--steps", "20", "--out", str(tmp_path / "cmp")]) == 0
    table = (tmp_path / "cmp" / "comparison.md").read_text()
    assert "| pareto#0 |" in table and f"| pareto#{last} |" in table
    from controllers.analyze import main as analyze

    assert analyze(["--world", CORRIDOR, "--controller", f"{front}#{last + 1}",
                    "--out", str(tmp_path / "an"), "--steps", "20", "--seeds", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"expected a member number from 0 to {last}" in err
    assert analyze(["--world", CORRIDOR, "--controller", f"{front}#0", "--out",
                    str(tmp_path / "an"), "--steps", "20", "--seeds", "0",
                    "--figures", "0"]) == 0


@pytest.mark.parametrize("change, needle", [
    (lambda d: d.__setitem__("pareto", None), "pareto: expected the Pareto front"),
    (lambda d: d.__setitem__("pareto", []), "pareto: expected at least one member"),
    (lambda d: d["pareto"][0].__setitem__("genome", "01"), "pareto[0].genome"),
    (lambda d: d.__setitem__("hall_of_fame", d["hall_of_fame"] * 3), "hall_of_fame"),
    (lambda d: d["evaluations"][0].pop("rules"), "evaluations[0]"),
    (lambda d: d["logbook"][0].pop("front"), "logbook[0]"),
    (lambda d: d["operators"].__setitem__("hook", 3), "operators.hook"),
    (lambda d: d["operators"]["toolbox"]["select"].__setitem__("function", "selBest"),
     "select was selBest(), got selNSGA2()"),
], ids=["no front", "empty front", "bad member", "hall too long", "no term", "no front column",
        "bad hook", "other operator"])
def test_damaged_multi_objective_checkpoints_are_refused(tmp_path, change, needle):
    cut = tmp_path / "cut"
    interrupted(replace(NSGA, hall_of_fame=2), cut, 2)
    path = cut / "checkpoint.json"
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError) as error:
        evolve(None, cut, resume=True, log=None)
    assert needle in str(error.value) and len(str(error.value).splitlines()) == 1
