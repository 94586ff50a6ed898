"""Off-screen animations (issue #5): the picture's coordinates, the video file, the command.

Rendering tests need an OpenGL backend (EGL or OSMesa, docs/rendering.md); they are skipped,
with the reason, only when :func:`hoisttwin.viz.render.gl_backend` finds none. The command is
run through the ``hoisttwin`` entry point (:func:`hoisttwin.cli.main`).
"""

from __future__ import annotations

import functools
import sys

import imageio_ffmpeg
import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin import cli
from hoisttwin.plant.result import COLUMNS
from hoisttwin.viz import render
from hoisttwin.viz.render import (
    GLBackendError,
    drawn_coordinates,
    gl,
    render_video,
    static_deformation,
)
from hoisttwin.viz.render.scene import PANEL_FRACTION

#: A window in which the car moves: trip 1 starts at 1.75 s; from 3 s to 5 s the car
#: accelerates from ≈1 to ≈3 m/s and travels ≈4 m down.
START_S, CLIP_S, FPS = 3.0, 2.0, 15.0
SIZE = (640, 360)


@functools.cache
def moving_run() -> ht.RunResult:
    """case1 on the MuJoCo twin up to the end of the test window (≈0.4 s of wall time)."""
    return ht.simulate(ht.build_case(case="case1", duration_s=START_S + CLIP_S), "mujoco")


@pytest.fixture(scope="module")
def backend() -> str:
    try:
        name, _renderer = render.gl_backend()
    except GLBackendError as exc:
        pytest.skip(str(exc))
    return name


def _read_video(path) -> tuple[dict, np.ndarray]:
    """Decode with imageio-ffmpeg (mediapy.read_video passes -vsync, gone in ffmpeg ≥ 7)."""
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    frames = np.stack([np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen])
    return meta, frames


# -- what is drawn (no OpenGL) ----------------------------------------------------------------

def test_drawn_coordinates_true_scale_is_the_run():
    r = moving_run()
    t = np.linspace(START_S, START_S + CLIP_S, 31)
    q = drawn_coordinates(r, t, 1.0)
    for j, col in enumerate(("stator_vertical_m", "stator_angle_rad", "rotor_angle_rad",
                             "car_position_m", "counterweight_position_m")):
        assert np.allclose(q[:, j], np.interp(t, r.time_s, r[col]), rtol=0, atol=1e-12)


def test_drawn_coordinates_scale_every_deformation_by_x():
    # Deformations are exaggerated about their static-equilibrium value at the car position,
    # d' = d_s + X·(d − d_s), so the picture shows the dynamics ×X and a car at rest level.
    r = moving_run()
    radius = r.scenario.params.machine.sheave_radius_m
    t = np.linspace(START_S, START_S + CLIP_S, 31)
    X = 250.0
    q1, q2, q3, q4, q5 = drawn_coordinates(r, t, X).T
    st = static_deformation(r, t)
    e_car = np.interp(t, r.time_s, r["rope_elongation_car_m"])
    e_cw = np.interp(t, r.time_s, r["rope_elongation_cw_m"])
    # Rope elongations of the picture (eq. of docs/model.md §1) ...
    assert np.allclose(q1 + radius * q3 - q4, st["e_car"] + X * (e_car - st["e_car"]),
                       rtol=1e-9, atol=1e-9)
    assert np.allclose(q1 - radius * q3 + q5, st["e_cw"] + X * (e_cw - st["e_cw"]),
                       rtol=1e-9, atol=1e-9)
    # ... the stator's departure from its static position ×X, and the sheave as computed.
    q1_run = np.interp(t, r.time_s, r["stator_vertical_m"])
    q2_run = np.interp(t, r.time_s, r["stator_angle_rad"])
    assert np.allclose(q1, st["q1"] + X * (q1_run - st["q1"]), atol=1e-15)
    assert np.allclose(q2, st["q2"] + X * (q2_run - st["q2"]), atol=1e-15)
    assert np.array_equal(q3, np.interp(t, r.time_s, r["rotor_angle_rad"]))
    assert {"rope_elongation_car_m", "rope_elongation_cw_m"} <= set(COLUMNS)


