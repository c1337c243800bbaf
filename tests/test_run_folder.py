"""A run's folder (`evolution.runfolder`): a fresh one by default, held by one run at a
time, never another run's or a user's files overwritten or removed, and its worlds and
checkpoint read as they were written."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
from support import ROOT, DiesAtGeneration, interrupted

from evolution import ConfigError, EvaluationError, RunConfig, evolve
from evolution import runfolder as rf
from evolution.cli import main
from evolution.runfolder import LOCK_FILE, RUN_FILES, claim
from khepsim.atomic import atomic_path, temporary_pattern

CORRIDOR = str(ROOT / "worlds" / "corridor.json")
CORNER = str(ROOT / "worlds" / "corner.json")
SMALL = RunConfig(worlds=(CORRIDOR,), population=4, generations=2, steps=40, seed=3)
ARGS = ["--world", CORRIDOR, "--population", "4", "--generations", "2", "--steps", "40",
        "--seed", "3", "--workers", "1", "--quiet"]


def _one_error_line(capsys, argv: list[str], *needles: str) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


# ------------------------------------------------------------------ the default folder
def test_runs_without_out_each_get_a_new_folder_named_first(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(rf.time, "strftime", lambda fmt: "run-20261221-161502")
    assert main(ARGS) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == ("evolution.run: writing to runs/run-20261221-161502 (resume with "
                     "--resume runs/run-20261221-161502)")
    assert main(ARGS) == 0  # the same second: the next free name
    assert capsys.readouterr().out.splitlines()[0].startswith(
        "evolution.run: writing to runs/run-20261221-161502-2 ")
    result = evolve(SMALL, log=None, workers=1)  # the library call too
    assert result.out == Path("runs/run-20261221-161502-3")
    for name in ("run-20261221-161502", "run-20261221-161502-2", "run-20261221-161502-3"):
        assert (tmp_path / "runs" / name / "checkpoint.json").is_file()


@pytest.mark.parametrize("out, needle", [("", "empty string"), ("a\0b", "NUL"),
                                         ("/dev/null", "character device")])
def test_out_names_that_are_no_folder_are_one_line(tmp_path, monkeypatch, capsys, out, needle):
    monkeypatch.chdir(tmp_path)
    _one_error_line(capsys, [*ARGS, "--out", out], "--out", needle)
    assert list(tmp_path.iterdir()) == []  # nothing written into the current folder
    with pytest.raises(ConfigError, match="out"):
        evolve(SMALL, out, log=None)


# ------------------------------------------------------------------------ the lock
_HOLD = """
import sys
from pathlib import Path
from evolution.runfolder import claim
with claim(Path(sys.argv[1]), sys.argv[2] == "resume"):
    print("held", flush=True)
    sys.stdin.read()
