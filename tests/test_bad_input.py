"""Bad input from files and options: one clear line, exit status 2, quickly.

The first part pins known defects, one test each. The second part looks for the whole
class with hypothesis: mutated world, rule and genome files and random command lines
for ``khepsim.run`` and ``khepsim.show``, each of which must end in success or in a clean
error (the library's ValueError naming the file; the command's single stderr line
naming the option or file), never in another exception or a traceback.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import time
import warnings
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest
import support
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support import damaged

from controllers import (
    GENOME_BITS,
    RuleBase,
    decode_genome,
    encode_genome,
    load_rulebase,
    random_genome,
)
from controllers import analyze as analyze_cli
from controllers.genome import genome_to_str
from khepsim import WorldError, load_world
from khepsim import run as run_cli
from khepsim import show as show_cli
from khepsim.controller_spec import ControllerError, resolve_controller
from khepsim.worldcheck import MAX_COORD_MM, MAX_SEGMENTS, MAX_SPAN_MM
from khepsim.worldfile import check_world_file
from khepsim.worldplot import MAX_GRID_LINES

ROOT = Path(__file__).resolve().parents[1]
ARENA = ROOT / "worlds" / "arena.json"
RULES = ROOT / "controllers" / "rulesets" / "table2.rules"
GENOME = ROOT / "controllers" / "evolved" / "paper_seed0.genome.json"


def call(main, argv: list[str]) -> tuple[int, str, str]:
    """Run a command's main(argv) in-process: (exit status, stdout, stderr).

    An exception other than SystemExit escapes: that is a traceback for the user.
    """
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse's errors
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def assert_clean_error(rc: int, err: str, *needles: str) -> str:
    """Exit status 2 and exactly one stderr line, holding every needle; returns the line."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def arena() -> dict:
    return json.loads(ARENA.read_text(encoding="utf-8"))


