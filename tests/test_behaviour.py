"""The behaviour state model on hand-built runs: states, visits, dwell, transitions, names,
DOT and JSON output."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controllers.analysis import (
    MOTIONS,
    MotionThresholds,
    StateModel,
    StateNames,
    StateNamesError,
    classify_motion,
    firing_sets,
    state_colours,
    step_labels,
)

# ten steps, three rules; per step: rules firing, motion
#  0-1 {1} forward | 2-4 {1} turn right | 5 {1,2} spin | 6 {3} stop | 7-8 {1} forward
#  9 {} stop
FIRING = np.array([
    [0.3, 0, 0], [0.2, 0, 0], [0.4, 0, 0], [0.5, 0, 0], [0.6, 0, 0],
    [0.1, 0.7, 0], [0, 0, 0.9], [0.3, 0, 0], [0.05, 0, 0], [0, 0, 0],
])
COMMANDS = np.array([
    [5, 5], [5, 5], [6, 4], [6, 4], [6, 4], [-5, 5], [0, 0], [5, 5], [5, 5], [0, 0],
], dtype=float)


def test_states_visits_dwell_and_transitions_exactly():
    m = StateModel.from_trace(FIRING, COMMANDS)
    assert m.labels == (
        "rules 1 / forward", "rules 1 / forward", "rules 1 / turn right",
        "rules 1 / turn right", "rules 1 / turn right", "rules 1+2 / spin", "rules 3 / stop",
        "rules 1 / forward", "rules 1 / forward", "no rule / stop")
    assert [(v.state, v.start, v.end) for v in m.visits] == [
        ("rules 1 / forward", 0, 1), ("rules 1 / turn right", 2, 4),
        ("rules 1+2 / spin", 5, 5), ("rules 3 / stop", 6, 6), ("rules 1 / forward", 7, 8),
        ("no rule / stop", 9, 9)]
    fwd = m.state("rules 1 / forward")
    assert (fwd.steps, fwd.visits, fwd.mean_dwell, fwd.max_dwell, fwd.share) == (4, 2, 2.0, 2,
                                                                                  0.4)
    right = m.state("rules 1 / turn right")
    assert (right.steps, right.visits, right.mean_dwell, right.first_step) == (3, 1, 3.0, 2)
    assert [s.label for s in m.states][:2] == ["rules 1 / forward", "rules 1 / turn right"]
    assert sum(s.share for s in m.states) == pytest.approx(1.0)
    pairs = {(t.source, t.target): (t.count, t.probability) for t in m.transitions}
    assert pairs == {
        ("rules 1 / forward", "rules 1 / turn right"): (1, 0.5),
        ("rules 1 / forward", "no rule / stop"): (1, 0.5),
        ("rules 1 / turn right", "rules 1+2 / spin"): (1, 1.0),
        ("rules 1+2 / spin", "rules 3 / stop"): (1, 1.0),
        ("rules 3 / stop", "rules 1 / forward"): (1, 1.0),
    }
    assert m.rules_used == (1, 2, 3) and m.n_rules == 3
    assert m.rule_share == pytest.approx((0.8, 0.1, 0.1))


def test_rules_detail_ignores_motion_and_merges_runs():
    m = StateModel.from_trace(FIRING, COMMANDS, detail="rules")
    assert [(v.state, v.start, v.end) for v in m.visits] == [
        ("rules 1", 0, 4), ("rules 1+2", 5, 5), ("rules 3", 6, 6), ("rules 1", 7, 8),
        ("no rule", 9, 9)]
    s = m.state("rules 1")
    assert (s.steps, s.visits, s.mean_dwell, s.max_dwell) == (7, 2, 3.5, 5)
    assert s.members == (((1,), "forward", 4), ((1,), "turn right", 3))


def test_threshold_drops_weak_rules():
    m = StateModel.from_trace(FIRING, COMMANDS, threshold=0.15, detail="rules")
    # step 5: rule 1 at 0.1 no longer counts; step 8: rule 1 at 0.05 neither
    assert m.labels[5] == "rules 2" and m.labels[8] == "no rule"
    assert firing_sets(FIRING, 0.15)[5] == frozenset({2})


def test_motion_primitives_and_their_thresholds():
    cmds = [[5, 5], [6, 4], [4, 6], [-5, -5], [-4, -6], [-5, 5], [8, 0], [0, 8], [0.1, -0.1],
            [5, 4.6], [9, 1]]
    assert classify_motion(np.array(cmds)) == [
        "forward", "turn right", "turn left", "backward", "backward", "spin", "spin", "spin",
        "stop", "forward", "turn right"]
    # v0 > v1 turns RIGHT: v0 is the left wheel
    assert classify_motion(np.array([[5, 4.6]]), MotionThresholds(turn=0.3)) == ["turn right"]
    assert classify_motion(np.array([[9, 1]]), MotionThresholds(spin_ratio=1.5)) == ["spin"]
    with pytest.raises(ValueError):
        MotionThresholds(turn=0)


@given(st.floats(-10, 10), st.floats(-10, 10))
def test_mirrored_commands_mirror_the_motion(v0, v1):
    swap = {"turn left": "turn right", "turn right": "turn left"}
    a, b = classify_motion(np.array([[v0, v1], [v1, v0]]))
    assert a in MOTIONS and b == swap.get(a, a)


def test_names_exact_superset_and_motion_keys():
    names = {"1": "Cruise", "1 / turn right": "Veer", "3+*": "Brake", "_comment": "ignored"}
    full = step_labels(FIRING, COMMANDS, names)
    assert full[:6] == ["Cruise / forward", "Cruise / forward", "Veer", "Veer", "Veer",
                        "rules 1+2 / spin"]
    assert full[6] == "Brake / stop" and full[9] == "no rule / stop"
    coarse = StateModel.from_trace(FIRING, COMMANDS, names, detail="rules")
    assert coarse.labels[:6] == ("Cruise", "Cruise", "Veer", "Veer", "Veer", "rules 1+2")
    # the most specific entry wins: exact beats '+*', more rules beat fewer
    nm = StateNames.from_mapping({"2+*": "A", "2+7+*": "B", "2+7": "C", "none": "Idle"})
    assert nm.lookup(frozenset({2, 7}), "forward").name == "C"
    assert nm.lookup(frozenset({2, 6, 7}), "forward").name == "B"
    assert nm.lookup(frozenset({2, 6}), "forward").name == "A"
    assert nm.lookup(frozenset(), "stop").name == "Idle"
    assert nm.lookup(frozenset({5}), "stop") is None


def test_the_shipped_table2_names_file_parses():
    from pathlib import Path

    import controllers

    path = Path(controllers.__file__).parent / "rulesets" / "table2_states.json"
    nm = StateNames.load(path)
    assert nm.lookup(frozenset({2}), "turn left").name == "Corridor Passing"
    assert nm.lookup(frozenset({2, 7}), "forward").name == "Wall Following"
    assert nm.lookup(frozenset({5}), "spin").name == "Collision Avoidance"
    nm.check(7)


@pytest.mark.parametrize("mapping, words", [
    ({"2+x": "A"}, ["'2+x'", "'x' is not a rule number"]),
    ({"0": "A"}, ["'0'", "rules count from 1"]),
    ({"2 / sideways": "A"}, ["'2 / sideways'", "motion 'sideways'"]),
    ({"2": 5}, ["'2'", "non-empty string"]),
    ({"2+2": "A"}, ["'2+2'", "twice"]),
])
def test_bad_name_entries_name_the_file_and_key(tmp_path, mapping, words):
    path = tmp_path / "names.json"
    path.write_text(json.dumps(mapping))
    with pytest.raises(StateNamesError) as err:
        StateNames.load(path)
    assert str(path) in str(err.value)
    for w in words:
        assert w in str(err.value)


def test_bad_names_files(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(StateNamesError, match="bad.json: not valid JSON"):
        StateNames.load(bad)
    arr = tmp_path / "list.json"
    arr.write_text("[1, 2]")
    with pytest.raises(StateNamesError, match="list.json: expected a JSON object"):
        StateNames.load(arr)
    with pytest.raises(StateNamesError, match="missing.json: .*no such file"):
        StateNames.load(tmp_path / "missing.json")
    with pytest.raises(StateNamesError, match="a directory"):
        StateNames.load(tmp_path)
    with pytest.raises(StateNamesError, match="/dev/zero: .*character device"):
        StateNames.load("/dev/zero")  # read whole, it would never end
    big = tmp_path / "big.json"
    big.write_text(json.dumps({"2+9": "X"}))
    with pytest.raises(StateNamesError, match=r"big.json: key '2\+9': rule 9 does not exist"):
        StateModel.from_trace(FIRING, COMMANDS, str(big))


@pytest.mark.parametrize("content, words", [
    (b"\xff\xfe{", ["names.json:1:1", "expected UTF-8", "0xff"]),
    (b'{"\xc2\xb2": "A"}', ["'\u00b2'", "not a rule number"]),  # a digit, but not 0-9
    (b"[" * 100_000, ["nested too deeply"]),
    (b'{"2": "A", "2": "B"}', ["key '2'", "given twice"]),
    (b'{"2": 1' + b"0" * 5000 + b"}", ["names.json"]),  # an integer too long to convert
])
def test_bad_names_file_bytes(tmp_path, content, words):
    path = tmp_path / "names.json"
    path.write_bytes(content)
    with pytest.raises(StateNamesError) as err:
        StateNames.load(path)
    assert str(path) in str(err.value)
    for w in words:
        assert w in str(err.value)


@given(st.binary(max_size=200) | st.text(alphabet='{}[]":,+*/ 0123456789²abnoe\\', max_size=60)
       .map(str.encode))
def test_any_names_file_loads_or_names_itself(tmp_path_factory, content):
    path = tmp_path_factory.mktemp("names") / "n.json"
    path.write_bytes(content)
    try:
        StateNames.load(path)
    except StateNamesError as exc:
        assert str(path) in str(exc)


def test_dot_output():
    m = StateModel.from_trace(FIRING, COMMANDS, {"3": 'Say "stop"'})
    dot = m.to_dot()
    assert dot.startswith("digraph states {") and dot.rstrip().endswith("}")
    assert dot.count("->") == len(m.transitions) == 5
    assert dot.count("[label=") == len(m.states) + len(m.transitions)
    assert 'Say \\"stop\\" / stop' in dot
    assert 'label="1 (0.50)"' in dot
    # a state below min_share drops out with its edges
    small = m.to_dot(min_share=0.2)
    assert small.count("fillcolor") == 2 and small.count("->") == 1


def test_json_output_round_trips(tmp_path):
    m = StateModel.from_trace(FIRING, COMMANDS)
    path = tmp_path / "states.json"
    data = json.loads(m.to_json(path))
    assert json.loads(path.read_text()) == data
    assert data["n_steps"] == 10 and data["rules_used"] == [1, 2, 3]
    labels = [s["label"] for s in data["states"]]
    assert labels == [s.label for s in m.states]
    assert [[labels[i], a, b] for i, a, b in data["visits"]] == [
        [v.state, v.start, v.end] for v in m.visits]
    assert sum(s["steps"] for s in data["states"]) == 10
    assert data["motion_thresholds"] == {"still": 0.25, "turn": 0.5, "spin_ratio": 1.0}


def test_shape_errors_and_colours():
    with pytest.raises(ValueError, match="commands must have shape"):
        StateModel.from_trace(FIRING, COMMANDS[:5])
    with pytest.raises(ValueError, match=r"shape \(T, R\)"):
        firing_sets(np.zeros(5))
    colours = state_colours(["a", "b", "a"])
    assert list(colours) == ["a", "b"] and colours["a"] != colours["b"]


def test_state_diagram_png(tmp_path):
    from controllers.analysis.figures import draw_state_diagram

    m = StateModel.from_trace(FIRING, COMMANDS)
    path = tmp_path / "d.png"
    draw_state_diagram(m, path, max_states=4)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
