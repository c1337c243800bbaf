"""`python -m khepsim.run`: any kind of controller, a PNG, and clean errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from controllers import random_genome
from controllers.genome import genome_to_str
from khepsim.run import main

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = str(ROOT / "worlds" / "corridor.json")


def test_braitenberg_run_writes_a_png(tmp_path, capsys):
    out = tmp_path / "run.png"
    assert main(["--world", CORRIDOR, "--steps", "300", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "checkpoints" in capsys.readouterr().out


@pytest.mark.parametrize("kind", ["rules", "genome-json", "genome-text", "name", "module"])
def test_every_kind_of_controller_is_accepted(tmp_path, kind):
    if kind == "rules":
        spec = str(ROOT / "controllers" / "rulesets" / "wall_follower.rules")
    elif kind == "genome-json":
        spec = str(tmp_path / "g.json")
        Path(spec).write_text(json.dumps({"genome": genome_to_str(random_genome(3))}))
    elif kind == "genome-text":
        spec = str(tmp_path / "g.txt")
        Path(spec).write_text(genome_to_str(random_genome(4)))
    elif kind == "name":
        spec = "table2"
    else:
        spec = "khepsim.braitenberg:Braitenberg"
    out = tmp_path / "run.png"
    assert main(["--world", CORRIDOR, "--controller", spec, "--steps", "50",
                 "--out", str(out)]) == 0
    assert out.stat().st_size > 0


@pytest.mark.parametrize("args, needle", [
    (["--world", "missing.json"], "missing.json"),
    (["--world", CORRIDOR, "--controller", "no/such.rules"], "no/such.rules"),
    (["--world", CORRIDOR, "--controller", "nosuchmodule:thing"], "nosuchmodule"),
    (["--world", CORRIDOR, "--steps", "0"], "--steps"),
])
def test_bad_input_is_one_line_and_exit_2(args, needle, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "khepsim.run", *args,
                           "--out", str(tmp_path / "x.png")],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_bad_rule_file_names_line_and_column(tmp_path):
    bad = tmp_path / "bad.rules"
    bad.write_text("input d4: partition 300 600\noutput v0, v1: partition -3 3\n"
                   "IF d4 is VF THEN v0 is FAST and v1 is F\n")
    proc = subprocess.run([sys.executable, "-m", "khepsim.run", "--world", CORRIDOR,
                           "--controller", str(bad), "--out", str(tmp_path / "x.png")],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "bad.rules:3:" in proc.stderr and "FAST" in proc.stderr
