"""Runs that are killed, resumed or given bad input: nothing lost, nothing forgotten."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest
from support import DiesAtGeneration, interrupted

from evolution import ConfigError, RunConfig, evolve
from evolution.cli import main
from evolution.parallel import evaluate_task

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = str(ROOT / "worlds" / "corridor.json")
SMALL = RunConfig(worlds=(CORRIDOR,), population=6, generations=3, steps=120, seed=4)
ARGS = ["--world", CORRIDOR, "--population", "6", "--generations", "3", "--steps", "120",
        "--seed", "4", "--workers", "1", "--quiet"]


def _interrupted(out: Path, generations_done: int, config: RunConfig = SMALL) -> None:
    interrupted(config, out, generations_done)


def test_resume_continues_the_run_as_it_was_started(tmp_path):
    whole = evolve(SMALL, tmp_path / "whole", workers=1, log=None)
    _interrupted(tmp_path / "cut", 2)
    assert main(["--resume", str(tmp_path / "cut"), "--workers", "1", "--quiet"]) == 0
    ckpt = json.loads((tmp_path / "cut" / "checkpoint.json").read_text())
    assert ckpt["generation"] == SMALL.generations  # not the parser's default of 100
    assert ((tmp_path / "cut" / "logbook.csv").read_text()
            == (tmp_path / "whole" / "logbook.csv").read_text())
    assert json.loads((tmp_path / "cut" / "best.json").read_text())["genome"] == \
        whole.best_genome


@pytest.mark.parametrize("option, value", [
    ("--population", "7"), ("--steps", "99"), ("--seed", "5"), ("--world", CORRIDOR),
    ("--w-collisions", "-3"), ("--mutation", "per-individual"), ("--suite", "train"),
    ("--crossover", "uniform"), ("--cx-indpb", "0.3"), ("--selection", "best"),
    ("--objectives", "rules"), ("--hall-of-fame", "2"),
])
def test_resume_refuses_options_that_would_change_the_run(tmp_path, capsys, option, value):
    _interrupted(tmp_path / "cut", 1)
    code = main(["--resume", str(tmp_path / "cut"), option, value, "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and option in err and "resumed run keeps" in err
    assert len(err.strip().splitlines()) == 1


def test_resume_extends_the_run_when_asked_and_says_so(tmp_path, capsys):
    _interrupted(tmp_path / "cut", 1)
    assert main(["--resume", str(tmp_path / "cut"), "--generations", "4", "--workers", "1"]) == 0
    assert "generations 3 -> 4 (the run is extended)" in capsys.readouterr().out
    assert json.loads((tmp_path / "cut" / "checkpoint.json").read_text())["generation"] == 4
    with pytest.raises(ConfigError, match="already has 4 generations"):
        evolve(replace(SMALL, generations=2), tmp_path / "cut", resume=True, log=None)
    with pytest.raises(ConfigError, match="population was 6"):
        evolve(replace(SMALL, population=8), tmp_path / "cut", resume=True, log=None)


def test_every_file_is_restored_from_the_checkpoint(tmp_path):
    evolve(SMALL, tmp_path / "whole", workers=1, log=None)
    cut = tmp_path / "cut"
    _interrupted(cut, 2)
    # As if killed after the checkpoint's rename but before the logbook's: one row short,
    # and a write's temporary file left behind.
    lines = (cut / "logbook.csv").read_text().splitlines()
    (cut / "logbook.csv").write_text("\n".join(lines[:-1]) + "\n")
    stale = cut / ".logbook.csv.ab12_xyz.tmp.csv"
    stale.write_text("half a file")
    (cut / "best.json").unlink(missing_ok=True)
    assert main(["--resume", str(cut), "--generations", "1", "--workers", "1", "--quiet"]) == 0
    expected = "\n".join((tmp_path / "whole" / "logbook.csv").read_text().splitlines()[:3])
    assert (cut / "logbook.csv").read_text() == expected + "\n"
    assert not stale.exists()
    for name in ("best.json", "best.rules", "fitness.png", "trajectory.png"):
        assert (cut / name).stat().st_size > 0, name


def _children(pid: int) -> list[int]:
    kids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                kids.append(int(entry.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _long_run_with_two_workers(out: Path) -> subprocess.Popen:
    """A run in its own process, long enough to be killed while its 2 workers evaluate."""
    return subprocess.Popen(
        [sys.executable, "-m", "evolution.run", "--world", CORRIDOR, "--population", "40",
         "--generations", "50", "--steps", "400", "--workers", "2", "--out", str(out),
         "--quiet"], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the workers")
def test_workers_exit_when_the_run_is_killed(tmp_path):
    out = tmp_path / "run"
    proc = _long_run_with_two_workers(out)
    deadline = time.time() + 120
    workers: list[int] = []
    while time.time() < deadline and len(workers) < 2:
        workers = [k for k in _children(proc.pid) if _alive(k)]
        time.sleep(0.1)
    assert len(workers) >= 2, "the run never started its workers"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 15
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    left = [w for w in workers if _alive(w)]
    for w in left:
        os.kill(w, signal.SIGKILL)
    assert not left, f"workers {left} outlived the run"


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the workers")
def test_workers_of_a_killed_run_do_not_hold_its_folder(tmp_path):
    """The run's lock is its own: forked workers that outlive a SIGKILL by a moment do
    not keep the folder locked (an flock lasts while any process holds it)."""
    from evolution.runfolder import claim

    out = tmp_path / "run"
    proc = _long_run_with_two_workers(out)
    deadline = time.time() + 120
    workers: list[int] = []
    while time.time() < deadline and not ((out / "checkpoint.json").exists()
                                          and len(workers) >= 2):
        workers = [k for k in _children(proc.pid) if _alive(k)]
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    alive = [w for w in workers if _alive(w)]
    with claim(out, resume=True):  # at once, while the workers may still be alive
        pass
    assert alive, "the workers were gone before the folder was claimed: nothing tested"


def _clean_error(capsys, argv: list[str], *needles: str) -> str:
    t = time.perf_counter()
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert time.perf_counter() - t < 20
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, (needle, err)
    return err


def test_bad_output_folders(tmp_path, capsys):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    _clean_error(capsys, [*ARGS, "--out", str(a_file)], "out", str(a_file), "is a regular file")
    _clean_error(capsys, [*ARGS, "--out", str(a_file / "sub")], "out", "cannot create")
    _clean_error(capsys, ["--resume", str(a_file)], "resume", str(a_file), "is a regular file")
    _clean_error(capsys, ["--resume", str(tmp_path / "none")], "no checkpoint")


@pytest.mark.parametrize("content, needle", [
    ("null", "expected a JSON object"),
    ("[]", "expected a JSON object"),
    ('{"format": "khepsim-evolution-checkpoint/2"}', "missing field"),
    ("[" * 50_000, "nested too deep"),
    ("{", "not a checkpoint"),
    ('{"generation": 1' + "0" * 5000 + "}", "not a checkpoint"),  # too long for int()
])
def test_broken_checkpoints(tmp_path, capsys, content, needle):
    (tmp_path / "checkpoint.json").write_text(content)
    _clean_error(capsys, ["--resume", str(tmp_path)], str(tmp_path / "checkpoint.json"), needle)


@pytest.mark.parametrize("content, needle", [
    ("[" * 50_000, "nested too deep"),
    ("{", "expected the JSON a restarted run writes"),
    ('{"config": 1' + "0" * 5000 + "}", "expected the JSON a restarted run writes"),
    (b"\xff{", "expected the JSON a restarted run writes"),
    ("[]", "expected an object with 'config'"),
])
def test_broken_restarts_files(tmp_path, capsys, content, needle):
    path = tmp_path / "restarts.json"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    _clean_error(capsys, ["--resume", str(tmp_path), "--generations", "3"], str(path), needle)


def test_checkpoint_fields_of_the_wrong_kind(tmp_path, capsys):
    evolve(replace(SMALL, generations=0), tmp_path / "r", workers=1, log=None)
    path = tmp_path / "r" / "checkpoint.json"
    good = json.loads(path.read_text())
    for field, value, needle in [("generation", "1", "generation"),
                                 ("population", [1, 2], "population"),
                                 ("random_state", [3, [1, 2], None], "random_state"),
                                 ("config", {"population": "many"}, "population"),
                                 ("best", {}, "best")]:
        path.write_text(json.dumps({**good, field: value}))
        _clean_error(capsys, ["--resume", str(path.parent)], str(path), needle)


@pytest.mark.parametrize("restarts", [1, 2])
def test_a_saved_world_that_no_longer_loads_names_the_saved_settings(tmp_path, capsys,
                                                                     restarts):
    """A world of the saved settings that is gone (or a relative path resumed from
    another folder) is an error that names the file the settings were read from."""
    config = replace(SMALL, generations=0, restarts=restarts,
                     validate=("seeds=600-600,cols=3-3,rows=2-2,cell=150-150",),
                     select_by="validation")
    evolve(config, tmp_path / "r", workers=1, log=None)
    path = tmp_path / "r" / ("checkpoint.json" if restarts == 1 else "restarts.json")
    saved = json.loads(path.read_text())
    saved["config"]["worlds"] = ["gone/corridor.json"]
    path.write_text(json.dumps(saved))
    _clean_error(capsys, ["--resume", str(path.parent)], str(path), "config.worlds",
                 "gone/corridor.json")


@pytest.mark.parametrize("extra, needle", [
    (["--seed", "-1"], "seed"),
    (["--w-collisions", "nan"], "collisions"),
    (["--w-rules", "inf"], "rules"),
    (["--population", str(10**9)], "population"),
    (["--generations", "-2"], "generations"),
    (["--workers", "0"], "--workers"),
    (["--jitter-mm", "nan"], "jitter_mm"),
    (["--worlds-per-generation", "-1"], "worlds_per_generation"),
    (["--suite", "seeds=0-3,cols=x"], "cols"),
    (["--world", "no/such.json"], "no/such.json"),
    (["--select-by", "validation"], "select_by"),
    (["--validate", CORRIDOR], "held out"),
    (["--fix-rules", "no-such.rules"], "--fix-rules"),
])
def test_bad_settings_are_one_clear_line(tmp_path, capsys, extra, needle):
    _clean_error(capsys, [*ARGS, "--out", str(tmp_path / "o"), *extra], needle)
    assert not (tmp_path / "o" / "checkpoint.json").exists()


def test_unreachable_dask_scheduler_fails_fast(tmp_path, capsys):
    pytest.importorskip("distributed")
    _clean_error(capsys, [*ARGS, "--out", str(tmp_path / "o"), "--dask", "tcp://127.0.0.1:9"],
                 "--dask", "no Dask scheduler")


def test_fixed_rules_evolve_only_the_membership_functions(tmp_path):
    from controllers import decode_genome, load_rulebase
    from evolution.ga import rule_bits

    fixed = rule_bits(load_rulebase("table2"))
    config = replace(SMALL, fix_rules=fixed, generations=2)
    one = evolve(config, tmp_path / "a", workers=1, log=None)
    two = evolve(config, tmp_path / "b", workers=2, log=None)
    assert one.best_genome == two.best_genome
    assert one.best_genome[60:] == fixed
    assert decode_genome(one.best_genome).rules == load_rulebase("table2").rules
    ckpt = json.loads((tmp_path / "a" / "checkpoint.json").read_text())
    assert {len(b) for b in ckpt["population"]} == {60}
    assert len({b for b in ckpt["population"]}) > 1  # the membership functions do evolve
    # the command line takes a rule-set file and records the bits
    assert main([*ARGS, "--fix-rules", "table2", "--generations", "0",
                 "--out", str(tmp_path / "c")]) == 0
    best = json.loads((tmp_path / "c" / "best.json").read_text())
    assert best["config"]["fix_rules"] == fixed and best["genome"][60:] == fixed


def test_evaluate_task_takes_a_start_pose():
    import numpy as np

    from evolution.parallel import EvalTask
    from khepsim import SimulationSettings, load_world

    world = load_world(CORRIDOR)
    genomes = np.random.default_rng(1).integers(0, 2, (20, 350), dtype=np.uint8)
    s = world.start

    def drive(start):
        return evaluate_task(EvalTask(world, SimulationSettings(steps=80, noise=False),
                                      SMALL.weights, genomes, (0,) * 20, "zero", start))

    assert drive(None) == drive((s.x_mm, s.y_mm, s.heading_deg))
    assert drive((s.x_mm, s.y_mm, s.heading_deg + 90)) != drive(None)


# ------------------------------------------- what a long run says, and how it stops
def test_a_resumed_run_says_where_it_picks_up(tmp_path, capsys):
    _interrupted(tmp_path / "cut", 2)
    assert main(["--resume", str(tmp_path / "cut"), "--workers", "1", "--quiet"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == (
        f"evolution.run: resuming {tmp_path / 'cut'} at generation 2 of 3")
    assert main(["--resume", str(tmp_path / "cut"), "--workers", "1", "--quiet"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == (
        f"evolution.run: resuming {tmp_path / 'cut'} after generation 3 of 3 (complete); "
        f"rewriting its files")


class _CtrlCAt(DiesAtGeneration):
    """Evaluates normally for ``calls`` generations, then is interrupted as by Ctrl-C."""

    def submit_all(self, fn, tasks):
        if self.left == 0:
            raise KeyboardInterrupt
        return super().submit_all(fn, tasks)


def test_ctrl_c_is_one_line_that_says_how_to_resume(tmp_path, monkeypatch, capsys):
    import evolution.parallel

    whole = evolve(SMALL, tmp_path / "whole", workers=1, log=None)
    cut = tmp_path / "cut"
    monkeypatch.setattr(evolution.parallel, "make_backend", lambda w, d: _CtrlCAt(2))
    assert main([*ARGS, "--out", str(cut)]) == 130
    err = capsys.readouterr().err
    assert err == (f"interrupted in generation 2; resume with: python -m evolution.run "
                   f"--resume {cut}\n")
    assert json.loads((cut / "checkpoint.json").read_text())["generation"] == 1
    assert not [p for p in cut.iterdir() if ".tmp" in p.name]
    monkeypatch.undo()
    assert main(["--resume", str(cut), "--workers", "1", "--quiet"]) == 0
    assert json.loads((cut / "best.json").read_text())["genome"] == whole.best_genome


def test_the_library_call_ends_in_a_run_interrupted(tmp_path):
    from evolution.progress import RunInterrupted

    with pytest.raises(KeyboardInterrupt) as stop:
        evolve(SMALL, tmp_path / "cut", log=None, backend=_CtrlCAt(1))
    assert isinstance(stop.value, RunInterrupted)
    assert stop.value.where.out == tmp_path / "cut" and stop.value.where.generation == 1


def _as_from_a_terminal() -> None:
    """In the run's process before it starts: SIGINT and SIGTERM as a command typed at a
    terminal has them. Tests started as a background job (``cmd &`` in a script) inherit
    SIGINT ignored, and a Python started so keeps ignoring it: Ctrl-C would not reach it
    (seen: a fresh-clone CI run under nohup, SigIgn 0x1001007)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the workers")
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_workers_and_all_in_one_line(tmp_path, sig, code):
    """Ctrl-C (SIGINT to the whole process group) or SIGTERM to the run: one line, exit
    status 128 + signal, no worker left, the checkpoint whole."""
    out = tmp_path / "run"
    proc = subprocess.Popen(
        # far more generations than the signal waits for: a quiet machine ran all of 50
        # (about 2 s) before it came, and the run ended 0
        [sys.executable, "-m", "evolution.run", "--world", CORRIDOR, "--population", "40",
         "--generations", "5000", "--steps", "400", "--workers", "2", "--out", str(out),
         "--quiet"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True, preexec_fn=_as_from_a_terminal)
    deadline = time.time() + 120
    workers: list[int] = []
    while time.time() < deadline and not ((out / "checkpoint.json").exists()
                                          and len(workers) >= 2):
        workers = [k for k in _children(proc.pid) if _alive(k)]
        time.sleep(0.05)
    assert len(workers) >= 2, "the run never started its workers"
    # how the run's main thread treats signals (hex masks): a signal it ignores or
    # blocks, inherited from whoever started the tests, would never stop it
    masks = [line for line in Path(f"/proc/{proc.pid}/status").read_text().splitlines()
             if line.startswith(("SigBlk", "SigIgn", "SigCgt"))]
    if sig == signal.SIGINT:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f"the run did not stop; its signal masks then: {masks}")
    assert proc.returncode == code, (err, masks)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted in generation "), err
    assert lines[0].endswith(f"; resume with: python -m evolution.run --resume {out}")
    assert not [w for w in workers if _alive(w)]
    generation = int(lines[0].split()[3].rstrip(";"))
    assert json.loads((out / "checkpoint.json").read_text())["generation"] == generation - 1


