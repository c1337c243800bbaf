"""Animations of an episode: the robot with its IR rays, a fading trail, and a caption.

``animate_trace`` writes an animated GIF (Pillow) or, where ffmpeg is installed, an MP4.
``Scene`` is the reusable picture behind it (and behind the Gymnasium environment's
frames): the static world is drawn once and only the moving artists change per frame.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402

from .atomic import atomic_path  # noqa: E402
from .robot import Khepera  # noqa: E402
from .sensors import RayCaster  # noqa: E402
from .sim import STEP_S, Trace  # noqa: E402
from .world import World  # noqa: E402
from .worldplot import draw_world  # noqa: E402

#: Frames an animation gets at most when no stride is given (GIF size and render time).
MAX_AUTO_FRAMES = 300
_DPI = 100
_BODY, _TOUCH = "tab:blue", "tab:red"


class AnimationError(RuntimeError):
    """An animation that cannot be written (unknown format, ffmpeg missing)."""


def frame_steps(n_steps: int, stride: int) -> np.ndarray:
    """The control steps shown as frames: 0, stride, 2 stride, ... and always the last one."""
    if n_steps < 1:
        raise ValueError("an animation needs at least one step")
    if stride < 1:
        raise ValueError(f"stride must be at least 1, got {stride}")
    steps = np.arange(0, n_steps, stride)
    return steps if steps[-1] == n_steps - 1 else np.append(steps, n_steps - 1)


def default_stride(n_steps: int) -> int:
    """The smallest stride that keeps an animation of n_steps within MAX_AUTO_FRAMES."""
    return max(1, math.ceil(n_steps / MAX_AUTO_FRAMES))


class Scene:
    """A world picture with an updatable robot, rays, fading trail, step counter and label.

    Args:
        world: the maze (mm).
        robot: body and sensor geometry (default ``Khepera()``).
        caster: a RayCaster for this world and robot, if one exists already (they cost
            about 0.2 s to build for a large maze).
        width_px: frame width in pixels; the height follows the world's aspect (even, so
            that video encoders accept it).
        trail: control steps of trail behind the robot, fading out; None for the whole path.
        title: text at the top (default: the world's name).
    """

    def __init__(self, world: World, robot: Khepera | None = None, *,
                 caster: RayCaster | None = None, width_px: int = 640,
                 trail: int | None = 300, title: str | None = None) -> None:
        self.world = world
        self.robot = robot or Khepera()
        self.caster = caster or RayCaster(world, self.robot)
        self.trail = trail
        self._origins, self._angles = self.robot.ray_geometry()
        self.fig = plt.figure(dpi=_DPI)
        ax = self.fig.add_axes((0.0, 0.0, 1.0, 1.0))
        draw_world(ax, world, robot=self.robot)
        ax.set_axis_off()
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        width_px = 2 * max(80, int(width_px) // 2)
        height_px = 2 * max(40, round(width_px * (y1 - y0) / (x1 - x0) / 2))
        self.fig.set_size_inches(width_px / _DPI, height_px / _DPI)
        self.ax = ax
        self._trail = LineCollection([], linewidths=1.8, zorder=6)
        self._rays = LineCollection([], zorder=7)
        ax.add_collection(self._trail)
        ax.add_collection(self._rays)
        self._body = plt.Circle((0, 0), self.robot.radius_mm, fill=False, color=_BODY, lw=1.5,
                                zorder=8)
        ax.add_patch(self._body)
        (self._heading,) = ax.plot([], [], color=_BODY, lw=1.5, zorder=8)
        box = {"boxstyle": "round,pad=0.3", "fc": "white", "ec": "0.6", "alpha": 0.85}
        self._clock = ax.text(0.99, 0.99, "", transform=ax.transAxes, ha="right", va="top",
                              fontsize=8, family="monospace", bbox=box, zorder=9)
        self._label = ax.text(0.01, 0.99, "", transform=ax.transAxes, ha="left", va="top",
                              fontsize=9, bbox=box, zorder=9, visible=False)
        ax.text(0.5, 0.005, title if title is not None else world.name,
                transform=ax.transAxes, ha="center", va="bottom", fontsize=8, color="0.3")
        self._grey, self._red = np.array(to_rgba("0.65")), np.array(to_rgba(_TOUCH))
        self._moving = (self._trail, self._rays, self._body, self._heading, self._clock,
                        self._label)
        for artist in self._moving:
            artist.set_animated(True)  # left out of canvas.draw(), drawn per frame by rgb()
        self._background = None

    @property
    def size_px(self) -> tuple[int, int]:
        """(width, height) of a frame in pixels."""
        w, h = self.fig.canvas.get_width_height()
        return int(w), int(h)

    def ray_distances(self, poses: np.ndarray) -> np.ndarray:
        """Distances (F, 8 * rays) mm along every IR ray from poses (F, 3), capped at range."""
        return self.caster.ray_distances(np.asarray(poses, dtype=float).reshape(-1, 3))

    def update(self, path: np.ndarray, step: int, *, touching: bool = False,
               label: str | None = None, rays: np.ndarray | None = None) -> None:
        """Show the robot at the last pose of ``path`` (k, 3) (mm, deg) at control step ``step``.

        touching: draw the body red (it touches a wall in this step).
        label: text for the top-left corner (None hides it).
        rays: this pose's ray distances (8 * rays,) mm, if already computed.
        """
        path = np.asarray(path, dtype=float).reshape(-1, 3)
        x, y, h = path[-1]
        th = math.radians(h)
        color = _TOUCH if touching else _BODY
        self._body.center = (x, y)
        self._body.set_color(color)
        r = self.robot.radius_mm
        self._heading.set_data([x, x + r * math.cos(th)], [y, y + r * math.sin(th)])
        self._heading.set_color(color)
        self._draw_rays(path[-1], self.ray_distances(path[-1])[0] if rays is None else rays)
        self._draw_trail(path[:, :2])
        self._clock.set_text(f"step {step:5d}  {step * STEP_S:6.1f} s")
        self._label.set_visible(bool(label))
        self._label.set_text(label or "")

    def _draw_rays(self, pose: np.ndarray, dist: np.ndarray) -> None:
        x, y, h = pose
        th = math.radians(h)
        c, s = math.cos(th), math.sin(th)
        ox = x + c * self._origins[:, 0] - s * self._origins[:, 1]
        oy = y + s * self._origins[:, 0] + c * self._origins[:, 1]
        ex, ey = ox + dist * np.cos(th + self._angles), oy + dist * np.sin(th + self._angles)
        hit = dist < self.robot.sensor_model.range_mm
        self._rays.set_segments(np.stack([np.c_[ox, oy], np.c_[ex, ey]], axis=1))
        self._rays.set_color(np.where(hit[:, None], self._red, self._grey))
        self._rays.set_linewidth(np.where(hit, 0.9, 0.5))

    def _draw_trail(self, xy: np.ndarray) -> None:
        if self.trail is not None:
            xy = xy[-(self.trail + 1):]
        if len(xy) < 2:
            self._trail.set_segments([])
            return
        segs = np.stack([xy[:-1], xy[1:]], axis=1)
        colors = np.tile(np.array(to_rgba("tab:green")), (len(segs), 1))
        # older segments fade out; with a bounded trail the oldest is nearly transparent
        span = self.trail if self.trail is not None else len(segs)
        age = np.arange(len(segs))[::-1]
        colors[:, 3] = np.clip(1.0 - age / max(span, 1), 0.05, 1.0)
        self._trail.set_segments(segs)
        self._trail.set_color(colors)

    def rgb(self) -> np.ndarray:
        """The current frame as (H, W, 3) uint8."""
        canvas = self.fig.canvas
        # blitting: the static world is rendered once, then only the moving artists
        if self._background is None:
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)
        canvas.restore_region(self._background)
        for artist in self._moving:
            self.fig.draw_artist(artist)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        plt.close(self.fig)


class _GifWriter(animation.PillowWriter):
    """PillowWriter that takes blitted frames from a Scene and shares one palette.

    PillowWriter redraws the whole figure per frame and lets Pillow pick a palette per
    frame; both dominate the time of a long animation. Frames here are quantized to one
    palette computed from a sample of them (the pictures have few colours).
    """

    def __init__(self, scene: Scene, fps: int) -> None:
        super().__init__(fps=fps)
        self._scene = scene

    def grab_frame(self, **savefig_kwargs) -> None:
        self._frames.append(self._scene.rgb())

    def finish(self) -> None:
        from PIL import Image

        frames = self._frames
        sample = frames[:: max(1, len(frames) // 8)][:8] + [frames[-1]]
        palette = Image.fromarray(np.concatenate(sample, axis=0)).quantize(
            colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE)
                  for f in frames]
        images[0].save(self.outfile, save_all=True, append_images=images[1:],
                       duration=int(1000 / self.fps), loop=0)


def check_format(path: str | Path) -> None:
    """Raise AnimationError unless ``path`` ends in .gif, or in .mp4 with ffmpeg installed."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise AnimationError(f"{path}: unknown animation format {suffix!r}; use .gif or .mp4")
    if suffix == ".mp4" and not animation.FFMpegWriter.isAvailable():
        raise AnimationError(
            f"{path}: writing MP4 needs ffmpeg, which was not found (matplotlib looks for "
            f"{matplotlib.rcParams['animation.ffmpeg_path']!r}); install ffmpeg or write "
            f"a .gif instead")


def _writer(path: Path, fps: int, scene: Scene) -> animation.AbstractMovieWriter:
    if path.suffix.lower() == ".gif":
        return _GifWriter(scene, fps)
    # yuv420p: the pixel format every player decodes (libx264 defaults to 4:4:4 for RGB)
    return animation.FFMpegWriter(fps=fps, extra_args=["-pix_fmt", "yuv420p"])


def animate_trace(world: World, trace: Trace, path: str | Path,
                  labels: Sequence[str] | None = None, fps: int = 20, stride: int | None = None,
                  trail: int | None = 300, *, robot: Khepera | None = None,
                  title: str | None = None, width_px: int = 640) -> Path:
    """Write an animation of one episode to ``path`` (.gif, or .mp4 with ffmpeg); returns it.

    Args:
        world: the world the trace was run in.
        trace: the episode (needs its per-step records: T = len(trace.pose) >= 1).
        path: the output file; written atomically (a temporary file, then renamed).
        labels: one caption per control step (T strings), shown in the top-left corner.
        fps: frames per second of the animation.
        stride: control steps per frame; frames show steps 0, stride, ... and the last one
            (see ``frame_steps``). Default: the smallest stride giving at most
            MAX_AUTO_FRAMES frames.
        trail: control steps of fading trail behind the robot; None for the whole path.
        robot: the robot the trace was run with (default ``Khepera()``): its geometry draws
            the body and rays.
        title: text at the bottom (default: the world's name).
        width_px: frame width in pixels.

    Raises:
        AnimationError: the suffix is neither .gif nor .mp4, or .mp4 without ffmpeg.
        ValueError: an empty trace, labels of the wrong length, fps or stride below 1.
    """
    path = Path(path)
    n = len(trace.pose)
    if labels is not None and len(labels) != n:
        raise ValueError(f"labels must have one entry per step ({n}), got {len(labels)}")
    if fps < 1:
        raise ValueError(f"fps must be at least 1, got {fps}")
    steps = frame_steps(n, default_stride(n) if stride is None else stride)
    check_format(path)
    touching = np.asarray(trace.touching, dtype=bool)
    scene = Scene(world, robot, width_px=width_px, trail=trail, title=title)
    try:
        writer = _writer(path, fps, scene)
        rays = scene.ray_distances(trace.pose[steps])  # all frames' rays in one call
        # not writer.saving(): it would finish (encode) a half-made animation on an error
        with atomic_path(path) as tmp, matplotlib.rc_context({"savefig.bbox": None}):
            writer.setup(scene.fig, tmp, dpi=_DPI)
            try:
                for k, t in enumerate(steps):
                    # pose t is where step t - 1 ended: colour the body by that step's contact
                    hit = bool(touching[t - 1]) if t > 0 else False
                    scene.update(trace.pose[: t + 1], int(t), touching=hit,
                                 label=None if labels is None else str(labels[t]),
                                 rays=rays[k])
                    writer.grab_frame()
            except BaseException:
                if not isinstance(writer, _GifWriter):
                    with contextlib.suppress(Exception):
                        writer.finish()  # stops ffmpeg; atomic_path removes the partial file
                raise
            writer.finish()
    finally:
        scene.close()
    return path
