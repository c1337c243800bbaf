"""Restarts (`evolution.restarts`): R plain runs, the best on the validation worlds chosen."""

from __future__ import annotations

import json
from dataclasses import asdict, replace

import numpy as np
import pytest
from support import ROOT, DiesAtGeneration, kill_run_after

from evolution import EvaluationError, RunConfig, evolve
from evolution.cli import main
from evolution.config import ConfigError
from evolution.generation import load_world_set, score_validation
from evolution.parallel import SerialBackend

CORRIDOR = str(ROOT / "worlds" / "corridor.json")
VALIDATE = ("seeds=600-601,cols=3-3,rows=2-2,cell=150-150",)
CONFIG = RunConfig(worlds=(CORRIDOR,), validate=VALIDATE, validate_top=2,
                   select_by="validation", population=8, generations=2, steps=120, seed=4,
                   restarts=3)


def _best(folder) -> dict:
    return json.loads((folder / "best.json").read_text())


def test_each_restart_is_the_plain_run_of_its_seed_and_validation_chooses(tmp_path):
    result = evolve(CONFIG, tmp_path / "r", workers=1, log=None)
    top = _best(tmp_path / "r")
    genomes = []
    for k in range(3):
        plain = evolve(replace(CONFIG, restarts=1, seed=4 * 3 + k), tmp_path / f"p{k}",
                       workers=1, log=None)
        assert _best(tmp_path / "r" / f"restart-{k}")["genome"] == plain.best_genome
        assert top["restarts"][k]["seed"] == 4 * 3 + k
        genomes.append([int(c) for c in plain.best_genome])
    # every final controller validated alike; the most held-out goals, then fewer
    # collisions, then fitness
    checks = score_validation(SerialBackend(), load_world_set(CONFIG), CONFIG,
                              np.array(genomes, dtype=np.uint8))
    k = max(range(3), key=lambda j: (checks[j].goal_share, -checks[j].collisions,
                                     checks[j].fitness))
    assert top["restart"] == k and top["genome"] == result.best_genome == "".join(
        map(str, genomes[k]))
    assert top["validation"] == checks[k].to_json()
    assert result.restart == k and result.best.validation == checks[k]
    assert [r["chosen"] for r in top["restarts"]] == [j == k for j in range(3)]
    assert (tmp_path / "r" / "restarts.csv").read_text().count("\n") == 1 + 3
    assert top["config"]["restarts"] == 3


KILL_ARGS = ["--world", CORRIDOR, "--validate", *VALIDATE, "--select-by", "validation",
             "--population", "10", "--generations", "5", "--steps", "250", "--seed", "2",
             "--restarts", "2", "--workers", "1"]


def _same_run(resumed_dir, whole_dir) -> None:
    whole, resumed = _best(whole_dir), _best(resumed_dir)
    for key in ("genome", "evaluation", "validation", "restart", "restarts"):
        assert resumed[key] == whole[key], key
    for name in ("logbook.csv", "restarts.csv"):
        assert (resumed_dir / name).read_text() == (whole_dir / name).read_text()


def test_killed_restarted_run_resumes_to_the_same_result(tmp_path):
    assert main([*KILL_ARGS, "--out", str(tmp_path / "whole"), "--quiet"]) == 0
    killed = tmp_path / "killed"
    # SIGKILL in the first restart's generations
    assert kill_run_after(KILL_ARGS, killed, checkpoint="restart-0/checkpoint.json") < 5, (
        "the run finished its first restart before it could be killed")
    assert not (killed / "best.json").exists() and not (killed / "restart-1").exists()
    assert main(["--resume", str(killed), "--quiet"]) == 0
    _same_run(killed, tmp_path / "whole")


# Each restart: 3 generations, an evaluation and a validation each, 8 backend calls; then
# the final validation, call 17: stopped in restart 0, in restart 1, and before the choice.
@pytest.mark.parametrize("calls", [3, 11, 16])
def test_interrupted_restarted_run_resumes_to_the_same_result(tmp_path, calls):
    config = replace(CONFIG, restarts=2, generations=3)
    evolve(config, tmp_path / "whole", log=None, backend=SerialBackend())
    with pytest.raises(EvaluationError):
        evolve(config, tmp_path / "cut", log=None, backend=DiesAtGeneration(calls))
    assert not (tmp_path / "cut" / "best.json").exists()
    evolve(None, tmp_path / "cut", resume=True, log=None, backend=SerialBackend())
    _same_run(tmp_path / "cut", tmp_path / "whole")