@pytest.mark.parametrize("failing_write", [3, 4])  # generation 1's checkpoint, its logbook
def test_a_full_disk_is_one_line_and_the_checkpoint_survives(tmp_path, monkeypatch, capsys,
                                                              failing_write):
    whole = evolve(SMALL, tmp_path / "whole", workers=1, log=None)
    real_fsync, calls = os.fsync, []

    def fsync(fd):  # every atomic text write ends in one fsync
        calls.append(fd)
        if len(calls) == failing_write:
            raise OSError(28, "No space left on device")
        real_fsync(fd)

    cut = tmp_path / "cut"
    monkeypatch.setattr(os, "fsync", fsync)
    code = main([*ARGS, "--out", str(cut)])
    monkeypatch.undo()
    err = capsys.readouterr().err
    name = "checkpoint.json" if failing_write == 3 else "logbook.csv"
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert f"cannot write {cut / name}: No space left on device" in err
    assert f"resume with --resume {cut}" in err
    assert json.loads((cut / "checkpoint.json").read_text())["generation"] == (
        0 if failing_write == 3 else 1)
    assert not [p for p in cut.iterdir() if ".tmp" in p.name]
    assert main(["--resume", str(cut), "--workers", "1", "--quiet"]) == 0
    assert (cut / "logbook.csv").read_text() == (tmp_path / "whole" / "logbook.csv").read_text()
    assert json.loads((cut / "best.json").read_text())["genome"] == whole.best_genome