# =============================================================== known defects
# ---------------------------------------------------------------- --controller
@pytest.fixture
def controller_module(tmp_path, monkeypatch):
    """An importable module `ctl_mod` with good and bad controllers."""
    (tmp_path / "ctl_mod.py").write_text(
        "pi = 3.14\n"
        "def good(readings):\n    return (2.0, 2.0)\n"
        "def no_args():\n    return (1.0, 1.0)\n"
        "def nan(readings):\n    return (float('nan'), 1.0)\n"
        "def three(readings):\n    return (1.0, 2.0, 3.0)\n"
        "def boom(readings):\n    raise RuntimeError('kaput')\n"
        "class NeedsArgs:\n    def __init__(self, gain):\n        self.gain = gain\n")
    (tmp_path / "ctl_broken.py").write_text("raise RuntimeError('broken at import')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


@pytest.mark.parametrize("spec, needle", [
    ("ctl_mod:pi", "callable"),
    ("ctl_mod:no_args", "one argument"),
    ("ctl_mod:nan", "finite"),
    ("ctl_mod:three", "two finite"),
    ("ctl_mod:boom", "kaput"),
    ("ctl_mod:NeedsArgs", "without arguments"),
    ("ctl_mod:missing", "cannot import"),
    ("ctl_broken:x", "broken at import"),
    ("no_such_module_xyz:x", "cannot import"),
    (":x", "module:attribute"),
    ("ctl_mod:", "module:attribute"),
])
def test_run_controller_module_that_is_not_a_controller(controller_module, spec, needle):
    rc, _, err = call(run_cli.main, ["--world", str(ARENA), "--controller", spec, "--steps", "2",
                                     "--out", str(controller_module / "x.png")])
    assert_clean_error(rc, err, "--controller", spec, needle)


def test_a_module_controller_that_works_still_runs(controller_module):
    rc, out, err = call(run_cli.main, ["--world", str(ARENA), "--controller", "ctl_mod:good",
                                       "--steps", "3", "--moments", "1",
                                       "--out", str(controller_module / "x.png")])
    assert rc == 0, err
    assert (controller_module / "x.png").stat().st_size > 0


@pytest.mark.parametrize("kind", ["directory", "empty", "blank"])
def test_run_controller_directory_or_empty(tmp_path, kind):
    spec = {"directory": str(tmp_path), "empty": "", "blank": "  "}[kind]
    rc, _, err = call(run_cli.main, ["--world", str(ARENA), "--controller", spec,
                                     "--out", str(tmp_path / "x.png")])
    line = assert_clean_error(rc, err, "--controller")
    assert ("directory" in line and str(tmp_path) in line) if kind == "directory" \
        else "expected a controller" in line


def test_genome_json_nested_thousands_deep(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ValueError, match="deep.json.*nested too deeply"):
        load_rulebase(deep)
    rc, _, err = call(run_cli.main, ["--world", str(ARENA), "--controller", str(deep),
                                     "--out", str(tmp_path / "x.png")])
    assert_clean_error(rc, err, "--controller", "deep.json")


@pytest.mark.parametrize("name, data, where", [
    ("bad.rules", b"input d0: partition 341 682\n# caf\xc3\xa9 \xe9\n", "bad.rules:2:8:"),
    ("bad.json", b'{"genome": "\xff"}', "bad.json:1:13:"),
    ("bad.txt", b"\xfe\xff0101", "bad.txt:1:1:"),
])
def test_files_that_are_not_utf8_name_file_line_and_column(tmp_path, name, data, where):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(ValueError, match="expected UTF-8") as info:
        load_rulebase(path)
    assert str(info.value).startswith(f"{path}:{where.split(':', 1)[1]}")
    rc, _, err = call(run_cli.main, ["--world", str(ARENA), "--controller", str(path),
                                     "--out", str(tmp_path / "x.png")])
    assert_clean_error(rc, err, "--controller", where, "UTF-8")


@pytest.mark.parametrize("genome, needle", [
    ("0" * 349, "349 bits, expected 350"),
    ("0" * 351, "351 bits, expected 350"),
    ("0" * 349 + "2", "character 349 is '2'"),
    ("0" * 100 + "x" + "0" * 249, "character 100 is 'x'"),
    ("", "0 bits"),
], ids=["349", "351", "two", "x", "empty"])
def test_json_genome_of_wrong_length_or_characters(tmp_path, genome, needle):
    path = tmp_path / "g.json"
    path.write_text(json.dumps({"genome": genome}))
    with pytest.raises(ValueError, match=f"g.json: \\$.genome: .*{needle}"):
        load_rulebase(path)
    rc, _, err = call(run_cli.main, ["--world", str(ARENA), "--controller", str(path),
                                     "--out", str(tmp_path / "x.png")])
    assert_clean_error(rc, err, "--controller", "g.json", needle)


def test_text_genome_of_wrong_length_names_the_file(tmp_path):
    path = tmp_path / "g.txt"
    path.write_text("01" * 100)
    with pytest.raises(ValueError, match="g.txt: genome has 200 bits, expected 350"):
        load_rulebase(path)


def test_rule_syntax_error_is_one_line_on_the_command_line(tmp_path):
    bad = tmp_path / "bad.rules"
    bad.write_text("input d4: partition 300 600\nIF d4 is HUGE THEN v0 is F and v1 is F\n")
    rc, _, err = call(run_cli.main, ["--world", str(ARENA), "--controller", str(bad),
                                     "--out", str(tmp_path / "x.png")])
    assert_clean_error(rc, err, "--controller", "bad.rules:2:10:", "HUGE")


def test_long_rule_line_is_parsed_in_linear_time(tmp_path):
    # 200 000 tokens on one line: slicing the rest of the line per token made this minutes
    path = tmp_path / "long.rules"
    path.write_text("IF d0 is VF " + "and d0 is VF " * 50_000 + "THEN v0 is F and v1 is F\n")
    start = time.perf_counter()
    with pytest.raises(ValueError, match="long.rules:1:"):
        load_rulebase(path)
    assert time.perf_counter() - start < 5.0


# ---------------------------------------------------------------- decode_genome
@pytest.mark.parametrize("bad, needle", [
    ([0] * 349 + ["x"], "bit 349 is 'x'"),
    ([0] * 349 + [None], "bit 349 is None"),
    ([0] * 10 + ["1"] + [0] * 339, "bit 10 is '1'"),
    ([0] * 349 + [math.nan], "bit 349 is nan"),
    ([0] * 349 + [2], "bit 349 is 2"),
    ([0] * 349 + [0.5], "bit 349 is 0.5"),
    ([0] * 349 + [1j], "bit 349 is 1j"),
    ([0] * 349, "349 bits, expected 350"),
    ([[0, 1]] * 175, "one-dimensional"),
    ([[0], [0, 1]], "flat sequence"),
    (None, "one-dimensional"),
    (np.full(GENOME_BITS, np.nan), "bit 0 is nan"),
])
def test_decode_genome_rejects_bad_elements_with_value_error(bad, needle):
    with pytest.raises(ValueError) as info:
        decode_genome(bad)
    assert needle in str(info.value)


def test_decode_genome_still_takes_bools_floats_and_arrays():
    g = random_genome(7)
    for form in (g.tolist(), g.astype(bool), g.astype(float), [bool(b) for b in g],
                 genome_to_str(g)):
        assert np.array_equal(encode_genome(decode_genome(form)),
                              encode_genome(decode_genome(g)))


# ---------------------------------------------------------------- --out of khepsim.run
def test_run_out_that_is_a_directory(tmp_path):
    rc, _, err = call(run_cli.main, ["--world", str(ARENA), "--out", str(tmp_path)])
    assert_clean_error(rc, err, "--out", str(tmp_path), "directory")


@pytest.mark.parametrize("name", ["run.xyz", "run"])
def test_run_out_of_unsupported_format_fails_before_simulating(tmp_path, name):
    start = time.perf_counter()
    rc, _, err = call(run_cli.main, ["--world", str(ARENA), "--steps", "100000",
                                     "--out", str(tmp_path / name)])
    assert_clean_error(rc, err, "--out", name, ".png")
    assert time.perf_counter() - start < 5.0  # no 100 000-step run first


def test_run_out_in_a_folder_that_cannot_be_created(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    rc, _, err = call(run_cli.main, ["--world", str(ARENA),
                                     "--out", str(blocker / "sub" / "run.png")])
    assert_clean_error(rc, err, "--out", "cannot create the folder")


def test_run_out_in_a_missing_folder_creates_it(tmp_path):
    out = tmp_path / "new" / "deeper" / "run.png"
    rc, _, err = call(run_cli.main, ["--world", str(ARENA), "--steps", "3", "--moments", "0",
                                     "--out", str(out)])
    assert rc == 0, err
    assert out.stat().st_size > 0


# ---------------------------------------------------------------- what an atomic write replaces
def _kind_of(path: Path) -> int:
    import stat

    return stat.S_IFMT(path.lstat().st_mode)


@pytest.mark.parametrize("kind", ["fifo", "directory", "dev-null", "dangling link"])
def test_atomic_writes_refuse_to_replace_what_is_not_a_regular_file(tmp_path, kind):
    """A rename would silently put a regular file where a FIFO, a directory or, as
    root, /dev/null was; the write is refused before anything is written."""
    import os

    from khepsim.atomic import NotRegularFileError, write_text_atomic

    path = {"dev-null": Path("/dev/null")}.get(kind, tmp_path / "target.json")
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "directory":
        path.mkdir()
    elif kind == "dangling link":
        os.symlink(tmp_path / "nowhere.json", path)
    before = _kind_of(path)
    with pytest.raises(NotRegularFileError) as refused:
        write_text_atomic(path, "{}")
    assert refused.value.filename == str(path) and "not" in str(refused.value)
    assert _kind_of(path) == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".target")]
    assert not (tmp_path / "nowhere.json").exists()