@pytest.mark.parametrize("change, field", [
    ({"restarts": 0}, "restarts"),
    ({"restarts": 2, "validate": (), "select_by": "training"}, "restarts"),
    ({"restarts": 1000}, "restarts"),
    ({"val_w_collisions": float("nan")}, "val_w_collisions"),
    ({"val_w_collisions": "strong"}, "val_w_collisions"),
    ({"val_w_collisions": 1e300}, "val_w_collisions"),
    ({"validate_top": 9}, "validate_top"),  # more than the population of 8
])
def test_bad_restarts_fail_before_any_work(tmp_path, change, field):
    with pytest.raises(ConfigError, match=field):
        evolve(replace(CONFIG, **change), tmp_path / "out", workers=1, log=None)
    assert not (tmp_path / "out").exists()


def test_resumed_restarts_keep_their_settings(tmp_path):
    evolve(replace(CONFIG, generations=0, restarts=2), tmp_path, workers=1, log=None)
    with pytest.raises(ConfigError, match="keeps the settings"):
        evolve(replace(CONFIG, generations=0, restarts=2, steps=99), tmp_path, workers=1,
               log=None, resume=True)
    with pytest.raises(ConfigError, match="holds another run"):
        evolve(replace(CONFIG, generations=0, restarts=2), tmp_path, workers=1, log=None)
    # nor may a plain run start in a restarted run's folder
    with pytest.raises(ConfigError, match=r"holds another run \(restarts.json\)"):
        evolve(replace(CONFIG, generations=0, restarts=1), tmp_path, workers=1, log=None)
    assert not (tmp_path / "checkpoint.json").exists()


def test_validation_fitness_takes_its_own_collision_weight():
    """Eq. (18) is linear in the collisions: the validation fitness with weight W is the
    training-weight fitness plus (W - w) * collision steps, world by world."""
    config = replace(CONFIG, restarts=1, steps=300)
    genomes = np.random.default_rng(3).integers(0, 2, (6, 350), dtype=np.uint8)
    worlds = load_world_set(config)
    plain = score_validation(SerialBackend(), worlds, config, genomes)
    strict = score_validation(SerialBackend(), worlds, replace(config, val_w_collisions=-40.0),
                              genomes)
    delta = -40.0 - config.weights.collisions
    assert any(p.collisions > 0 for p in plain), "no genome touched a wall: nothing tested"
    for p, s in zip(plain, strict, strict=True):
        assert s.collisions == p.collisions and s.goal_share == p.goal_share
        for pw, sw in zip(p.per_world, s.per_world, strict=True):
            assert sw.evaluation.fitness == pytest.approx(
                pw.evaluation.fitness + delta * pw.evaluation.collisions)


def test_validation_drives_each_world_with_its_seeds_and_length():
    """Every validation episode is the one-robot episode of its world, noise seed and
    validate_steps, driven alone (the Evaluator is the oracle); the first seed of each
    world is the one a one-seed validation uses, so adding seeds only adds episodes."""
    from evolution.evaluator import Evaluator
    from evolution.generation import validation_seed
    from khepsim import SimulationSettings

    config = replace(CONFIG, restarts=1, steps=60, validate_steps=150, validate_seeds=3)
    genomes = np.random.default_rng(3).integers(0, 2, (6, 350), dtype=np.uint8)
    worlds = load_world_set(config)
    many = score_validation(SerialBackend(), worlds, config, genomes)
    one = score_validation(SerialBackend(), worlds, replace(config, validate_seeds=1), genomes)
    assert any(e.evaluation.distance_cm > 0 for p in many for e in p.per_world), "nothing moved"
    for g, m, o in zip(genomes, many, one, strict=True):
        assert len(m.per_world) == 3 * len(worlds.validate)
        assert m.per_world[::3] == o.per_world
        for v, world in enumerate(worlds.validate):
            ev = Evaluator(world, SimulationSettings(steps=150, noise=config.noise),
                           config.validation_weights, config.no_rule)
            for r in range(3):
                seed = validation_seed(config.seed, v, r)
                got = m.per_world[3 * v + r]
                assert got.noise_seed == seed and got.world == world.name
                assert got.to_json() == {"world": world.name, "noise_seed": seed,
                                         **asdict(ev(g[None], [seed])[0])}
        assert m.goal_share == np.mean([p.evaluation.reached_goal for p in m.per_world])


