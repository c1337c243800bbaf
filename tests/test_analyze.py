"""The analysis command line end to end on small worlds and short runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from controllers import encode_genome, load_rulebase
from controllers.analyze import main
from controllers.genome import genome_to_str

WORLDS = Path(__file__).resolve().parents[1] / "worlds"
CORNER = str(WORLDS / "corner.json")

HAND_RULES = """\
# a two-rule cruiser for the test
input d2, d3: VF 0 0 300; F 0 300 600; C 300 600 1023; VC 600 1023 1023
output v0, v1: BH -10 -10 -5; B -10 -5 0; F 0 5 10; FH 5 10 10
IF d2 is VF and d3 is VF THEN v0 is FH and v1 is FH
IF d2 is C THEN v0 is BH and v1 is FH
"""


def analyze(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_table2_on_the_corner_world(tmp_path, capsys):
    out = tmp_path / "a"
    code, stdout, err = analyze(capsys, "--world", CORNER, "--controller", "table2", "--out",
                                str(out), "--steps", "300", "--seeds", "2")
    assert code == 0, err
    assert "report.md" in stdout
    for name in ("run.png", "states.png", "states.dot", "states.json", "substates.png",
                 "substates.dot", "substates.json", "segments.json", "knockout.md",
                 "knockout.json", "report.md"):
        assert (out / name).stat().st_size > 0, name
    states = json.loads((out / "states.json").read_text())
    report = (out / "report.md").read_text()
    # the shipped names were picked up, and the report talks about the states found
    assert "table2_states.json" in report
    for s in states["states"][:3]:
        assert s["label"] in report
    assert {"Corridor Passing", "Wall Following"} & {s["label"] for s in states["states"]}
    assert "## Rule knock-out" in report and "without rule 7" in report
    rows = json.loads((out / "knockout.json").read_text())
    assert [r["variant"] for r in rows] == ["all rules"] + [f"without rule {k}"
                                                            for k in range(1, 8)]
    assert all(r["seeds"] == 2 for r in rows)
    segments = json.loads((out / "segments.json").read_text())
    for e in segments:
        assert e["kind"] in ("corridor", "turn around", "corner") and e["start"] <= e["end"]
    pictures = [p.name for p in out.glob("segment-*.png")]
    assert len(pictures) >= 2 * len({e["kind"] for e in segments})
    for p in pictures:
        assert p in report


def test_hand_written_rules_with_names(tmp_path, capsys):
    rules = tmp_path / "cruiser.rules"
    rules.write_text(HAND_RULES)
    names = tmp_path / "names.json"
    names.write_text(json.dumps({"1": "Cruise", "2+*": "Dodge"}))
    out = tmp_path / "b"
    code, _, err = analyze(capsys, "--world", CORNER, "--controller", str(rules), "--out",
                           str(out), "--steps", "150", "--seeds", "1", "--names", str(names))
    assert code == 0, err
    report = (out / "report.md").read_text()
    assert "Cruise" in report and "names.json" in report
    assert "Cruise" in (out / "states.dot").read_text()


def test_evolved_genome_file(tmp_path, capsys):
    genome = tmp_path / "best.json"
    genome.write_text(json.dumps({"genome": genome_to_str(encode_genome(
        load_rulebase("table2")))}))
    out = tmp_path / "c"
    code, _, err = analyze(capsys, "--world", CORNER, "--controller", str(genome), "--out",
                           str(out), "--steps", "100", "--seeds", "0")
    assert code == 0, err
    report = (out / "report.md").read_text()
    assert "Skipped (--seeds 0)" in report and "no state names were given" in report
    assert not (out / "knockout.md").exists()


@pytest.mark.parametrize("extra, words", [
    (["--world", "nope.json"], ["nope.json"]),
    (["--controller", "no_such_rules"], ["no_such_rules"]),
    (["--steps", "0"], ["--steps must be at least 1"]),
    (["--threshold", "1.5"], ["--threshold"]),
    (["--names", "NAMES"], ["names.json", "'2+x'"]),
    (["--names", "BIG"], ["big.json", "rule 9 does not exist"]),
    (["--controller", "BADRULES"], ["bad.rules"]),
])
def test_bad_input_one_line_exit_2(tmp_path, capsys, extra, words):
    (tmp_path / "names.json").write_text(json.dumps({"2+x": "A"}))
    (tmp_path / "big.json").write_text(json.dumps({"9": "A"}))
    (tmp_path / "bad.rules").write_text("IF d9 is VF THEN v0 is F and v1 is F\n")
    subst = {"NAMES": str(tmp_path / "names.json"), "BIG": str(tmp_path / "big.json"),
             "BADRULES": str(tmp_path / "bad.rules")}
    args = {"--world": CORNER, "--controller": "table2", "--out": str(tmp_path / "o"),
            "--steps": "50", "--seeds": "0"}
    for k in range(0, len(extra), 2):
        args[extra[k]] = subst.get(extra[k + 1], extra[k + 1])
    code, _, err = analyze(capsys, *[x for kv in args.items() for x in kv])
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1, err
    for w in words:
        assert w in err