def test_an_atomic_write_through_a_symlink_keeps_the_link(tmp_path):
    import os

    from khepsim.atomic import write_text_atomic

    real = tmp_path / "real" / "best.rules"
    real.parent.mkdir()
    real.write_text("old")
    os.chmod(real, 0o600)
    link = tmp_path / "best.rules"
    os.symlink(real, link)
    write_text_atomic(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    assert real.stat().st_mode & 0o777 == 0o600  # the target's mode, kept
    assert sorted(p.name for p in real.parent.iterdir()) == ["best.rules"]


def test_a_failed_atomic_write_names_the_target_and_keeps_it(tmp_path, monkeypatch):
    import errno
    import os

    from khepsim import atomic

    missing = tmp_path / "no" / "such" / "out.png"
    with pytest.raises(FileNotFoundError) as failed:  # mkstemp named its temporary file
        with atomic.atomic_path(missing):
            pass
    assert failed.value.filename == str(missing)
    target = tmp_path / "checkpoint.json"
    target.write_text("old")

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError) as failed:
        atomic.write_text_atomic(target, "new")
    assert failed.value.errno == errno.ENOSPC and failed.value.filename == str(target)
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == [
        "checkpoint.json"]


# ---------------------------------------------------------------- numbers on the command line
@pytest.mark.parametrize("option, value", [
    ("--steps", "-5"), ("--steps", "0"), ("--steps", "99999999999"), ("--steps", "nan"),
    ("--steps", "2.5"), ("--seed", "-1"), ("--seed", str(2**64)), ("--moments", "-1"),
    ("--moments", "100000"), ("--fps", "0"), ("--fps", "inf"), ("--stride", "-3"),
])
def test_run_bad_numbers(tmp_path, option, value):
    rc, _, err = call(run_cli.main, ["--world", str(ARENA), option, value,
                                     "--out", str(tmp_path / "x.png")])
    assert_clean_error(rc, err, option, "expected")


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "-1", "x", "1e999"])
def test_show_bad_grid_mm(tmp_path, value):
    rc, _, err = call(show_cli.main, [str(ARENA), f"--grid-mm={value}",  # '=': "-inf"
                                      "--out", str(tmp_path / "x.png")])
    assert_clean_error(rc, err, "--grid-mm", "finite")


