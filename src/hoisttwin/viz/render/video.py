"""Off-screen animations of a run: the frame loop, the MP4 file and its report.

The run is simulated (or read back) first; rendering never steps the physics. For every
video frame the scene model's joints are set from the result's columns, interpolated in time
(q1 = ``stator_vertical_m``, q2 = ``stator_angle_rad``, q3 = ``rotor_angle_rad``,
q4 = ``car_position_m``, q5 = ``counterweight_position_m``;
:func:`~hoisttwin.viz.render.scene.drawn_coordinates`), ``mj_fwdPosition`` places the bodies,
cameras and drawn ropes, and MuJoCo's off-screen framebuffer is read back
(:class:`~hoisttwin.viz.render.scene.SceneRenderer`).
The trace panel and the labels are painted over it (:mod:`hoisttwin.viz.render.overlay`).
Frames go to ffmpeg (``imageio-ffmpeg``'s binary) through ``mediapy``.
"""

from __future__ import annotations

import math
import os
import resource
import secrets
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hoisttwin.logs import progress_logger
from hoisttwin.params import ParameterError
from hoisttwin.viz.render.gl import gl_backend
from hoisttwin.viz.render.overlay import Glyphs, TracePanel, deformation_label, draw_labels
from hoisttwin.viz.render.scene import (
    SceneRenderer,
    check_cameras,
    drawn_coordinates,
    layout_views,
    rope_mark_angle,
    scene_spec,
    scene_width,
)
from hoisttwin.viz.render.settings import (
    DEFAULT_CAMERA,
    DEFAULT_FPS,
    DEFAULT_INSET,
    DEFAULT_SIZE,
    check_scalars,
    check_size,
)

if TYPE_CHECKING:
    from hoisttwin.plant.result import RunResult

__all__ = ["Animation", "RenderReport", "render_video", "benchmark_render"]

#: ffmpeg settings: x264 "veryfast" takes about half the CPU time of the default "medium" on
#: these frames for a file ~15 % larger (docs/rendering.md); crf 23 is x264's default.
_FFMPEG_ARGS = ("-preset", "veryfast", "-tune", "animation")
_CRF = 23.0


@dataclass
class _Timer:
    """Wall time per stage, s."""

    seconds: dict[str, float] = field(default_factory=dict)

    def add(self, stage: str, t0: float) -> float:
        """Add the time since ``t0`` (``perf_counter``) to ``stage``; return now, the next t0."""
        now = time.perf_counter()
        self.seconds[stage] = self.seconds.get(stage, 0.0) + now - t0
        return now