def test_exaggerated_car_at_rest_is_drawn_level():
    # Issue: ×100 drew the empty car 0.33 m below the bottom landing (3.3 mm static stretch
    # × 100). At rest in static equilibrium the picture is the run, whatever X: the static
    # deformations equal the run's to 1e-6 of the 3.3 mm stretch.
    from test_sensors import _at_rest_at

    rest = _at_rest_at("case1", -ht.thesis_params().rope.travel_m)
    t = np.linspace(0.1, 0.9, 9)
    st = static_deformation(rest, t)
    e_car = np.interp(t, rest.time_s, rest["rope_elongation_car_m"])
    assert np.allclose(st["e_car"], e_car, rtol=1e-6)
    assert st["e_car"].mean() == pytest.approx(3.287e-3, rel=1e-3)
    q = drawn_coordinates(rest, t, 100.0)
    q4_run = np.interp(t, rest.time_s, rest["car_position_m"])
    assert np.abs(q[:, 3] - q4_run).max() < 1e-6    # not 100·3.3 mm = 0.33 m below
    assert np.abs(q4_run + ht.thesis_params().rope.travel_m).max() < 1e-9


def test_no_backend_is_one_clear_message(monkeypatch):
    monkeypatch.setattr(gl, "_chosen_backend", None)
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(gl, "_probe", lambda b: (False, f"{b} said no"))
    monkeypatch.setattr(gl, "_bound_opengl_platform", lambda: None)
    with pytest.raises(GLBackendError) as exc:
        render.gl_backend()
    msg = str(exc.value)
    assert "egl: egl said no" in msg and "osmesa: osmesa said no" in msg
    assert "libegl1 libgl1-mesa-dri libopengl0" in msg and "libosmesa6" in msg
    assert "\n" not in msg


# -- the video --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def clip(backend, tmp_path_factory):
    """A 2 s clip from the overview camera (fixed, so the car moves in the picture)."""
    out = tmp_path_factory.mktemp("render") / "clip.mp4"
    report = render_video(moving_run(), out, start_s=START_S, duration_s=CLIP_S, fps=FPS,
                          size=SIZE, camera="overview", exaggerate=100.0, stills=2)
    meta, frames = _read_video(out)
    return report, meta, frames


@pytest.mark.slow
def test_clip_has_duration_times_fps_frames_at_the_size(clip):
    report, meta, frames = clip
    n = int(round(CLIP_S * FPS))
    assert report.frames == n == frames.shape[0]
    assert frames.shape[1:] == (SIZE[1], SIZE[0], 3)
    assert meta["size"] == SIZE and meta["codec"] == "h264"
    assert meta["fps"] == pytest.approx(FPS)
    assert report.path.is_file() and not list(report.path.parent.glob(".*tmp*"))
    assert [p.name for p in report.stills] == ["clip_still_0.png", f"clip_still_{n - 1}.png"]