"""


def _holder(folder: Path, how: str) -> subprocess.Popen:
    """Another process that holds ``folder`` as a run would, until its stdin closes."""
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, str(folder), how], cwd=ROOT,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "held\n"
    return proc


def test_a_folder_is_held_by_one_run_at_a_time(tmp_path, capsys):
    out = tmp_path / "run"
    evolve(replace(SMALL, generations=0), out, log=None, workers=1)
    holder = _holder(out, "resume")
    try:
        line = _one_error_line(capsys, ["--resume", str(out), "--quiet"], "--resume", str(out),
                               "in use by another run", f"process {holder.pid}")
        assert "--out" not in line  # a resume has no other folder to choose
        _one_error_line(capsys, [*ARGS, "--out", str(out)], "--out", "in use by another run")
        # nor may a run start inside it (a restarted run's restart-k folders)
        _one_error_line(capsys, [*ARGS, "--out", str(out / "restart-0")], "inside", str(out))
        assert not (out / "restart-0").exists()
    finally:
        holder.stdin.close()
        holder.wait()
    assert main(["--resume", str(out), "--quiet"]) == 0  # released when the run ends


def test_a_killed_runs_lock_file_does_not_block_its_resume(tmp_path):
    out = tmp_path / "run"
    holder = _holder(out, "new")
    with pytest.raises(ConfigError, match="in use"):
        with claim(out, resume=False):
            pass
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    assert (out / LOCK_FILE).exists()  # left behind, but the kernel released its lock
    with claim(out, resume=True) as folder:
        assert folder == out
        with pytest.raises(ConfigError, match="in use"):  # held: even by this process
            with claim(out, resume=True):
                pass


def test_a_restarted_runs_folders_are_covered_by_its_lock(tmp_path):
    with claim(tmp_path / "run", resume=False) as top:
        with claim(top / "restart-0", resume=False) as sub:  # no second lock file
            assert not (sub / LOCK_FILE).exists()


# ------------------------------------------------------------- what is in the folder
def test_resume_removes_only_the_runs_own_temporaries(tmp_path):
    cut = tmp_path / "cut"
    interrupted(SMALL, cut, 2)
    ours = [".checkpoint.json.abcd_123.tmp.json", ".fitness.png.a1b2c3d4.tmp.png",
            ".restarts.csv.zzzzzzzz.tmp.csv"]
    theirs = [".notes.20261220.tmp", ".my.json.abcdefgh.tmp.json", "notes.txt",
              ".best.json.ABCDEFGH.tmp.json", ".checkpoint.json.abcdefgh.tmp"]
    for name in ours + theirs:
        (cut / name).write_text("x")
    assert main(["--resume", str(cut), "--workers", "1", "--quiet"]) == 0
    assert not any((cut / n).exists() for n in ours)
    assert all((cut / n).read_text() == "x" for n in theirs)


@pytest.mark.parametrize("name", RUN_FILES)
def test_the_temporary_names_removed_are_those_atomic_writes_make(tmp_path, name):
    with atomic_path(tmp_path / name) as tmp:
        assert temporary_pattern(name).fullmatch(tmp.name), tmp.name
        tmp.write_text("x")
    assert [p.name for p in tmp_path.iterdir()] == [name]


@pytest.mark.parametrize("files, needle", [
    (["best.json", "logbook.csv"], "holds the files of another run (best.json)"),
    (["trajectory.png"], "holds the files of another run"),
    (["notes.txt"], "is not empty (it holds notes.txt)"),
    (["restart-0/checkpoint.json"], "holds restart-0"),
    (["checkpoint.json"], "--resume"),
])
def test_a_new_run_refuses_a_folder_that_holds_anything(tmp_path, capsys, files, needle):
    out = tmp_path / "out"
    for name in files:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text("mine")
    _one_error_line(capsys, [*ARGS, "--out", str(out)], "--out", str(out), needle)
    assert all((out / name).read_text() == "mine" for name in files)
    # refused before anything is made in it: no lock file in a folder of someone else's
    assert sorted(p.name for p in out.iterdir()) == sorted({n.split("/")[0] for n in files})


def test_a_new_run_takes_an_empty_folder_or_one_a_failed_start_left(tmp_path):
    (tmp_path / "empty").mkdir()
    evolve(SMALL, tmp_path / "empty", log=None, workers=1)
    (tmp_path / "left").mkdir()
    (tmp_path / "left" / LOCK_FILE).write_text("")
    (tmp_path / "left" / ".checkpoint.json.abcdefgh.tmp.json").write_text("half")
    evolve(SMALL, tmp_path / "left", log=None, workers=1)


def test_the_run_files_are_all_a_run_writes(tmp_path):
    """`RUN_FILES` names every file a run writes (their temporaries are removed by name)."""
    evolve(replace(SMALL, objectives=("checkpoints", "rules"), selection="nsga2",
                   hall_of_fame=2, generations=0), tmp_path / "a", log=None, workers=1)
    evolve(replace(SMALL, validate=("seeds=600-600,cols=3-3,rows=2-2,cell=150-150",),
                   restarts=2, generations=0), tmp_path / "b", log=None, workers=1)
    for folder in (tmp_path / "a", tmp_path / "b", tmp_path / "b" / "restart-0"):
        names = {p.name for p in folder.iterdir()} - {LOCK_FILE, "restart-0", "restart-1"}
        assert names <= set(RUN_FILES), names - set(RUN_FILES)


# ------------------------------------------------------------------- its world files
@pytest.mark.parametrize("setting", ["worlds", "validate"])
def test_resume_refuses_a_world_file_edited_since_the_run_began(tmp_path, capsys, setting):
    world = tmp_path / "world.json"
    shutil.copy(CORRIDOR if setting == "worlds" else CORNER, world)
    config = (replace(SMALL, worlds=(str(world),)) if setting == "worlds"
              else replace(SMALL, validate=(str(world),)))
    cut = tmp_path / "cut"
    with pytest.raises(EvaluationError):  # stopped in generation 1 (validation: 2 calls each)
        evolve(config, cut, log=None, backend=DiesAtGeneration(1 if setting == "worlds" else 2))
    assert json.loads((cut / "checkpoint.json").read_text())["generation"] == 0
    original = world.read_text()
    data = json.loads(original)
    data["name"] = "edited"
    world.write_text(json.dumps(data))
    _one_error_line(capsys, ["--resume", str(cut), "--quiet"], str(world),
                    "changed since the run began", str(cut / "checkpoint.json"), "restore it")
    world.write_text(original)
    assert main(["--resume", str(cut), "--workers", "1", "--quiet"]) == 0


def test_a_checkpoint_without_world_hashes_still_resumes(tmp_path):
    cut = tmp_path / "cut"
    interrupted(SMALL, cut, 2)
    path = cut / "checkpoint.json"
    data = json.loads(path.read_text())
    assert [e["file"] for e in data["world_files"]["worlds"]] == [CORRIDOR]
    del data["world_files"]
    path.write_text(json.dumps(data))
    assert main(["--resume", str(cut), "--workers", "1", "--quiet"]) == 0
    assert json.loads(path.read_text())["world_files"]["worlds"][0]["file"] == CORRIDOR


# ------------------------------------------------------------ the checkpoint, strictly
def _first_fitness(text: str, value: str) -> str:
    at = text.index('"fitness": ') + len('"fitness": ')
    end = min(text.index(c, at) for c in ",}" if c in text[at:])
    return text[:at] + value + text[end:]


@pytest.mark.parametrize("damage, needle", [
    (lambda t: _first_fitness(t, "NaN"), "expected a finite number, got NaN"),
    (lambda t: _first_fitness(t, "-Infinity"), "got -Infinity"),
    (lambda t: _first_fitness(t, "1e999"), "got 1e999"),
    (lambda t: "{" + '"generation": 0, ' + t[1:], "generation: given twice"),
])
def test_a_checkpoint_with_nan_or_a_key_twice_is_refused(tmp_path, capsys, damage, needle):
    cut = tmp_path / "cut"
    interrupted(SMALL, cut, 2)
    path = cut / "checkpoint.json"
    path.write_text(damage(path.read_text()))
    line = _one_error_line(capsys, ["--resume", str(cut), "--quiet"], str(path), needle)
    assert "fitness" in line or "generation" in line


def test_a_restarts_file_with_a_key_twice_is_refused(tmp_path, capsys):
    config = replace(SMALL, validate=("seeds=600-600,cols=3-3,rows=2-2,cell=150-150",),
                     restarts=2, generations=0)
    evolve(config, tmp_path / "r", log=None, workers=1)
    path = tmp_path / "r" / "restarts.json"
    text = path.read_text()
    path.write_text("{" + '"config": {"seed": 1}, ' + text[1:])
    _one_error_line(capsys, ["--resume", str(path.parent), "--quiet"], str(path),
                    "config: given twice")
    path.write_text(text.replace('"val_w_collisions": null', '"val_w_collisions": NaN'))
    _one_error_line(capsys, ["--resume", str(path.parent), "--quiet"], str(path),
                    "config.val_w_collisions: expected a finite number, got NaN")


def test_the_world_hash_record_is_checked_like_every_field(tmp_path, capsys):
    cut = tmp_path / "cut"
    interrupted(SMALL, cut, 2)
    path = cut / "checkpoint.json"
    data = json.loads(path.read_text())
    data["world_files"]["worlds"][0]["sha256"] = "not a hash"
    path.write_text(json.dumps(data))
    _one_error_line(capsys, ["--resume", str(cut), "--quiet"], str(path),
                    "world_files.worlds[0]")


def test_a_lock_file_that_is_a_symlink_is_not_followed(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    os.symlink(tmp_path / "elsewhere", out / LOCK_FILE)
    _one_error_line(capsys, [*ARGS, "--out", str(out)], "--out", "cannot lock")
    assert not (tmp_path / "elsewhere").exists()


@pytest.mark.parametrize("name", ["checkpoint.json", "restarts.json"])
def test_a_run_file_that_is_a_fifo_is_refused_not_read(tmp_path, capsys, name):
    os.mkfifo(tmp_path / name)  # reading it would wait for a writer forever
    _one_error_line(capsys, ["--resume", str(tmp_path), "--quiet"], str(tmp_path / name))


@pytest.mark.parametrize("explicit", [True, False])
def test_a_run_that_fails_before_its_first_checkpoint_points_nowhere(
        tmp_path, monkeypatch, capsys, explicit):
    """An unreachable Dask scheduler: one line, no resume hint for a checkpoint that
    was never written, and no empty folder holding only a lock file left behind."""
    import evolution.parallel as parallel

    def unreachable(address):
        raise EvaluationError(f"--dask {address}: no Dask scheduler answered within 10 s")

    monkeypatch.setattr(parallel, "DaskBackend", unreachable)
    monkeypatch.chdir(tmp_path)
    out = ["--out", str(tmp_path / "run")] if explicit else []
    code = main(["--world", CORRIDOR, "--population", "4", "--generations", "1",
                 "--steps", "20", "--dask", "tcp://127.0.0.1:1", *out])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "no Dask scheduler" in err[0] and "--resume" not in err[0]
    assert not (tmp_path / "run").exists() and not list(tmp_path.glob("runs/run-*"))