@pytest.mark.parametrize("option, value", [
    ("--steps", "-1"), ("--steps", "10000000000"), ("--seed", "-1"), ("--seeds", "-2"),
    ("--seeds", "1000000"), ("--threshold", "nan"), ("--threshold", "inf"),
    ("--threshold", "1"), ("--figures", "-1"),
])
def test_analyze_bad_numbers(tmp_path, option, value):
    rc, _, err = call(analyze_cli.main, ["--world", str(ARENA), "--controller", "table2",
                                         "--out", str(tmp_path / "a"), option, value])
    assert_clean_error(rc, err, option)


@pytest.mark.parametrize("spec", ["", "DIR", "DEEP"])
def test_analyze_bad_controller(tmp_path, spec):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 50_000)
    spec = {"DIR": str(tmp_path), "DEEP": str(deep)}.get(spec, spec)
    rc, _, err = call(analyze_cli.main, ["--world", str(ARENA), "--controller", spec,
                                         "--out", str(tmp_path / "a")])
    assert_clean_error(rc, err, "--controller")
    assert not (tmp_path / "a").exists()  # nothing written before the inputs are checked


def test_analyze_bad_world_names_the_option(tmp_path):
    rc, _, err = call(analyze_cli.main, ["--world", str(tmp_path / "none.json"),
                                         "--controller", "table2", "--out", str(tmp_path / "a")])
    assert_clean_error(rc, err, "--world", "none.json")