class Animation:
    """The frames of a run: the scene beside the trace panel.

    The scene part holds, from left to right, a strip with the whole shaft (camera
    ``shaft``, orthographic), the main camera, and a picture-in-picture inset in the main
    view's top-right corner (:func:`~hoisttwin.viz.render.scene.layout_views`).

    Parameters
    ----------
    result : RunResult
        The run to show (any backend, or read back with :func:`~hoisttwin.io.runs.load_run`).
    start_s : float, optional
        Time of the first frame, s (default: the run's start).
    duration_s : float, optional
        Animated time, s (default: to the end of the run); frames = round(duration·fps).
    fps : float
        Frames per second of the video.
    size : tuple of int
        Frame (width, height), px; even numbers (H.264 with 4:2:0 chroma).
    camera : str
        Main camera (:data:`~hoisttwin.viz.render.settings.CAMERAS`, or any camera of the
        scene).
    inset : str or None
        Picture-in-picture camera, or None.
    strip : bool
        Show the whole-shaft strip.
    exaggerate : float
        Deformation scale X of :func:`~hoisttwin.viz.render.scene.drawn_coordinates`.

    Raises
    ------
    ParameterError
        On a window outside the run, a bad size, fps, camera or scale.
    GLBackendError
        If no OpenGL backend renders.
    """

    def __init__(self, result: RunResult, *, start_s: float | None = None,
                 duration_s: float | None = None, fps: float = DEFAULT_FPS,
                 size: tuple[int, int] = DEFAULT_SIZE, camera: str = DEFAULT_CAMERA,
                 inset: str | None = DEFAULT_INSET, strip: bool = True,
                 exaggerate: float = 1.0) -> None:
        self.timer = _Timer()
        t_setup = time.perf_counter()
        t = result.time_s
        t_first, t_last = float(t[0]), float(t[-1])
        start = t_first if start_s is None else float(start_s)
        _check_window(start, duration_s, t_first, t_last)
        duration = t_last - start if duration_s is None else float(duration_s)
        check_scalars(fps, exaggerate)
        n = int(round(duration * fps))
        if n < 1:
            raise ParameterError(f"duration = {duration:g} s at {fps:g} fps: fewer than one frame")
        width, height = check_size(size)
        self.result, self.fps, self.exaggerate = result, float(fps), float(exaggerate)
        self.start_s, self.duration_s = start, duration
        self.n_frames = n
        self.times_s = np.minimum(start + np.arange(n) / fps, t_last)
        self.width, self.height = width, height
        self.backend, self.renderer_name = gl_backend()

        sc = result.scenario
        self.spec = scene_spec(sc.params, sc.load_kg, (width, height))
        self.model = self.spec.compile()
        check_cameras({self.model.camera(i).name for i in range(self.model.ncam)},
                      camera, inset)
        self.camera, self.inset = camera, inset if inset != camera else None
        self.q = drawn_coordinates(result, self.times_s, exaggerate)
        self.rope_angle = rope_mark_angle(result, self.times_s)
        self.scene_w = scene_width(width)
        self.views = layout_views(self.scene_w, height, camera, self.inset, strip)

        title = f"{sc.label}, {result.model} model"
        self.panel = TracePanel(result, self.times_s, width - self.scene_w, height, title)
        self.label_font = Glyphs(15.0 * height / 720.0)
        self.scene = SceneRenderer(self.model, self.views, self.scene_w, height, self.backend)
        self.data = self.scene.data
        if self.renderer_name == "?":
            self.renderer_name = self.scene.renderer
        self.timer.add("setup", t_setup)

    @property
    def deformation_label(self) -> str:
        """The frame's statement of the deformation scale."""
        return deformation_label(self.exaggerate)

    def frame(self, k: int, out: np.ndarray | None = None) -> np.ndarray:
        """Frame ``k`` (0 ≤ k < n_frames) as an RGB array of shape (height, width, 3)."""
        if out is None:
            out = np.empty((self.height, self.width, 3), np.uint8)
        t0 = time.perf_counter()
        scene = self.scene.render(self.q[k], out[:, :self.scene_w], self.rope_angle[k])
        t0 = self.timer.add("render", t0)
        draw_labels(scene, self.views, self.camera, self.inset, self.label_font,
                    self.deformation_label)
        self.panel.draw(out[:, self.scene_w:], k, float(self.times_s[k]))
        self.timer.add("panel", t0)
        return out

    def close(self) -> None:
        """Free the GL context."""
        self.scene.close()

    def __enter__(self) -> Animation:
        """The animation itself; ``with`` frees its GL context at the end."""
        return self

    def __exit__(self, *exc: Any) -> None:
        """Free the GL context."""
        self.close()


def _check_window(start: float, duration: float | None, t_first: float, t_last: float) -> None:
    """Refuse an animated window (s) that is not within the run's span [t_first, t_last]."""
    if not (math.isfinite(start) and t_first - 1e-9 <= start < t_last):
        raise ParameterError(f"start time = {start!r} s: expected {t_first:g} ≤ start < "
                             f"{t_last:g} s (the run's time span)")
    if duration is not None:
        if not (math.isfinite(duration) and duration > 0.0):
            raise ParameterError(f"duration = {duration!r} s: expected a number > 0")
        if start + duration > t_last + 1e-9:
            raise ParameterError(f"start + duration = {start + duration:g} s: expected ≤ "
                                 f"{t_last:g} s (the end of the run)")


