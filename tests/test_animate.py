"""Animations: GIF frames, labels, formats, atomic writes, and the run.py command line."""

from __future__ import annotations

import time

import numpy as np
import pytest
from matplotlib import animation
from PIL import Image, ImageChops

import khepsim.animate as anim
import worlds
from khepsim import Braitenberg, load_world, simulate
from khepsim.animate import AnimationError, animate_trace, default_stride, frame_steps
from khepsim.run import main as run_main

CORRIDOR = worlds.path("corridor")


@pytest.fixture(scope="module")
def world():
    return load_world(CORRIDOR)


@pytest.fixture(scope="module")
def trace(world):
    return simulate(world, Braitenberg(), steps=60, seed=2)


def frames(path) -> list[np.ndarray]:
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")))
        return out


def test_frame_steps():
    assert frame_steps(10, 3).tolist() == [0, 3, 6, 9]
    assert frame_steps(11, 3).tolist() == [0, 3, 6, 9, 10]  # the last step is always shown
    assert frame_steps(1, 5).tolist() == [0]
    assert len(frame_steps(2000, default_stride(2000))) <= anim.MAX_AUTO_FRAMES
    assert default_stride(100) == 1
    with pytest.raises(ValueError):
        frame_steps(0, 1)


def test_gif_has_one_frame_per_shown_step(world, trace, tmp_path):
    out = animate_trace(world, trace, tmp_path / "a.gif", stride=7, fps=10)
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.n_frames == len(frame_steps(len(trace.pose), 7)) == 10
        assert im.info["duration"] == 100  # ms per frame at 10 fps
    assert [p.name for p in tmp_path.iterdir()] == ["a.gif"]  # the temporary is gone


def test_labels_are_drawn(world, trace, tmp_path):
    labels = [f"rules 2+7 / turn right {t}" for t in range(len(trace.pose))]
    plain = frames(animate_trace(world, trace, tmp_path / "plain.gif", stride=20))
    labelled = frames(animate_trace(world, trace, tmp_path / "lab.gif", labels, stride=20))
    assert len(plain) == len(labelled)
    for a, b in zip(plain, labelled, strict=True):
        diff = np.any(a != b, axis=2)
        assert diff.any()
        # the label sits in the top-left corner
        rows, cols = np.nonzero(diff)
        assert rows.min() < a.shape[0] / 2 and cols.min() < a.shape[1] / 2


def test_wrong_number_of_labels(world, trace, tmp_path):
    with pytest.raises(ValueError, match="one entry per step"):
        animate_trace(world, trace, tmp_path / "a.gif", labels=["x"])


def test_unknown_format(world, trace, tmp_path):
    with pytest.raises(AnimationError, match=".gif or .mp4"):
        animate_trace(world, trace, tmp_path / "a.avi")


def test_mp4_without_ffmpeg_says_so(world, trace, tmp_path, monkeypatch):
    monkeypatch.setattr(animation.FFMpegWriter, "isAvailable", classmethod(lambda cls: False))
    with pytest.raises(AnimationError, match="ffmpeg"):
        animate_trace(world, trace, tmp_path / "a.mp4")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not animation.FFMpegWriter.isAvailable(), reason="ffmpeg is not installed")
def test_mp4_with_ffmpeg(world, trace, tmp_path):
    out = animate_trace(world, trace, tmp_path / "a.mp4", stride=5)
    assert out.stat().st_size > 0