def test_the_eta_leaves_out_the_first_generation(monkeypatch):
    from evolution import progress

    now = [0.0]
    monkeypatch.setattr(progress.time, "perf_counter", lambda: now[0])
    eta = progress.Eta()
    for t in (10.0, 11.0, 12.0):  # generation 0 pays 10 s to compile; then 1 s each
        now[0] = t
        eta.generation_done()
    assert eta.seconds_left(10) == pytest.approx(10.0)  # 1 s a generation, not 4


def test_a_checkpoint_reads_into_typed_records_and_writes_back_the_same_json(tmp_path):
    """The checkpoint's records are typed (`records.IndividualRecord`, its episodes and
    validation) and ``to_json`` writes exactly the document that was read, also a
    version-1 record's ``noise_seed`` (the format is pinned by old checkpoints)."""
    from controllers.fitness import Evaluation
    from evolution import Checkpoint, IndividualRecord, ValidationResult
    from evolution.records import Episode

    validate = ("seeds=600-601,cols=3-3,rows=2-2,cell=150-150",)
    evolve(RunConfig(worlds=(CORRIDOR,), validate=validate, validate_top=2, population=4,
                     generations=1, steps=40, hall_of_fame=2), tmp_path / "r", workers=1,
           log=None)
    text = (tmp_path / "r" / "checkpoint.json").read_text()
    ckpt = Checkpoint.load(tmp_path / "r")
    assert isinstance(ckpt.best, IndividualRecord) and ckpt.best.index is not None
    assert isinstance(ckpt.best.episodes[0], Episode)
    assert isinstance(ckpt.best.episodes[0].evaluation, Evaluation)
    assert isinstance(ckpt.best_validation.validation, ValidationResult)
    assert all(isinstance(r, IndividualRecord) for r in ckpt.hall_of_fame)
    assert all(isinstance(e, Evaluation) for e in ckpt.evaluations)
    assert json.dumps(ckpt.to_json()) == text
    old = json.loads(text)["best"]
    old["noise_seed"] = old.pop("episodes")[0]["noise_seed"]
    record = IndividualRecord.from_json(old)
    assert record.episodes == () and record.to_json() == old