@pytest.mark.parametrize("field, value", [("validate_steps", -1), ("validate_seeds", 0),
                                          ("validate_seeds", 101), ("validate_steps", 1.5)])
def test_bad_validation_lengths_are_refused_by_name(field, value):
    with pytest.raises(ConfigError, match=field):
        replace(CONFIG, **{field: value}).check()


def test_validation_episodes_from_the_command_line(tmp_path):
    """--validate-steps and --validate-seeds reach the run: the final controller's
    validation lists one episode per (world, noise seed), and each restart is compared
    with those episodes."""
    argv = ["--world", CORRIDOR, "--validate", *VALIDATE, "--population", "6",
            "--generations", "1", "--steps", "80", "--validate-steps", "120",
            "--validate-seeds", "2", "--restarts", "2", "--workers", "1", "--quiet",
            "--out", str(tmp_path / "r")]
    assert main(argv) == 0
    best = _best(tmp_path / "r")
    n_worlds = len(load_world_set(CONFIG).validate)
    assert len(best["validation"]["per_world"]) == 2 * n_worlds
    assert best["config"]["validate_steps"] == 120 and best["config"]["validate_seeds"] == 2
    seeds = [e["noise_seed"] for e in best["validation"]["per_world"]]
    assert len(set(seeds)) == len(seeds)


def _one_line(capsys, argv: list[str], *needles: str) -> str:
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, (needle, err)
    return err


SMALL_ARGS = ["--world", CORRIDOR, "--validate", *VALIDATE, "--population", "6",
              "--generations", "1", "--steps", "60", "--restarts", "2", "--workers", "1",
              "--quiet"]


def test_a_restart_folder_of_another_run_is_named_with_what_to_do(tmp_path, capsys):
    out = tmp_path / "r"
    evolve(replace(CONFIG, restarts=1, generations=0, seed=99), out / "restart-0", log=None,
           workers=1)
    # a new restarted run: the folder holds restart-0 but no restarts.json
    _one_line(capsys, [*SMALL_ARGS, "--out", str(out)], "restart-0", "choose another --out",
              "move")
    # a resumed one whose restart-0 holds a run of other settings
    (out / "restarts.json").write_text(json.dumps(
        {"config": replace(CONFIG, restarts=2, generations=0).to_dict()}))
    _one_line(capsys, ["--resume", str(out), "--quiet"], str(out / "restart-0"),
              "seed", "not restart 0", "move")


