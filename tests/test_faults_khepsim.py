"""Faults in the khepsim commands and controllers.analyze: one line, status 2, no hang.

Each test pins one class of fault: a user controller raising mid-episode, Ctrl-C, outputs
that cannot be written (a full disk, a name too long, a read-only folder), a bad
``KHEPSIM_KERNEL`` or ``MPLBACKEND``, files too large or not regular, a sealed-off goal,
bad episode arguments, and the wording of the summaries.
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import matplotlib
import matplotlib.figure
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import analyze as analyze_cli
from khepsim import Braitenberg, Simulation, kernel, load_world, simulate, simulate_population
from khepsim import import_maze as import_cli
from khepsim import make_maze as maze_cli
from khepsim import run as run_cli
from khepsim import show as show_cli
from khepsim.options import OneLineParser, check_output, plural, written_name
from khepsim.robot import KHEPERA_RADIUS_MM
from khepsim.world import Goal, Pose, World
from khepsim.worldcheck import MAX_SEGMENTS, MAX_WORLD_BYTES
from khepsim.worldreach import cell_mm, reach_problems

ROOT = Path(__file__).resolve().parents[1]
ARENA = ROOT / "worlds" / "arena.json"
CORRIDOR = ROOT / "worlds" / "corridor.json"
MAZE = ROOT / "worlds" / "micromouse" / "50.txt"
LONG = "n" * 300  # over every file system's 255-byte name limit


@pytest.fixture(autouse=True, scope="module")
def _compiled():
    """The kernel compiled first: on a cold cache (a fresh clone) the commands' one-time
    notice that it is compiling would be a line on stderr besides the one checked."""
    kernel.warm_up(log=None)


def call(main, argv: list[str]) -> tuple[int, str, str]:
    """A command's main(argv) in-process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def one_error(rc: int, err: str, *needles: str, status: int = 2) -> str:
    """Exit status ``status`` and exactly one stderr line holding every needle."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == status, err
    assert len(lines) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@contextlib.contextmanager
def deadline(seconds: int):
    """Fail, rather than hang the suite, if the block takes longer (a FIFO read blocks)."""
    import signal

    def expire(signum, frame):
        raise TimeoutError(f"still running after {seconds} s: it hangs")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def command(module: str, *args: str, env: dict | None = None, timeout: float = 120):
    """``python -m module args`` in a subprocess: the CompletedProcess."""
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=timeout, env={**os.environ, **(env or {})})


def every_command(tmp_path: Path, out: str) -> dict[str, tuple]:
    """(main, argv) of each command writing to ``out`` (a file name in tmp_path)."""
    return {
        "run": (run_cli.main, ["--world", str(CORRIDOR), "--steps", "3", "--moments", "1",
                               "--out", str(tmp_path / f"{out}.png")]),
        "show": (show_cli.main, [str(CORRIDOR), "--out", str(tmp_path / f"{out}.png")]),
        "make_maze": (maze_cli.main, ["--cols", "2", "--rows", "2", "--cell-mm", "150",
                                      "--out", str(tmp_path / f"{out}.json")]),
        "import_maze": (import_cli.main, [str(MAZE), "--out", str(tmp_path / f"{out}.json")]),
        "analyze": (analyze_cli.main, ["--world", str(CORRIDOR), "--controller", "table2",
                                       "--steps", "3", "--seeds", "0", "--figures", "0",
                                       "--out", str(tmp_path / out)]),
    }


COMMANDS = ["run", "show", "make_maze", "import_maze", "analyze"]
MODULES = {"run": "khepsim.run", "show": "khepsim.show", "make_maze": "khepsim.make_maze",
           "import_maze": "khepsim.import_maze", "analyze": "controllers.analyze"}


# ---------------------------------------------------------------- 1. the user's controller
@pytest.fixture
def controllers_module(tmp_path, monkeypatch):
    """Module ``faulty`` of controllers that fail after the probe call, in step 3."""
    (tmp_path / "faulty.py").write_text(
        "class Late:\n"
        "    def __init__(self, exc):\n        self.exc, self.n = exc, 0\n"
        "    def __call__(self, readings):\n"
        "        self.n += 1\n"
        "        if self.n > 4:  # the probe call, then steps 0, 1, 2\n"
        "            raise self.exc\n"
        "        return (2.0, 2.0)\n"
        "    def reset(self):\n        pass\n"
        "key = Late(KeyError('gone'))\n"
        "zero = Late(ZeroDivisionError('division by zero'))\n"
        "runtime = Late(RuntimeError('motor\\nburnt'))\n"
        "value = Late(ValueError('bad readings'))\n"
        "interrupt = Late(KeyboardInterrupt())\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    sys.modules.pop("faulty", None)


@pytest.mark.parametrize("name, kind", [("key", "KeyError"), ("zero", "ZeroDivisionError"),
                                        ("runtime", "RuntimeError"), ("value", "ValueError")])
def test_a_controller_raising_mid_episode_is_one_line_naming_it(controllers_module, name,
                                                                 kind):
    rc, _, err = call(run_cli.main, ["--world", str(CORRIDOR), "--controller", f"faulty:{name}",
                                     "--steps", "50", "--out", str(controllers_module / "x.png")])
    one_error(rc, err, "--controller", f"faulty:{name}", kind, "control step 3")
    assert not (controllers_module / "x.png").exists()


def test_the_library_keeps_the_controllers_exception_and_names_the_step():
    def boom(readings):
        raise LookupError("nothing")

    with pytest.raises(LookupError) as info:
        simulate(load_world(CORRIDOR), boom, steps=5)
    assert info.value.control_step == 0


def test_ctrl_c_is_one_line_and_status_130(controllers_module):
    rc, _, err = call(run_cli.main, ["--world", str(CORRIDOR), "--controller", "faulty:interrupt",
                                     "--steps", "50", "--out", str(controllers_module / "x.png")])
    assert one_error(rc, err, status=130) == "interrupted"


@pytest.mark.parametrize("name", COMMANDS)
def test_ctrl_c_in_any_command(tmp_path, monkeypatch, name):
    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("khepsim.worldfile.check_data", interrupt)  # every command checks one
    main, argv = every_command(tmp_path, "out")[name]
    assert one_error(*call(main, argv)[::2], status=130) == "interrupted"


# ---------------------------------------------------------------- 2. writing the outputs
@pytest.mark.parametrize("name", COMMANDS)
def test_a_name_too_long_is_refused_up_front_naming_the_option(tmp_path, name):
    main, argv = every_command(tmp_path, LONG)[name]
    rc, _, err = call(main, argv)
    line = one_error(rc, err, "--out", LONG)
    assert ".tmp" not in line  # the temporary file of an atomic write is not the user's


@pytest.mark.parametrize("name", COMMANDS)
def test_a_full_disk_names_the_option_and_the_file(tmp_path, monkeypatch, name):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)  # pictures
    monkeypatch.setattr(os, "fsync", full)  # JSON files: write_text_atomic syncs each
    main, argv = every_command(tmp_path, "out")[name]
    line = one_error(*call(main, argv)[::2], "--out", "no space left")
    assert str(tmp_path / "out") in line and ".tmp" not in line
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]  # no half-written file


def test_a_full_disk_in_analyze_names_the_file_of_the_folder(tmp_path, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    main, argv = every_command(tmp_path, "out")["analyze"]
    one_error(*call(main, argv)[::2], f"--out {tmp_path / 'out'}", "run.png")


@pytest.mark.parametrize("name", COMMANDS)
def test_a_read_only_folder_is_refused_up_front(tmp_path, monkeypatch, name):
    real_access = os.access
    read_only = (tmp_path, tmp_path / "out")  # analyze's --out is the folder itself
    monkeypatch.setattr(os, "access", lambda p, mode, **kw:
                        False if Path(p) in read_only else real_access(p, mode, **kw))
    main, argv = every_command(tmp_path, "out")[name]
    one_error(*call(main, argv)[::2], "--out", str(tmp_path), "cannot write in the folder")


def test_make_maze_png_without_a_picture_suffix_is_refused_before_writing(tmp_path):
    rc, _, err = call(maze_cli.main, ["--cols", "2", "--rows", "2", "--cell-mm", "150",
                                      "--out", str(tmp_path / "m.json"),
                                      "--png", str(tmp_path / "m.xyz")])
    one_error(rc, err, "--png", "m.xyz", ".png")
    assert not list(tmp_path.iterdir())


def test_make_maze_makes_a_missing_folder_as_run_does(tmp_path):
    out = tmp_path / "new" / "deeper" / "m.json"
    rc, stdout, err = call(maze_cli.main, ["--cols", "2", "--rows", "2", "--cell-mm", "150",
                                           "--out", str(out)])
    assert rc == 0 and out.is_file() and not err
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize("target", ["/dev/full", "/dev/null"])
def test_a_device_is_never_an_output(tmp_path, target):
    if not Path(target).exists():
        pytest.skip(f"no {target}")
    rc, _, err = call(maze_cli.main, ["--cols", "2", "--rows", "2", "--cell-mm", "150",
                                      "--out", target])
    one_error(rc, err, "--out", target, "character device")


def test_written_name_maps_an_atomic_temporary_file_back():
    assert written_name("/a/.report.md.ab12cd34.tmp.md") == Path("/a/report.md")
    assert written_name("/a/report.md") == Path("/a/report.md")
    assert check_output("--out", "x.png", {".png"}) is None


# ---------------------------------------------------------------- 3. settings
@pytest.mark.parametrize("name", COMMANDS)
def test_a_bad_kernel_setting_is_one_line_in_every_command(tmp_path, name):
    _, argv = every_command(tmp_path, "out")[name]
    proc = command(MODULES[name], *argv, env={"KHEPSIM_KERNEL": "bogus"})
    one_error(proc.returncode, proc.stderr,
              "KHEPSIM_KERNEL: expected one of ('numba', 'numpy'), got 'bogus'")


def test_a_bad_kernel_setting_still_fails_the_library_import_clearly():
    code = ("try:\n    import khepsim\nexcept ImportError as exc:\n"
            "    print(type(exc).__name__, exc)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "KHEPSIM_KERNEL": "bogus"}, timeout=60)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr
    assert proc.stdout.startswith("KernelSettingError KHEPSIM_KERNEL: expected one of")


@pytest.mark.parametrize("name", COMMANDS)
def test_a_bad_matplotlib_backend_does_not_matter_to_file_output(tmp_path, name):
    _, argv = every_command(tmp_path, "out")[name]
    proc = command(MODULES[name], *argv, env={"MPLBACKEND": "bogus"})
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr


# ---------------------------------------------------------------- 4. files that never end
@pytest.mark.parametrize("kind", ["dev-zero", "directory", "fifo", "huge"])
def test_worlds_that_are_not_files_or_too_large_are_refused_quickly(tmp_path, kind):
    if kind == "dev-zero":
        path, needle = Path("/dev/zero"), "character device"
    elif kind == "directory":
        path, needle = tmp_path, "a directory"
    elif kind == "fifo":
        path, needle = tmp_path / "pipe.json", "FIFO"
        os.mkfifo(path)  # reading it would wait for a writer forever
    else:
        path, needle = tmp_path / "huge.json", "at most 2 MiB"
        path.write_text(" " * (MAX_WORLD_BYTES + 1))
    with deadline(10):
        for main, argv in ((run_cli.main, ["--world", str(path), "--out",
                                           str(tmp_path / "x.png")]),
                           (analyze_cli.main, ["--world", str(path), "--controller", "table2",
                                               "--out", str(tmp_path / "a")])):
            one_error(*call(main, argv)[::2], "--world", str(path), needle)
        rc, out, _ = call(show_cli.main, [str(path), "--out", str(tmp_path / "x.png")])
    assert rc == 2 and needle in out


@pytest.mark.parametrize("kind", ["dev-zero", "fifo"])
def test_controller_and_names_files_that_never_end_are_refused(tmp_path, kind):
    path = Path("/dev/zero") if kind == "dev-zero" else tmp_path / "pipe.rules"
    if kind == "fifo":
        os.mkfifo(path)
    needle = "character device" if kind == "dev-zero" else "FIFO"
    with deadline(20):
        rc, _, err = call(run_cli.main, ["--world", str(CORRIDOR), "--controller", str(path),
                                         "--out", str(tmp_path / "x.png")])
        one_error(rc, err, "--controller", str(path), needle)
        for option, spec in (("--controller", str(path)), ("--names", "table2")):
            argv = ["--world", str(CORRIDOR), "--controller", spec, "--out",
                    str(tmp_path / "a")]
            if option == "--names":
                argv += ["--names", str(path)]
            one_error(*call(analyze_cli.main, argv)[::2], option, str(path), needle)


def test_a_maze_file_that_is_a_device_is_one_line(tmp_path):
    with deadline(10):
        rc, _, err = call(import_cli.main, ["/dev/zero", "--out", str(tmp_path / "w.json")])
    one_error(rc, err, "/dev/zero", "character device")


def test_read_text_bounded_utf8_with_line_and_column(tmp_path):
    import pickle

    from khepsim.textfile import MissingFileError, TextFileError, read_text

    path = tmp_path / "t.txt"
    path.write_bytes(b"\xef\xbb\xbfline one\nz\xc3\xa9ro \xff")  # BOM, e acute, bad byte
    with pytest.raises(TextFileError) as info:
        read_text(path, what="a test file", max_bytes=100)
    assert str(info.value) == f"{path}:2:6: expected UTF-8 text, got the byte 0xff"
    assert pickle.loads(pickle.dumps(info.value)).args == info.value.args
    path.write_bytes("\ufeffcaf\u00e9".encode())
    assert read_text(path, what="a test file", max_bytes=100) == "caf\u00e9"  # BOM dropped
    with pytest.raises(TextFileError, match="expected a test file of at most 4 bytes, got 8"):
        read_text(path, what="a test file", max_bytes=4)
    with pytest.raises(MissingFileError) as missing:
        read_text(tmp_path / "none", what="a test file", max_bytes=4)
    assert isinstance(missing.value, FileNotFoundError) and isinstance(missing.value, ValueError)


def test_a_maze_file_over_its_cap_is_refused_before_reading(tmp_path):
    from khepsim.micromouse import MAX_MAZE_BYTES, MicromouseError, from_micromouse

    path = tmp_path / "big.txt"
    path.write_text("o" * (MAX_MAZE_BYTES + 1))
    with pytest.raises(MicromouseError, match="at most 256 KiB"):
        from_micromouse(path)


def _walls_world(walls: list) -> dict:
    return {"name": "big", "walls": walls, "start": {"x": 5, "y": 5, "heading_deg": 0},
            "goal": {"x": 5, "y": 5, "radius": 5}}


@pytest.mark.parametrize("walls, got", [
    ([{"segment": [[i, 0], [i, 10]]} for i in range(60_000)], "60000 wall entries"),
    ([{"polyline": [[i % 7, i] for i in range(100_000)]}], "99999 segments"),
])
def test_too_many_walls_under_the_byte_cap_are_refused_before_the_slow_checks(tmp_path,
                                                                              walls, got):
    path = tmp_path / "big.json"
    path.write_text(json.dumps(_walls_world(walls), separators=(",", ":")))
    assert path.stat().st_size < MAX_WORLD_BYTES
    start = time.perf_counter()
    rc, _, err = call(run_cli.main, ["--world", str(path), "--out", str(tmp_path / "x.png")])
    one_error(rc, err, "--world", "$.walls", f"at most {MAX_SEGMENTS}", got)
    assert time.perf_counter() - start < 5  # it took 75-85 s


def test_a_world_at_the_wall_cap_pretty_printed_fits_the_byte_cap():
    coord = -12345.678901234567  # 17 significant digits, as far out as sensible
    walls = [{"segment": [[coord, coord], [coord, coord]]}] * MAX_SEGMENTS
    gates = [{"from": [coord, coord], "to": [coord, coord]}] * 100
    text = json.dumps({**_walls_world(walls), "checkpoints": gates, "description": "d" * 1000},
                      indent=4)
    assert len(text.encode()) < MAX_WORLD_BYTES


# ---------------------------------------------------------------- 5. sealed worlds
def _sealed_arena(tmp_path: Path, gap_mm: float = 0.0) -> Path:
    """The arena with a 200 mm box round its goal, its lower side open ``gap_mm``."""
    data = json.loads(ARENA.read_text())
    gx, gy = data["goal"]["x"], data["goal"]["y"]
    x0, x1, y0, y1 = gx - 100, gx + 100, gy - 100, gy + 100
    data["walls"].append({"polyline": [[gx - gap_mm / 2, y0], [x0, y0], [x0, y1], [x1, y1],
                                       [x1, y0], [gx + gap_mm / 2, y0]]})
    path = tmp_path / "sealed.json"
    path.write_text(json.dumps(data))
    return path


def test_show_lists_a_sealed_goal_as_a_warning_and_run_warns_once(tmp_path):
    path = _sealed_arena(tmp_path)
    rc, out, err = call(show_cli.main, [str(path), "--out", str(tmp_path / "s.png")])
    warnings = [ln for ln in out.splitlines() if ln.startswith("warning:")]
    assert rc == 0 and len(warnings) == 1 and "$.goal" in warnings[0], out
    assert "sealed off" in warnings[0]
    rc, out, err = call(run_cli.main, ["--world", str(path), "--steps", "3", "--moments", "0",
                                       "--out", str(tmp_path / "r.png")])
    assert rc == 0 and err.count("warning:") == 1 and "$.goal" in err


def test_a_gap_the_robot_fits_through_is_no_warning(tmp_path):
    world = load_world(_sealed_arena(tmp_path, gap_mm=2 * KHEPERA_RADIUS_MM + 5))
    assert reach_problems(world) == []
    world = load_world(_sealed_arena(tmp_path, gap_mm=2 * KHEPERA_RADIUS_MM - 10))
    assert [p.json_path for p in reach_problems(world)] == ["$.goal"]


def test_a_gate_sealed_off_is_named():
    walls = [[[0, 0], [1000, 0]], [[1000, 0], [1000, 400]], [[1000, 400], [0, 400]],
             [[0, 400], [0, 0]], [[500, 0], [500, 400]]]  # a wall across the middle
    world = World("halves", walls, Pose(100, 200, 0), [[[200, 0], [200, 400]],
                                                        [[700, 0], [700, 400]]],
                  Goal(900, 200, 40))
    assert [p.json_path for p in reach_problems(world)] == ["$.checkpoints[1]", "$.goal"]


@pytest.mark.parametrize("path", sorted((ROOT / "worlds").glob("*.json")), ids=lambda p: p.stem)
def test_no_shipped_world_is_sealed_and_the_check_is_fast(path):
    world = load_world(path)
    start = time.perf_counter()
    assert reach_problems(world) == []
    assert time.perf_counter() - start < 0.2


@settings(max_examples=25, deadline=None)
@given(size=st.integers(400, 1500), at=st.floats(0.2, 0.8),
       gap=st.one_of(st.floats(0, 2 * KHEPERA_RADIUS_MM - 12),
                     st.floats(2 * KHEPERA_RADIUS_MM + 12, 200)))
def test_a_wall_across_the_arena_seals_the_goal_unless_its_gap_fits_the_robot(size, at, gap):
    """A wall across a square arena, with a gap: the goal beyond it is reachable exactly
    when the gap is wider than the robot (beyond a few cells of raster tolerance)."""
    y = at * size
    walls = [[[0, 0], [size, 0]], [[size, 0], [size, size]], [[size, size], [0, size]],
             [[0, size], [0, 0]], [[size / 2, 0], [size / 2, y - gap / 2]],
             [[size / 2, y + gap / 2], [size / 2, size]]]
    walls = [w for w in walls if w[0] != w[1]]
    world = World("gap", walls, Pose(size / 4, size / 2, 0), np.zeros((0, 2, 2)),
                  Goal(3 * size / 4, size / 2, 30))
    assert 4 * cell_mm(world) <= 12
    sealed = [p.json_path for p in reach_problems(world)] == ["$.goal"]
    assert sealed == (gap < 2 * KHEPERA_RADIUS_MM)


# ---------------------------------------------------------------- 6. episode arguments
@pytest.mark.parametrize("kwargs, needle", [
    ({"steps": -5}, "steps: expected an integer from 0 to 1000000"),
    ({"steps": 10**20}, "steps: expected an integer from 0 to 1000000"),
    ({"steps": 2.5}, "steps: expected an integer"),
    ({"seed": -1}, "seed: expected an integer from 0 to"),
    ({"seed": 2**64}, "seed: expected an integer from 0 to"),
    ({"start": [np.nan, 65, 0]}, "start: expected a finite pose"),
    ({"start": [100, 65, np.inf]}, "start: expected a finite pose"),
    ({"start": [100, 65]}, "start: expected a pose (3,)"),
    ({"start": [100, 65, 1j]}, "start: expected real"),
])
def test_simulate_names_the_bad_argument(kwargs, needle):
    with pytest.raises(ValueError) as info:
        simulate(load_world(CORRIDOR), Braitenberg(), **{"steps": 5, **kwargs})
    assert needle in str(info.value)


@pytest.mark.parametrize("seeds, needle", [([0, -1], "seeds[1]: expected an integer"),
                                           ([], "seeds: expected one seed per robot")])
def test_populations_and_simulations_name_the_bad_seed(seeds, needle):
    world = load_world(CORRIDOR)
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        simulate_population(world, lambda r: np.zeros((len(r), 2)), seeds, 5)
    with pytest.raises(ValueError):
        Simulation(world, seeds)
    with pytest.raises(ValueError, match=r"start\[1\]: expected a finite pose"):
        Simulation(world, [0, 1], start=[[100, 65, 0], [np.nan, 65, 0]])


# ---------------------------------------------------------------- 7. wording, 8. parsers
def test_plural():
    assert plural(1, "checkpoint") == "1 checkpoint"
    assert plural(0, "rule") == "0 rules"
    assert plural(2, "collision step") == "2 collision steps"
    assert plural(3, "body", "bodies") == "3 bodies"


def test_run_show_and_the_plot_title_count_checkpoints_alike(tmp_path):
    world = load_world("training")
    assert world.checkpoints_text(14) == "14/16 checkpoints (15 gates + the goal)"
    rc, out, _ = call(show_cli.main, ["training", "--out", str(tmp_path / "t.png")])
    assert rc == 0 and "16 checkpoints (15 gates + the goal)" in out
    rc, out, _ = call(run_cli.main, ["--world", "training", "--steps", "1", "--moments", "0",
                                     "--out", str(tmp_path / "r.png")])
    assert rc == 0 and "0/16 checkpoints (15 gates + the goal)" in out
    assert "1 step," in out and "0 collision steps" in out
    from khepsim.plot import plot_trace

    fig = plot_trace(world, simulate(world, Braitenberg(), steps=1), moments=0)
    assert "0/16 checkpoints (15 gates + the goal)" in fig.axes[0].get_title()
    matplotlib.pyplot.close(fig)


def test_a_world_without_gates_counts_the_goal_alone():
    world = World("open", [[[0, 0], [100, 0]]], Pose(50, 50, 0), np.zeros((0, 2, 2)),
                  Goal(50, 80, 10))
    assert world.checkpoints_text(1) == "1/1 checkpoint (the goal)"


@pytest.mark.parametrize("factory", [run_cli.build_parser, show_cli._parser, maze_cli._parser,
                                     import_cli._parser, analyze_cli.build_parser])
def test_every_command_parses_with_the_one_line_parser(factory):
    assert isinstance(factory(), OneLineParser)