@dataclass
class RenderReport:
    """What :func:`render_video` did.

    Attributes
    ----------
    path : Path
        The video.
    stills : list of Path
        PNG stills written next to it.
    frames : int
        Frames written.
    fps : float
        Frames per second.
    size : tuple of int
        (width, height), px.
    backend : str
        ``MUJOCO_GL`` used, with the OpenGL renderer.
    seconds : dict
        Wall time per stage, s: ``simulation`` (if the caller ran one), ``setup``, ``render``
        (scene update, GL rendering, read-back), ``panel`` (composition, traces, text),
        ``encode`` (handing frames to ffmpeg, blocking while it is busy), ``finish`` (ffmpeg
        flushing), ``stills`` and ``total``; ``ffmpeg_cpu`` is ffmpeg's CPU time.
    """

    path: Path
    stills: list[Path]
    frames: int
    fps: float
    size: tuple[int, int]
    backend: str
    seconds: dict[str, float]

    @property
    def frames_per_second(self) -> float:
        """Frames produced per second of wall time (simulation and loading excluded)."""
        wall = (self.seconds["total"] - self.seconds.get("simulation", 0.0)
                - self.seconds.get("load", 0.0))
        return self.frames / wall if wall > 0 else float("inf")

    def profile_table(self) -> str:
        """The timing breakdown as a small text table."""
        total = self.seconds["total"]
        lines = [f"{'stage':<12} {'wall s':>8} {'share':>6} {'ms/frame':>9}"]
        for key in ("simulation", "load", "setup", "render", "panel", "encode", "finish",
                    "stills"):
            if key in self.seconds:
                v = self.seconds[key]
                lines.append(f"{key:<12} {v:8.2f} {100 * v / total:5.1f}% "
                             f"{1e3 * v / self.frames:9.2f}")
        lines.append(f"{'total':<12} {total:8.2f} {100.0:5.1f}% {1e3 * total / self.frames:9.2f}")
        lines.append(f"ffmpeg CPU time {self.seconds.get('ffmpeg_cpu', float('nan')):.2f} s "
                     f"(a separate process, overlapping the stages above); "
                     f"{self.frames_per_second:.1f} frames/s without simulation and loading")
        return "\n".join(lines)