def test_a_resumed_restarted_run_says_in_which_restart_it_picks_up(tmp_path, capsys):
    config = replace(CONFIG, restarts=2, generations=1)
    with pytest.raises(EvaluationError):  # restart 0 done (4 calls), restart 1 stopped
        evolve(config, tmp_path / "cut", log=None, backend=DiesAtGeneration(4))
    assert main(["--resume", str(tmp_path / "cut"), "--workers", "1", "--quiet"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == (
        f"evolution.run: resuming {tmp_path / 'cut'} at restart 2 of 2, generation 0 of 1")


class _CtrlCAt(DiesAtGeneration):
    def submit_all(self, fn, tasks):
        if self.left == 0:
            raise KeyboardInterrupt
        return super().submit_all(fn, tasks)


def test_ctrl_c_in_a_restarted_run_names_the_restart(tmp_path, monkeypatch, capsys):
    import evolution.parallel

    out = tmp_path / "cut"
    monkeypatch.setattr(evolution.parallel, "make_backend", lambda w, d: _CtrlCAt(6))
    assert main([*SMALL_ARGS, "--out", str(out)]) == 130
    assert capsys.readouterr().err == (
        f"interrupted in restart 2 of 2, generation 1; resume with: python -m evolution.run "
        f"--resume {out}\n")
    monkeypatch.undo()
    assert main(["--resume", str(out), "--quiet"]) == 0


def test_a_restarted_run_refuses_a_world_file_edited_since(tmp_path, capsys):
    import shutil

    world = tmp_path / "corridor.json"
    shutil.copy(CORRIDOR, world)
    config = replace(CONFIG, worlds=(str(world),), restarts=2, generations=1)
    with pytest.raises(EvaluationError):
        evolve(config, tmp_path / "cut", log=None, backend=DiesAtGeneration(2))
    world.write_text(world.read_text().replace('"corridor"', '"edited"', 1))
    _one_line(capsys, ["--resume", str(tmp_path / "cut"), "--quiet"], str(world),
              "changed since the run began", "restarts.json")


def test_every_generations_line_says_where_the_whole_run_stands(tmp_path):
    import io
    import re

    log = io.StringIO()
    evolve(CONFIG, tmp_path / "r", workers=1, log=log)
    lines = [m.groups() for m in re.finditer(r"run: restart (\d) of (\d), ETA +(\d+) s\]",
                                             log.getvalue())]
    # 3 restarts of 3 generations (0-2) each, one line per generation, in order
    assert [(int(k), int(r)) for k, r, _ in lines] == [(k, 3) for k in (1, 2, 3) for _ in "abc"]
    assert int(lines[-1][2]) == 0  # nothing left after the last generation of the last one


def test_a_restarted_run_on_a_dask_cluster_evaluates_every_restart_there(tmp_path,
                                                                        monkeypatch):
    distributed = pytest.importorskip("distributed")
    from evolution.parallel import DaskBackend

    serial = evolve(CONFIG, tmp_path / "serial", workers=1, log=None)
    calls = []
    submit = DaskBackend.submit_all
    monkeypatch.setattr(DaskBackend, "submit_all",
                        lambda self, fn, tasks: calls.append(len(tasks)) or submit(self, fn, tasks))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask = evolve(CONFIG, tmp_path / "dask", dask=cluster.scheduler_address, log=None)
    # 3 restarts x 3 generations, each evaluated and validated, then the final choice
    assert len(calls) == 3 * 3 * 2 + 1
    assert dask.best_genome == serial.best_genome and dask.restart == serial.restart
    for name in ("restarts.csv", "logbook.csv"):
        assert (tmp_path / "dask" / name).read_text() == (tmp_path / "serial" / name).read_text()


def test_a_target_puts_the_restarts_that_meet_it_first():
    from evolution.records import ValidationResult
    from evolution.restarts import restart_key

    scraper = ValidationResult(1.0, 26.4, 3300.0, ())
    clean = ValidationResult(0.94, 5.8, 3500.0, ())
    still = ValidationResult(0.0, 0.0, 12.0, ())  # stands still: clean, and useless
    assert restart_key(scraper) > restart_key(clean) > restart_key(still)  # goals first
    assert restart_key(clean, 0.9, 10.0) > restart_key(scraper, 0.9, 10.0)
    assert restart_key(scraper, 0.9, 30.0) > restart_key(clean, 0.9, 30.0)  # both meet it
    # nobody meets it: goal share first again, never the one that stands still
    assert restart_key(scraper, 0.99, 1.0) > restart_key(still, 0.99, 1.0)
    assert restart_key(ValidationResult(0.81, 15.4, 2800.0, ()), 0.9, 10.0) > \
        restart_key(still, 0.9, 10.0)


def test_a_restarted_run_chooses_by_its_target(tmp_path):
    config = replace(CONFIG, restart_min_goal=0.0, restart_max_collisions=0.0)
    evolve(config, tmp_path / "r", workers=1, log=None)
    table = _best(tmp_path / "r")["restarts"]
    key = [(t["val_collisions"] <= 0.0, t["val_goal"], -t["val_collisions"], t["val_fitness"])
           for t in table]
    assert [t["chosen"] for t in table] == [j == key.index(max(key)) for j in range(len(key))]