# ---------------------------------------------------------------- the world viewer
def _world_file(tmp_path: Path, data: dict, name: str = "w.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data, ensure_ascii=False), encoding="utf-8")
    return path


def test_show_far_goal_draws_a_coarse_grid_quickly(tmp_path):
    data = arena()
    data["goal"] = {"x": 1e8, "y": 750, "radius": 60}
    start = time.perf_counter()
    rc, out, err = call(show_cli.main, [str(_world_file(tmp_path, data)),
                                        "--out", str(tmp_path / "w.png")])
    assert time.perf_counter() - start < 20.0  # was minutes: a million grid ticks
    assert rc == 2 and "$.goal" in out and "100000 mm of the origin" in out
    assert "note:" in err and "grid" in err and (tmp_path / "w.png").exists()


def test_show_tiny_grid_is_coarsened_and_says_so(tmp_path):
    start = time.perf_counter()
    rc, out, err = call(show_cli.main, [str(ARENA), "--grid-mm", "0.01",
                                        "--out", str(tmp_path / "w.png")])
    assert time.perf_counter() - start < 20.0
    assert rc == 0, err
    assert "note: a 0.01 mm grid would draw" in err and "instead" in err


def test_grid_spacing_bounds_the_lines():
    from khepsim.worldplot import grid_spacing

    assert grid_spacing(1500.0, 100.0) == 100.0  # a sane request is kept
    for extent, grid in ((1.06e8, 100.0), (1590.0, 0.01), (3e5, 1e-9)):
        spacing = grid_spacing(extent, grid)
        assert extent / spacing <= MAX_GRID_LINES and spacing >= grid


@pytest.mark.parametrize("name", [
    "robot \U0001F916 \U0001F600 party", "bell\x07 escape\x1b[31m red", "tab\tnew\nline",
    "$\\frac{a}{", "a $ b $ c", "\u202eevil", "x" * 5000, "\U000E0001 tag, \uFFFF nonchar",
])
def test_show_draws_names_the_fonts_cannot_render(tmp_path, name):
    data = arena()
    data["name"] = name
    data["description"] = name
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc, out, err = call(show_cli.main, [str(_world_file(tmp_path, data)),
                                            "--out", str(tmp_path / "w.png")])
    assert rc == 0, err
    assert (tmp_path / "w.png").stat().st_size > 0
    assert len(out.splitlines()) == 1  # the summary stays one line
    assert not [w for w in caught if "Glyph" in str(w.message) or "font" in str(w.message)]


def test_lone_surrogate_in_a_name_is_a_clean_problem(tmp_path):
    path = tmp_path / "s.json"
    path.write_text(ARENA.read_text().replace('"arena"', '"bad \\ud800 name"'))
    with pytest.raises(WorldError, match=r"\$\.name: expected text"):
        load_world(path)
    rc, out, err = call(show_cli.main, [str(path), "--out", str(tmp_path / "s.png")])
    assert rc == 2 and "$.name" in out and "Traceback" not in err


# ---------------------------------------------------------------- absurd world sizes
def _box(size: float) -> dict:
    data = arena()
    data["walls"] = [{"polyline": [[0, 0], [size, 0], [size, size], [0, size]],
                      "closed": True}]
    return data


@pytest.mark.parametrize("mutate, field, needle", [
    (lambda d: d.update(_box(1e8)), "$.walls[0]", "100000 mm of the origin"),
    (lambda d: d.update(_box(MAX_SPAN_MM * 1.5)), "$.walls", f"at most {MAX_SPAN_MM:g} mm"),
    (lambda d: d["walls"].append({"polyline": [[10 + k % 2, 10 + k] for k in
                                               range(MAX_SEGMENTS + 2)]}),
     "$.walls", f"at most {MAX_SEGMENTS} wall segments"),
    (lambda d: d.update(goal={"x": 1300, "y": 750, "radius": 1e7}), "$.goal.radius",
     "at most"),
    (lambda d: d.update(start={"x": -1e6, "y": 750, "heading_deg": 0}), "$.start",
     f"{MAX_COORD_MM:g} mm of the origin"),
    (lambda d: d["checkpoints"].append({"from": [0, 0], "to": [5e5, 0]}),
     "$.checkpoints[1].to", "of the origin"),
])
def test_absurdly_large_worlds_are_rejected(tmp_path, mutate, field, needle):
    data = arena()
    mutate(data)
    path = _world_file(tmp_path, data)
    start = time.perf_counter()
    with pytest.raises(WorldError) as info:
        load_world(path)
    assert time.perf_counter() - start < 10.0
    assert info.value.json_path == field and needle in str(info.value)
    assert str(info.value).startswith(str(path))


def test_a_world_at_the_size_limit_loads(tmp_path):
    data = _box(MAX_SPAN_MM)
    data["start"] = {"x": 100, "y": 100, "heading_deg": 0}
    data["checkpoints"] = []
    data["goal"] = {"x": 5000, "y": 5000, "radius": 100}
    assert load_world(_world_file(tmp_path, data)).bounds_mm()[2] == MAX_SPAN_MM


# ---------------------------------------------------------------- the Gymnasium env
@pytest.fixture(scope="module")
def env():
    gym_env = pytest.importorskip("khepsim.env")
    e = gym_env.KheperaEnv("corridor", max_steps=50)
    yield e
    e.close()


@pytest.mark.parametrize("action, needle", [
    ([math.nan, 1.0], "finite"), ([1.0, math.inf], "finite"), ([-math.inf, 0], "finite"),
    ([1.0, 2.0, 3.0], "two numbers"), (["fast", 1.0], "two finite numbers"),
    (None, "two"),
])
def test_env_rejects_non_finite_or_malformed_actions(env, action, needle):
    env.reset(seed=0)
    before = env._info()["pose"]
    with pytest.raises(ValueError, match=needle):
        env.step(action)
    assert np.array_equal(env._info()["pose"], before)  # nothing was applied
    obs, reward, *_ = env.step(np.array([20.0, -20.0]))  # out of range is clipped, as before
    assert np.all(np.isfinite(obs)) and math.isfinite(reward)


@pytest.mark.parametrize("max_steps", [0, math.nan, 2.5, "ten"])
def test_env_rejects_bad_max_steps(max_steps):
    gym_env = pytest.importorskip("khepsim.env")
    with pytest.raises(ValueError, match="max_steps"):
        gym_env.KheperaEnv("corridor", max_steps=max_steps)


# =============================================================== property-based search
FAST = settings(max_examples=150, deadline=timedelta(seconds=2),
                suppress_health_check=[HealthCheck.too_slow])
CLI = settings(max_examples=40, deadline=timedelta(seconds=15),
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("bad_input")


# JSON values of every kind, with the numbers JSON allows but a world cannot use
json_leaves = support.json_leaves(numbers=(1e12,))
json_values = support.json_values(json_leaves)


def _paths(node, prefix=()):
    """Every path (tuple of keys/indices) into a JSON document, the root included."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _replace(doc, path, value):
    if not path:
        return value
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = value
    return doc


def _delete(doc, path):
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    del parent[path[-1]]
    return doc


@st.composite
def mutated_json(draw, base: dict) -> bytes:
    """A valid document changed in one to three places, then perhaps broken as text."""
    doc = json.loads(json.dumps(base))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        path = draw(st.sampled_from(paths))
        how = draw(st.sampled_from(["replace", "delete", "add", "nest", "number"]))
        if how == "replace" or (how == "delete" and not path):
            doc = _replace(doc, path, draw(json_values))
        elif how == "delete":
            doc = _delete(doc, path)
        elif how == "add":
            target = doc
            for key in path:
                target = target[key]
            if isinstance(target, dict):
                target[draw(st.text(max_size=8))] = draw(json_values)
            elif isinstance(target, list):
                target.insert(draw(st.integers(0, len(target))), draw(json_values))
        elif how == "nest":  # wrap the node in lists or objects, shallow or very deep
            value = json.loads(json.dumps(_get(doc, path)))
            for _ in range(draw(st.sampled_from([1, 3, 50]))):
                value = [value] if draw(st.booleans()) else {"k": value}
            doc = _replace(doc, path, value)
        else:  # a number of absurd size where a number belongs
            doc = _replace(doc, path, draw(st.sampled_from(
                [1e8, -1e8, 1e15, math.nan, math.inf, 0, -0.0, 1e-12])))
    text = json.dumps(doc, ensure_ascii=draw(st.booleans()))  # NaN/Infinity tokens allowed
    raw = text.encode("utf-8")
    damage = draw(st.sampled_from(["none"] * 4 + ["truncate", "bytes", "deep", "surrogate"]))
    if damage == "surrogate":
        return raw.replace(b'"name": "', b'"name": "\\udc80', 1)
    return damaged(draw, raw, damage)


def _get(doc, path):
    for key in path:
        doc = doc[key]
    return doc


def _check_problem_lines(path: Path, problems) -> None:
    for prob in problems:
        line = str(prob)
        assert line.startswith(str(path)), line
        assert "\n" not in line and "expected" in line, line


@FAST
@given(raw=mutated_json(arena()))
def test_fuzz_world_files_load_or_raise_world_error(work, raw):
    path = work / "fuzz_world.json"
    path.write_bytes(raw)
    try:
        world = load_world(path)
    except WorldError as exc:
        assert str(exc).startswith(str(path)) and exc.problems
        _check_problem_lines(path, exc.problems)
    else:
        assert len(world.walls) and all(math.isfinite(v) for v in world.bounds_mm())
        assert max(world.bounds_mm()[2] - world.bounds_mm()[0],
                   world.bounds_mm()[3] - world.bounds_mm()[1]) <= MAX_SPAN_MM
    _check_problem_lines(path, check_world_file(path))


@CLI
@given(raw=mutated_json(arena()), grid=st.sampled_from(["100", "0", "0.001", "1e6"]))
def test_fuzz_show_on_mutated_worlds(work, raw, grid):
    path = work / "fuzz_show.json"
    path.write_bytes(raw)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rc, out, err = call(show_cli.main, [str(path), "--grid-mm", grid,
                                            "--out", str(work / "fuzz_show.png")])
    assert rc in (0, 2) and "Traceback" not in err
    if rc == 0:
        assert len(out.splitlines()) == 1
    else:
        assert out.strip() or err.strip()
        for line in out.splitlines():  # each problem: file: where: expected ...
            assert line.startswith(str(path)) and "expected" in line, line
    for line in err.splitlines():
        assert line.startswith(("note:", "drew what could be read", "error: --out")), line
    assert not [w for w in caught if "Glyph" in str(w.message) or "MAXTICKS" in str(w.message)]


def _rule_mutation(text: str):
    lines = text.splitlines(keepends=True)
    return st.one_of(
        st.text(max_size=200),  # anything at all
        st.builds(lambda i, j, s: text[:i] + s + text[j:], st.integers(0, len(text)),
                  st.integers(0, len(text)), st.text(max_size=10)),
        st.builds(lambda i, n: "".join(lines[:i] + lines[i + n:]),
                  st.integers(0, len(lines)), st.integers(1, 3)),
        st.builds(lambda i: "".join(lines[:i] + [lines[i % len(lines)]] + lines[i:]),
                  st.integers(0, len(lines))),
        st.builds(lambda i: text.replace("partition", ["partition 1e999 2", "VF 0 0",
                                                       "partition -5", ""][i], 1),
                  st.integers(0, 3)),
    )


def _assert_rule_outcome(path: Path) -> None:
    try:
        rb = load_rulebase(path)
    except ValueError as exc:  # RuleSyntaxError or a genome/encoding error: names the file
        first = str(exc).splitlines()[0]
        assert first.startswith(str(path)), first
    else:
        assert isinstance(rb, RuleBase)


@FAST
@given(text=_rule_mutation(RULES.read_text(encoding="utf-8")),
       damage=st.one_of(st.none(), st.binary(min_size=1, max_size=3)), at=st.integers(0, 3000))
def test_fuzz_rule_files_parse_or_raise_naming_the_file(work, text, damage, at):
    raw = text.encode("utf-8")
    if damage is not None:
        raw = raw[:at] + damage + raw[at:]
    path = work / "fuzz.rules"
    path.write_bytes(raw)
    _assert_rule_outcome(path)


genome_values = st.one_of(
    st.text(alphabet="01", max_size=400), st.text(max_size=400),
    st.builds(lambda g, i, c: g[:i] + c + g[i + 1:], st.just(genome_to_str(random_genome(1))),
              st.integers(0, GENOME_BITS), st.characters()),
    json_values)


@FAST
@given(genome=genome_values, suffix=st.sampled_from([".json", ".txt", ".genome"]),
       extra=st.dictionaries(st.text(max_size=5), json_values, max_size=2))
def test_fuzz_genome_files_load_or_raise_naming_the_file(work, genome, suffix, extra):
    path = work / f"fuzz_genome{suffix}"
    if suffix == ".json":
        path.write_text(json.dumps({**extra, "genome": genome}), encoding="utf-8")
    else:
        path.write_text(genome if isinstance(genome, str) else json.dumps(genome),
                        encoding="utf-8", errors="surrogatepass")
    _assert_rule_outcome(path)


def _with_bad_bits(changes: dict) -> list:
    bits: list = random_genome(0).tolist()
    for k, v in changes.items():
        bits[k] = v
    return bits


@FAST
@given(bits=st.one_of(
    st.dictionaries(st.integers(0, GENOME_BITS - 1),
                    st.one_of(st.sampled_from([0, 1, 0.0, 1.0, True, False]), json_leaves),
                    max_size=3).map(_with_bad_bits),
    st.lists(st.sampled_from([0, 1]), max_size=400), json_values))
def test_fuzz_decode_genome_raises_only_value_error(bits):
    try:
        rb = decode_genome(bits)
    except ValueError as exc:
        assert "genome" in str(exc)
    else:
        assert isinstance(rb, RuleBase)


@FAST
@given(spec=st.one_of(
    st.text(max_size=30),
    st.builds(lambda m, a: f"{m}:{a}", st.sampled_from(["os", "math", "khepsim", "json", "",
                                                        "khepsim.braitenberg", "no_such"]),
              st.sampled_from(["", "pi", "getcwd", "Braitenberg", "loads", "nothing"]))))
def test_fuzz_controller_specs_load_or_raise_controller_error(spec):
    try:
        ctl = resolve_controller(spec)
    except ControllerError as exc:
        assert "\n" not in str(exc)
    else:
        assert np.asarray(ctl(np.zeros(8)), dtype=float).size == 2


# command lines: options with values that are mostly wrong, never a long valid run
_steps = st.one_of(st.integers(1, 5).map(str), st.sampled_from(
    ["0", "-1", "1e3", "nan", "inf", "", "x", str(10**7), str(2**70), "--steps"]))
_seed = st.one_of(st.integers(0, 2**64).map(str), st.sampled_from(["-1", "nan", "1.5", ""]))


@st.composite
def run_argv(draw, work: Path) -> list[str]:
    files = {"world": str(ARENA), "missing": str(work / "missing.json"), "dir": str(work),
             "rules": str(RULES), "genome": str(GENOME), "empty": "",
             "bad_world": str(work / "cli_bad_world.json")}
    argv = []
    if draw(st.integers(0, 9)):  # --world is required: leave it out now and then
        argv += ["--world", files[draw(st.sampled_from(
            ["world", "world", "missing", "dir", "bad_world", "rules", "empty"]))]]
    for option, values in [
        ("--controller", st.sampled_from(["braitenberg", files["rules"], files["genome"],
                                          files["dir"], files["missing"], "", "math:pi",
                                          "table2", "os:getcwd", str(ARENA)])),
        ("--steps", _steps), ("--seed", _seed),
        ("--moments", st.sampled_from(["0", "1", "-1", "1000", "x"])),
        ("--out", st.sampled_from([str(work / "cli.png"), str(work / "cli.xyz"), str(work),
                                   str(work / "cli"), "", str(work / "cli.png" / "x.png")])),
        ("--fps", st.sampled_from(["20", "0", "nan"])),
        ("--stride", st.sampled_from(["1", "-1", "x"])),
    ]:
        if draw(st.booleans()):
            argv += [option, draw(values)]
    if draw(st.integers(0, 5)) == 0:
        argv += draw(st.lists(st.text(max_size=8), max_size=2))  # stray words
    if "--steps" not in argv:  # the default 2000 steps would make a valid run slow
        argv += ["--steps", "3"]
    if "--out" not in argv:  # not the default run.png in the working folder
        argv += ["--out", str(work / "cli.png")]
    return argv


@CLI
@given(data=st.data())
def test_fuzz_run_command_lines(work, data):
    (work / "cli_bad_world.json").write_bytes(data.draw(mutated_json(arena()), label="world"))
    argv = data.draw(run_argv(work), label="argv")
    rc, out, err = call(run_cli.main, argv)
    assert rc in (0, 2), err
    if rc == 0:
        assert "steps" in out and not err.strip()
    else:
        line = assert_clean_error(rc, err)
        assert "--" in line or "error:" in line, line  # names the option (or argparse's word)


@CLI
@given(world=st.sampled_from([str(ARENA), "training", "no_such_world", "", "x" * 300,
                              "nul\x00name", "dir"]),
       options=st.lists(st.sampled_from(
           [["--grid-mm", "100"], ["--grid-mm", "0"], ["--grid-mm", "-5"], ["--grid-mm", "nan"],
            ["--grid-mm", "1e-9"], ["--grid-mm", "inf"], ["--out", "SHOW.png"],
            ["--out", "SHOW.xyz"], ["--out", "DIR"], ["--out", ""], ["--bogus"], ["extra"]]),
           max_size=3))
def test_fuzz_show_command_lines(work, world, options):
    world = str(work) if world == "dir" else world
    argv = [world] + [v.replace("SHOW", str(work / "cli_show")).replace("DIR", str(work))
                      for opt in options for v in opt]
    if "--out" not in argv:
        argv += ["--out", str(work / "cli_show.png")]
    rc, out, err = call(show_cli.main, argv)
    assert rc in (0, 2), err
    assert "Traceback" not in err
    if rc == 2:
        lines = [ln for ln in (out + err).splitlines() if ln.strip()]
        assert lines
        for line in lines:
            assert ("error" in line or "expected" in line or line.startswith("note:")
                    or line.startswith("drew")), line