def render_video(result: RunResult, out: str | Path, *, start_s: float | None = None,
                 duration_s: float | None = None, fps: float = DEFAULT_FPS,
                 size: tuple[int, int] = DEFAULT_SIZE, camera: str = DEFAULT_CAMERA,
                 inset: str | None = DEFAULT_INSET, strip: bool = True,
                 exaggerate: float = 1.0, stills: int = 0,
                 progress: bool = False) -> RenderReport:
    """Render a run to an MP4 file (H.264), written atomically (temporary file + rename).

    Parameters
    ----------
    result : RunResult
        The run.
    out : str or Path
        Video file, ``.mp4``; its folder is created if missing.
    start_s, duration_s, fps, size, camera, inset, strip, exaggerate
        As for :class:`Animation`.
    stills : int
        Also save this many frames, evenly spaced from the first to the last, as
        ``<out stem>_still_<k>.png`` next to the video (k = frame index).
    progress : bool
        Print a progress line on stderr about every 10 % of the frames.

    Returns
    -------
    RenderReport
        Files, frame count and the time per stage.
    """
    import imageio_ffmpeg
    import mediapy

    path = Path(out)
    if path.suffix.lower() != ".mp4":
        raise ParameterError(f"out = {str(path)!r}: expected a file name ending in .mp4")
    if path.exists() and path.is_dir():
        raise ParameterError(f"out = {str(path)!r}: is a folder; expected a .mp4 file name")
    check_scalars(fps, exaggerate, stills)
    wall0 = time.perf_counter()
    with Animation(result, start_s=start_s, duration_s=duration_s, fps=fps, size=size,
                   camera=camera, inset=inset, strip=strip, exaggerate=exaggerate) as anim:
        path.parent.mkdir(parents=True, exist_ok=True)
        mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
        n = anim.n_frames
        still_at = set(np.linspace(0, n - 1, stills).round().astype(int).tolist()) \
            if stills else set()
        still_files: list[Path] = []
        frame = np.empty((anim.height, anim.width, 3), np.uint8)
        tmp = _temp_name(path)
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        timer = anim.timer
        report_every = max(1, n // 10)
        try:
            with mediapy.VideoWriter(tmp, (anim.height, anim.width), fps=anim.fps, crf=_CRF,
                                     ffmpeg_args=list(_FFMPEG_ARGS)) as writer:
                for k in range(n):
                    anim.frame(k, frame)
                    t0 = time.perf_counter()
                    writer.add_image(frame)
                    t0 = timer.add("encode", t0)
                    if k in still_at:
                        still_files.append(_write_png(path, k, frame))
                        timer.add("stills", t0)
                    if progress and ((k + 1) % report_every == 0 or k + 1 == n):
                        wall = time.perf_counter() - wall0
                        progress_logger(__name__).info(
                            f"[hoisttwin] render {k + 1:5d} / {n} frames "
                            f"({100 * (k + 1) / n:3.0f} %), wall {wall:6.1f} s, "
                            f"{(k + 1) / wall:5.1f} frames/s")
                t0 = time.perf_counter()
            timer.add("finish", t0)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        seconds = dict(timer.seconds)
        seconds["ffmpeg_cpu"] = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
        seconds["total"] = time.perf_counter() - wall0
        return RenderReport(path=path, stills=still_files, frames=n, fps=anim.fps,
                            size=(anim.width, anim.height),
                            backend=f"{anim.backend} ({anim.renderer_name})", seconds=seconds)


def _write_png(video: Path, k: int, frame: np.ndarray) -> Path:
    """Save frame ``k`` as ``<video stem>_still_<k>.png`` next to the video, atomically."""
    import mediapy

    target = video.with_name(f"{video.stem}_still_{k}.png")
    tmp = _temp_name(target)
    try:
        mediapy.write_image(tmp, frame)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def _temp_name(target: Path) -> Path:
    """A hidden, unique name next to ``target`` with its suffix (ffmpeg and PIL pick the format
    from it); the file is created by the writer, so its mode follows the umask."""
    return target.with_name(f".{target.stem}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
                            f"{target.suffix}")


def benchmark_render(out: str | Path, *, case: str = "case1", duration_s: float = 50.0,
                     fps: float = DEFAULT_FPS, size: tuple[int, int] = DEFAULT_SIZE,
                     camera: str = DEFAULT_CAMERA, inset: str | None = DEFAULT_INSET,
                     exaggerate: float = 100.0, progress: bool = True) -> RenderReport:
    """Simulate a load case on the MuJoCo twin and render it, timing every stage.

    The numbers in ``docs/rendering.md`` come from the defaults: the full 50 s of ``case1``
    at 30 fps and 1280×720, deformations ×100 (the command line's
    ``hoisttwin render --case case1 --exaggerate 100 --timing`` measures the same).

    Parameters
    ----------
    out : str or Path
        Video file, ``.mp4``.
    case : str
        Load case of the thesis parameter file.
    duration_s : float
        Simulated and rendered time, s.
    fps, size, camera, inset, exaggerate
        As for :class:`Animation`.
    progress : bool
        Progress lines on stderr.

    Returns
    -------
    RenderReport
        With ``seconds["simulation"]`` included in the total.
    """
    from hoisttwin.plant.scenario import build_case
    from hoisttwin.plant.simulate import simulate

    t0 = time.perf_counter()
    result = simulate(build_case(case=case, duration_s=duration_s), "mujoco", progress=progress)
    sim = time.perf_counter() - t0
    report = render_video(result, out, fps=fps, size=size, camera=camera, inset=inset,
                          exaggerate=exaggerate, progress=progress)
    report.seconds["simulation"] = sim
    report.seconds["total"] += sim
    return report