def test_failed_write_leaves_the_old_file(world, trace, tmp_path, monkeypatch):
    out = tmp_path / "a.gif"
    out.write_bytes(b"old")

    def broken(self, *args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(anim.Scene, "update", broken)
    with pytest.raises(RuntimeError, match="boom"):
        animate_trace(world, trace, out)
    assert out.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.gif"]


def test_a_long_trace_renders_quickly(tmp_path):
    world = load_world(worlds.path("training"))
    trace = simulate(world, Braitenberg(), steps=2000, seed=1, stop_at_goal=False)
    start = time.perf_counter()
    out = animate_trace(world, trace, tmp_path / "long.gif")
    seconds = time.perf_counter() - start
    with Image.open(out) as im:
        assert im.n_frames == len(frame_steps(2000, default_stride(2000)))
    assert seconds < 30, f"2000 steps took {seconds:.1f} s"


def test_touching_body_is_drawn_red(world, tmp_path):
    # push into the start wall behind the robot: the body turns red
    trace = simulate(world, lambda r: (-10.0, -10.0), steps=30, seed=0, noise=False)
    assert trace.touching.any()
    last = frames(animate_trace(world, trace, tmp_path / "t.gif", stride=29))[-1]
    red = (last[..., 0] > 180) & (last[..., 1] < 90) & (last[..., 2] < 90)
    assert red.sum() > 20


def test_run_writes_a_gif(tmp_path, capsys):
    out = tmp_path / "run.gif"
    assert run_main(["--world", str(CORRIDOR), "--steps", "40", "--stride", "5",
                     "--fps", "5", "--out", str(out)]) == 0
    with Image.open(out) as im:
        assert im.n_frames == len(frame_steps(40, 5)) == 9
        assert im.info["duration"] == 200
    assert str(out) in capsys.readouterr().out


class Labelled(Braitenberg):
    """A controller that explains itself, as the analysis module's will."""

    def step_labels(self, trace):
        return [f"state {t % 3}" for t in range(len(trace.pose))]


def test_run_passes_the_controllers_step_labels(tmp_path, monkeypatch):
    seen = {}
    real = anim.animate_trace

    def spy(world, trace, path, labels=None, **kwargs):
        seen["labels"] = labels
        return real(world, trace, path, labels, **kwargs)

    monkeypatch.setattr(anim, "animate_trace", spy)
    monkeypatch.setattr("khepsim.run.resolve_controller", lambda spec: Labelled())
    out = tmp_path / "lab.gif"
    assert run_main(["--world", str(CORRIDOR), "--steps", "12", "--out", str(out)]) == 0
    assert seen["labels"] == [f"state {t % 3}" for t in range(12)]
    plain = tmp_path / "plain.gif"
    monkeypatch.setattr("khepsim.run.resolve_controller", lambda spec: Braitenberg())
    assert run_main(["--world", str(CORRIDOR), "--steps", "12", "--out", str(plain)]) == 0
    assert seen["labels"] is None
    with Image.open(out) as a, Image.open(plain) as b:
        assert ImageChops.difference(a.convert("RGB"), b.convert("RGB")).getbbox() is not None


def test_run_mp4_without_ffmpeg_fails_cleanly(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(animation.FFMpegWriter, "isAvailable", classmethod(lambda cls: False))
    assert run_main(["--world", str(CORRIDOR), "--out", str(tmp_path / "a.mp4")]) == 2
    assert "ffmpeg" in capsys.readouterr().err


def test_run_still_writes_png(tmp_path):
    out = tmp_path / "run.png"
    assert run_main(["--world", str(CORRIDOR), "--steps", "20", "--out", str(out)]) == 0
    with Image.open(out) as im:
        assert im.format == "PNG"


def test_a_real_fuzzy_controller_animates_with_the_rules_that_fire(tmp_path, monkeypatch):
    """Issue 23: a GIF of any fuzzy controller crashed on an import the move of the
    analysis left behind; fake controllers could not catch it."""
    from controllers import load_controller

    seen = {}
    real = anim.animate_trace

    def spy(world, trace, path, labels=None, **kwargs):
        seen["trace"], seen["labels"] = trace, labels
        return real(world, trace, path, labels, **kwargs)

    monkeypatch.setattr(anim, "animate_trace", spy)
    out = tmp_path / "table2.gif"
    assert run_main(["--world", str(CORRIDOR), "--controller", "table2", "--steps", "60",
                     "--stride", "6", "--out", str(out)]) == 0
    with Image.open(out) as im:
        assert im.n_frames == len(frame_steps(60, 6))
    trace, labels = seen["trace"], seen["labels"]
    firing = load_controller("table2").firing_strength(trace.readings)
    assert len(labels) == len(trace.pose) == len(firing)
    for label, row in zip(labels, firing, strict=True):
        # each step's caption names exactly the rules whose firing strength is above 0
        fired = np.flatnonzero(row > 0) + 1  # rules are numbered from 1
        want = "rules " + "+".join(map(str, fired)) if len(fired) else "no rule"
        assert label.split(" / ")[0] == want, (label, row)
    assert any("+" in label for label in labels) or len({*labels}) > 1