@pytest.mark.slow
def test_frames_are_not_blank(clip):
    _report, _meta, frames = clip
    for f in frames[[0, len(frames) // 2, -1]]:
        scene = f[:, : SIZE[0] - int(round(PANEL_FRACTION * SIZE[0]))]
        assert scene.std() > 15.0  # not one colour
        assert len(np.unique(scene.reshape(-1, 3) // 32, axis=0)) > 8  # several materials


def test_panel_is_present_with_a_moving_cursor(clip):
    _report, _meta, frames = clip
    x0 = SIZE[0] - 2 * int(round(PANEL_FRACTION * SIZE[0] / 2))
    first, last = frames[0, :, x0:].astype(int), frames[-1, :, x0:].astype(int)
    assert first.mean() > 200  # white background ...
    assert (first.min(axis=2) < 100).mean() > 0.01  # ... with axes, traces and text
    # The panel changes only at the cursor, the markers and the numbers: a small part of it,
    # but in columns far apart (the cursor crosses the whole time axis).
    changed = np.abs(first - last).max(axis=2) > 60
    assert 0.001 < changed.mean() < 0.2
    cols = np.flatnonzero(changed[changed.shape[0] // 2:].any(axis=0))
    assert cols.max() - cols.min() > 0.5 * (SIZE[0] - x0)


def _car_pixels(anim: render.Animation, k: int) -> np.ndarray:
    """Pixels of frame k that belong to the car: the frame against one with the car hidden."""
    m = anim.model
    car_geoms = [i for i in range(m.ngeom) if m.geom_bodyid[i] == m.body("car").id]
    with_car = anim.frame(k).astype(int)
    rgba = m.geom_rgba[car_geoms].copy()
    m.geom_rgba[car_geoms, 3] = 0.0  # alpha 0: MuJoCo does not draw the geom
    try:
        without = anim.frame(k).astype(int)
    finally:
        m.geom_rgba[car_geoms] = rgba
    return np.abs(with_car - without).max(axis=2) > 20


@pytest.mark.slow
def test_car_pixels_move_down_between_first_and_last_frame(clip):
    _report, _meta, frames = clip
    with render.Animation(moving_run(), start_s=START_S, duration_s=CLIP_S, fps=FPS,
                          size=SIZE, camera="overview", exaggerate=100.0) as anim:
        first, last = _car_pixels(anim, 0), _car_pixels(anim, anim.n_frames - 1)
    assert first.sum() > 20 and last.sum() > 20
    rows0, rows1 = np.nonzero(first)[0].mean(), np.nonzero(last)[0].mean()
    # ≈4 m of travel at 360 px for the ≈63 m of shaft in view: ≈20 px down (rows grow down).
    assert rows1 - rows0 > 10
    # The encoded video shows the same: its pixels change where the car was and went.
    moved = first ^ last
    diff = np.abs(frames[0].astype(int) - frames[-1].astype(int)).max(axis=2)
    assert diff[moved].mean() > 40 and diff[~(first | last)].mean() < 10


@pytest.mark.slow
def test_every_camera_renders(backend):
    with render.Animation(moving_run(), start_s=START_S, duration_s=0.2, fps=FPS, size=SIZE,
                          exaggerate=100.0) as anim:
        names = {anim.model.camera(i).name for i in range(anim.model.ncam)}
    assert set(render.CAMERAS) | {"shaft"} <= names
    for cam in render.CAMERAS:
        with render.Animation(moving_run(), start_s=START_S, duration_s=0.2, fps=FPS,
                              size=SIZE, camera=cam, inset=None) as anim:
            img = anim.frame(0)
        assert img.shape == (SIZE[1], SIZE[0], 3) and img[:, :anim.scene_w].std() > 15, cam


# -- the command ------------------------------------------------------------------------------

@pytest.mark.slow
def test_render_command_from_a_saved_run(backend, tmp_path, capsys):
    run_dir = tmp_path / "run"
    moving_run().save(run_dir)
    out = tmp_path / "anim" / "from_run.mp4"
    code = cli.main(["render", "--run", str(run_dir), "--start-time", "4", "--duration", "0.5",
                     "--fps", "10", "--size", "320x180", "--camera", "car",
                     "--exaggerate", "100", "--stills", "1", "--timing", "--quiet",
                     "--out", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "rendered 5 frames" in text and str(out) in text
    assert "render" in text and "encode" in text and "ffmpeg CPU" in text  # --timing table
    assert out.is_file() and (tmp_path / "anim" / "from_run_still_0.png").is_file()
    assert _read_video(out)[1].shape == (5, 180, 320, 3)


@pytest.mark.parametrize("args, words", [
    (["--case", "case1", "--out", "x.avi"], ["--out", ".mp4"]),
    (["--case", "case1", "--size", "641x360", "--out", "x.mp4"], ["size", "even"]),
    (["--case", "case1", "--size", "big", "--out", "x.mp4"], ["--size", "WIDTHxHEIGHT"]),
    (["--case", "case1", "--fps", "0", "--out", "x.mp4"], ["fps"]),
    (["--case", "case1", "--exaggerate", "-3", "--out", "x.mp4"], ["exaggerate", "> 0"]),
    (["--load", "320", "--case", "case1", "--out", "x.mp4"], ["not allowed"]),
    (["--run", "no_such_dir", "--out", "x.mp4"], ["no_such_dir", "timeseries.csv"]),
])
def test_bad_input_one_line_exit_2(tmp_path, capsys, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        cli.main(["render", *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hoisttwin: error:") and "\n" not in err, err
    for w in words:
        assert w in err, err
    assert not list(tmp_path.iterdir())


def test_unknown_camera_is_refused_before_simulating(backend, capsys, monkeypatch):
    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated before checking the camera")

    # hoisttwin.plant.simulate is also the name of the function the package exports.
    monkeypatch.setattr(sys.modules["hoisttwin.plant.simulate"], "simulate", no_simulation)
    with pytest.raises(SystemExit) as exc:
        cli.main(["render", "--case", "case1", "--camera", "roof", "--out", "x.mp4"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "camera = 'roof'" in err and "follow_car" in err and "machine" in err


def test_window_beyond_the_run_is_refused(backend):
    with pytest.raises(ht.ParameterError, match="end of the run"):
        render.Animation(moving_run(), start_s=4.0, duration_s=5.0)
