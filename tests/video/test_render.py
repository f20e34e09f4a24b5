"""Offscreen rendering of runs (software EGL here: Mesa llvmpipe)."""

import dataclasses
import os
import subprocess
import sys
import zipfile

import imageio_ffmpeg
import numpy as np
import pytest

from stiffflop_sim.control.controller import CCController
from stiffflop_sim.control.gains import ControllerGains
from stiffflop_sim.model import generator as model_lib
from stiffflop_sim.model import resources
from stiffflop_sim.run import RunOptions, Trajectory, run, trajectory
from stiffflop_sim.video import RenderOptions, RunStates, VideoOptions, render
from stiffflop_sim.video import framing as framing_module


@pytest.fixture(scope="module")
def scene():
    return model_lib.load_model()


@pytest.fixture(scope="module")
def gl(scene):
    """Skip (with the reason) only where no offscreen GL context can be created."""
    try:
        with render.open_renderer(scene, width=16, height=16):
            pass
    except render.GLUnavailableError as exc:
        pytest.skip(f"no offscreen OpenGL context on this machine: {exc}")


@pytest.fixture(scope="module")
def run_dir(scene, tmp_path_factory):
    """0.3 s of the static demo: the target tip stays put, 25-85 mm from the tip.

    No reference ramp (ramp_time=0): the target is a step away from the start pose.
    """
    record = run(
        CCController(scene, gains=ControllerGains(ramp_time=0.0)),
        Trajectory(*trajectory.demo_trajectory("static")),
        RunOptions(duration=0.3, model_file=resources.SCENE_XML),
    )
    path = tmp_path_factory.mktemp("run")
    record.save(path)
    return path


def read_video(path):
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader]
    return meta, frames


def green_pixels(image: np.ndarray) -> int:
    """Pixels that are predominantly green (the tip_target marker, rgba 0.1 0.9 0.2)."""
    rgb = image.astype(int)
    red, green, blue = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return int(((green > 90) & (green > 1.5 * red) & (green > 1.5 * blue)).sum())


def test_render_run_writes_one_frame_per_tick_at_the_requested_size(gl, run_dir, tmp_path):
    out = tmp_path / "video" / "run.mp4"
    options = RenderOptions(video=VideoOptions(fps=10, width=160, height=120))
    info = render.render_run(run_dir, out, options, progress=False)
    # 0.3 s at 10 fps: frames at t = 0, 0.1, 0.2 s
    assert info == {"frames": 3, "fps": 10.0, "seconds": 0.3, "path": str(out)}
    meta, frames = read_video(out)
    assert meta["size"] == (160, 120)
    assert len(frames) == 3
    assert all(frame.astype(float).var() > 100.0 for frame in frames)  # not blank
    assert not list(out.parent.glob(".*partial*"))  # the temporary file was renamed


def test_target_marker_is_drawn_where_a_target_is_given_and_hidden_otherwise(gl, run_dir, scene):
    blob = np.load(run_dir / "run.npz")
    video = VideoOptions(fps=10, width=320, height=240, camera="free")
    targeted = RunStates(
        qpos=blob["qpos"], times=blob["time"], tip_target=blob["tip_target"], tip=blob["tip"]
    )
    with_target = list(render.render_frames(scene, targeted, RenderOptions(video=video)))
    untargeted = RunStates(qpos=blob["qpos"], times=blob["time"])
    without = list(render.render_frames(scene, untargeted, RenderOptions(video=video, trail=False)))
    assert len(with_target) == len(without) == 3
    # at t = 0 the arm is straight and the target 85 mm off its tip; later the arm hides it
    assert green_pixels(with_target[0]) >= 5
    assert max(green_pixels(frame) for frame in without) == 0


def added_pixels(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """RGB (P, 3) of the pixels where ``image`` differs visibly from ``reference``."""
    changed = np.abs(image.astype(int) - reference.astype(int)).sum(axis=-1) > 30
    return image[changed].astype(int)


def test_markers_are_drawn_as_magenta_spheres(gl, run_dir, scene):
    qpos = np.load(run_dir / "run.npz")["qpos"][-1:]
    # overlay off: the time text is not what is compared; the marker sits on the axis of
    # the fully elongated arm, inside the framed workspace, so the framing is unchanged
    video = VideoOptions(width=320, height=240, camera="free", overlay=False)
    options = RenderOptions(video=video, trail=False)
    marking = dataclasses.replace(options, markers=[[0.0, 0.0, 0.17]])
    plain = next(iter(render.render_frames(scene, RunStates(qpos=qpos), options)))
    marked = next(iter(render.render_frames(scene, RunStates(qpos=qpos), marking)))
    rgb = added_pixels(marked, plain)
    assert len(rgb) >= 10
    assert np.mean((rgb[:, 0] > rgb[:, 1]) & (rgb[:, 2] > rgb[:, 1])) > 0.5  # magenta


def test_tip_trail_is_drawn_in_orange(gl, run_dir, scene):
    blob = np.load(run_dir / "run.npz")
    # the frame at t = 0.2 s: its trail is the tip's path over the first 0.2 s
    states = RunStates(qpos=blob["qpos"], times=blob["time"], tip=blob["tip"])
    trailing = RenderOptions(video=VideoOptions(fps=10, width=320, height=240, camera="free"))
    untrailed = dataclasses.replace(trailing, trail=False)
    without = list(render.render_frames(scene, states, untrailed))[-1]
    with_trail = list(render.render_frames(scene, states, trailing))[-1]
    rgb = added_pixels(with_trail, without)
    assert len(rgb) >= 20
    assert np.mean((rgb[:, 0] > rgb[:, 1]) & (rgb[:, 1] > rgb[:, 2])) > 0.5  # orange


def test_frame_indices_pick_the_nearest_record_time():
    times = np.arange(1000) * 0.001  # 1 s at 1 kHz
    indices = render.frame_indices(times, fps=30)
    assert indices.size == 30
    np.testing.assert_array_equal(indices, np.round(np.arange(30) / 30 / 0.001).astype(int))
    assert render.frame_indices(times[:1], fps=30).tolist() == [0]
    assert render.frame_indices(times[:10], fps=30).tolist() == [0]  # shorter than a frame


def test_missing_or_corrupt_run_is_a_value_error_naming_the_path(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        render.render_run(tmp_path / "nope", tmp_path / "v.mp4")
    with pytest.raises(ValueError, match="has no run.npz"):
        render.render_run(tmp_path, tmp_path / "v.mp4")
    (tmp_path / "run.npz").write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="run.npz is not a readable .npz"):
        render.render_run(tmp_path, tmp_path / "v.mp4")
    with zipfile.ZipFile(tmp_path / "run.npz", "w") as archive:
        archive.writestr("time.npy", b"truncated")
    with pytest.raises(ValueError, match="run.npz"):
        render.render_run(tmp_path, tmp_path / "v.mp4")
    np.savez(tmp_path / "run.npz", time=np.zeros(3))
    with pytest.raises(ValueError, match=r"lacks key\(s\) \['qpos'\]"):
        render.render_run(tmp_path, tmp_path / "v.mp4")


def test_bad_camera_size_and_fps_are_rejected_before_rendering(run_dir, tmp_path):
    out = tmp_path / "v.mp4"

    def video(**options):
        return RenderOptions(video=VideoOptions(**options))

    with pytest.raises(ValueError, match=r"unknown camera 'top'.*'front'.*'perspective'.*free"):
        render.render_run(run_dir, out, video(camera="top"))
    with pytest.raises(ValueError, match="offwidth.*offheight"):
        render.render_run(run_dir, out, video(width=3840, height=2160))
    with pytest.raises(ValueError, match="even integer"):
        render.render_run(run_dir, out, video(width=161, height=120))
    for fps in (0, -5, float("nan")):
        with pytest.raises(ValueError, match="fps"):
            render.render_run(run_dir, out, video(fps=fps))
    assert not out.exists()


def test_bad_markers_labels_and_trail_are_rejected_when_the_options_are_built():
    with pytest.raises(ValueError, match=r"^markers has shape \(2,\); expected \(M, 3\)$"):
        RenderOptions(markers=[0.0, 0.1])
    with pytest.raises(ValueError, match="markers has non-finite values"):
        RenderOptions(markers=[[0.0, float("nan"), 0.1]])
    with pytest.raises(ValueError, match="^2 marker_labels given for 0 markers$"):
        RenderOptions(marker_labels=["a", "b"])
    for seconds in (-1.0, float("inf")):
        with pytest.raises(ValueError, match="trail_seconds"):
            RenderOptions(trail_seconds=seconds)
    with pytest.raises(TypeError):
        VideoOptions(30.0)  # keyword-only
    # the markers are kept as the float64 values given, hashable and comparable
    points = np.array([[0.1, 0.2, 1 / 3]])
    options = RenderOptions(markers=points, marker_labels=np.array(["a"]))
    assert np.array_equal(options.marker_points(), points) and options.marker_labels == ("a",)
    assert options == RenderOptions(markers=points.tolist(), marker_labels=["a"])
    assert hash(options) == hash(RenderOptions(markers=points.tolist(), marker_labels=["a"]))
    assert RenderOptions(markers=np.zeros((0, 3))).marker_points().shape == (0, 3)


def _python(code: str, **env_changes) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env.update(env_changes)
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
    )


def test_user_choice_of_gl_backend_is_kept():
    code = "import os, stiffflop_sim.video.render; print(os.environ['MUJOCO_GL'])"
    assert _python(code, MUJOCO_GL="glfw").stdout.strip() == "glfw"
    assert _python(code).stdout.strip() == "egl"


def test_renders_headless_even_when_mujoco_was_imported_first(gl):
    code = (
        "import mujoco, numpy as np\n"
        "from stiffflop_sim.model import generator as model\n"
        "from stiffflop_sim.video import RenderOptions, RunStates, VideoOptions, render_frames\n"
        "m = model.load_model()\n"
        "options = RenderOptions(video=VideoOptions(width=64, height=48))\n"
        "frame = next(iter(render_frames(m, RunStates(qpos=m.qpos0[None]), options)))\n"
        "print(frame.shape, frame.std() > 5)\n"
    )
    result = _python(code, DISPLAY="")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "(48, 64, 3) True"


# ---- jamming, forces, scenes, framing, overlay (issues 11 and 13) ------------------------
def straight_pose(model, n=1):
    """``n`` copies of the home pose (N, nq): the arm hangs straight."""
    return np.tile(model.qpos0, (n, 1))


SMALL = VideoOptions(width=96, height=64, camera="front", overlay=False)


def still(video: VideoOptions = SMALL, **options) -> RenderOptions:
    """RenderOptions without a trail: ``video`` (96 x 64 from the front, no overlay) and
    ``options`` (markers, labels)."""
    return RenderOptions(video=video, trail=False, **options)


STILL = still()


def frame(model, qpos, options: RenderOptions = STILL, **arrays):
    """The first frame of ``qpos`` (N, nq) with the per-record ``arrays`` (``RunStates``)."""
    return next(iter(render.render_frames(model, RunStates(qpos=qpos, **arrays), options)))


def test_a_jammed_module_darkens_with_its_jamming_level(gl, scene):
    qpos = straight_pose(scene)
    loose = frame(scene, qpos, stiffness=[[0.0, 0.0]])
    half = frame(scene, qpos, stiffness=[[0.5, 0.0]])
    jammed = frame(scene, qpos, stiffness=[[1.0, 0.0]])
    changed = np.abs(jammed.astype(int) - loose.astype(int)).sum(axis=-1) > 60
    assert changed.sum() >= 30  # module 1's pixels
    brightness = [image[changed].astype(float).mean() for image in (loose, half, jammed)]
    assert brightness[0] > brightness[1] + 20 > brightness[2] + 40  # darker with v
    rows = np.flatnonzero(changed.any(axis=1))
    # only module 1 (the upper half of the arm: mount at the top of the frame) changes
    tip_row = rows.max()
    lower = frame(scene, qpos, stiffness=[[0.0, 1.0]])
    lower_changed = np.abs(lower.astype(int) - loose.astype(int)).sum(axis=-1) > 60
    assert np.flatnonzero(lower_changed.any(axis=1)).min() >= tip_row - 2


def test_contact_and_tip_forces_are_drawn_as_arrows_above_the_threshold(gl):
    tissue = model_lib.load_model(model_lib.scene_path("tissue"))
    qpos = straight_pose(tissue)
    # the perspective camera sees any direction side-on
    size = still(dataclasses.replace(SMALL, width=320, height=240, camera="perspective"))
    none = frame(tissue, qpos, size, contact_force=[[0.0, 0.0, 0.0]])
    tiny = frame(
        tissue, qpos, size, contact_force=[[0.0, 0.0, -0.5 * render.overlay.FORCE_THRESHOLD_N]]
    )
    # the tissue pushes the arm up: in the base frame (z down the arm) that is -z
    pushed = frame(tissue, qpos, size, contact_force=[[0.0, 0.0, -1.5]])
    arrow = added_pixels(pushed, none)
    assert len(arrow) >= 20
    assert np.mean(arrow[:, 0] > arrow[:, 1] + arrow[:, 2]) > 0.5  # red (also under the tissue)
    assert np.array_equal(tiny, none)
    loaded = frame(tissue, qpos, size, tip_force=[[1.5, 0.0, 0.0]])
    unloaded = frame(tissue, qpos, size, tip_force=[[0.0, 0.0, 0.0]])
    arrow = added_pixels(loaded, unloaded)
    assert len(arrow) >= 20
    assert np.mean(arrow[:, 2] > arrow[:, 0] + 60) > 0.5  # blue


@pytest.fixture(scope="module")
def tissue_run_dir(tmp_path_factory):
    """A few steps of the straight arm in the tissue scene, saved with model_file = null."""
    tissue = model_lib.load_model(model_lib.scene_path("tissue"))
    record = run(
        CCController(tissue),
        Trajectory(*trajectory.demo_trajectory("press")),
        RunOptions(duration=0.02, model_file=None),
    )
    record.summary["model_file"] = None
    path = tmp_path_factory.mktemp("tissue_run")
    record.save(path)
    return path


def test_a_tissue_run_renders_with_its_own_scene_when_model_file_is_null(
    gl, tissue_run_dir, tmp_path
):
    import json

    summary = json.loads((tissue_run_dir / "summary.json").read_text())
    assert summary["scene"] == "tissue" and summary["model_file"] is None
    out = tmp_path / "tissue.mp4"
    options = RenderOptions(video=VideoOptions(fps=50, width=96, height=64))
    info = render.render_run(tissue_run_dir, out, options, progress=False)
    assert info["frames"] == 1
    _, frames = read_video(out)
    # the tissue block (rgba 0.78 0.38 0.36), seen nearly edge-on from the front; the
    # default scene has nothing red
    rgb = frames[0].astype(int)
    reddish = (rgb[..., 0] > rgb[..., 1] + 40) & (rgb[..., 0] > rgb[..., 2] + 40)
    assert reddish.mean() > 0.01


def arm_pixels(model, qpos, options: RenderOptions) -> float:
    """Fraction of the frame covered by the arm's links (their colour against a uniform one)."""
    layout_geoms = np.concatenate(render.overlay.module_link_geoms(model))
    base = frame(model, qpos, options)
    recoloured = model_lib.load_model()
    recoloured.geom_rgba[layout_geoms] = (1.0, 0.0, 1.0, 1.0)  # a colour nothing else has
    marked = frame(recoloured, qpos, options)
    assert base.shape == marked.shape
    rgb = marked.astype(int)
    magenta = (rgb[..., 0] > 120) & (rgb[..., 2] > 120) & (rgb[..., 1] < 60)
    return float(magenta.mean())


def test_the_arm_fills_a_fair_part_of_a_wide_side_view(gl, scene):
    # the straight arm, 0.1 m x 16 mm, in a view framing the 0.18 m (+ margins) workspace
    # height covers 0.1/0.2 x 16/200 of the 720 rows, x 9/16 of the width: about 2.5 %;
    # the fixed camera 0.45 m away (0.37 m tall view) gave it about 0.7 %
    side = still(dataclasses.replace(SMALL, camera="side", width=1280, height=720))
    fraction = arm_pixels(scene, straight_pose(scene), side)
    assert fraction > 0.02


def test_every_view_frames_the_workspace_at_any_aspect_ratio(scene):
    data = mujoco_data(scene)
    points = framing_module.workspace_points(scene, data)
    for width, height in ((1280, 720), (480, 640), (96, 64)):
        for azimuth, elevation in ((90.0, 0.0), (135.0, -15.0), (0.0, 90.0)):
            cam = framing_module.frame_camera(
                points, azimuth=azimuth, elevation=elevation, fovy=45.0, aspect=width / height
            )
            rows, cols = project_free(cam, points, 45.0, width / height)
            assert np.abs(rows).max() <= 1.0 and np.abs(cols).max() <= 1.0  # inside
            if elevation != 90.0:  # looking up the arm's axis, the near clearance sets d
                assert max(np.abs(rows).max(), np.abs(cols).max()) > 0.8  # and filling it


def mujoco_data(model):
    import mujoco

    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data


def project_free(cam, points, fovy, aspect):
    """Normalised image coordinates (-1..1) of points in a free camera (pinhole model)."""
    az, el = np.radians(cam.azimuth), np.radians(cam.elevation)
    forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    up = np.array([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), np.cos(el)])
    right = np.cross(forward, up)
    rel = points - (np.asarray(cam.lookat) - cam.distance * forward)
    depth = rel @ forward
    tan = np.tan(np.radians(fovy) / 2)
    return rel @ up / depth / tan, rel @ right / depth / (aspect * tan)


def test_the_default_and_free_views_differ(gl, scene):
    qpos = straight_pose(scene)
    perspective = frame(scene, qpos, still(dataclasses.replace(SMALL, camera="perspective")))
    free = frame(scene, qpos, still(dataclasses.replace(SMALL, camera="free")))
    assert np.abs(perspective.astype(int) - free.astype(int)).mean() > 5


def test_the_time_overlay_writes_into_the_top_left_corner_only(gl, scene):
    qpos = straight_pose(scene, 2)
    states = RunStates(qpos=qpos, times=np.array([0.0, 0.25]))
    video = VideoOptions(fps=4, width=160, height=120, camera="front")
    plain = list(
        render.render_frames(
            scene, states, RenderOptions(video=dataclasses.replace(video, overlay=False))
        )
    )
    timed = list(render.render_frames(scene, states, RenderOptions(video=video)))
    corner = (slice(0, 20), slice(0, 60))
    for before, after in zip(plain, timed, strict=True):
        assert np.abs(after[corner].astype(int) - before[corner].astype(int)).sum(-1).max() > 100
    # the two frames' labels differ (t = 0.00 s, t = 0.25 s), the scene does not
    assert np.abs(timed[0][corner].astype(int) - timed[1][corner].astype(int)).sum() > 0
    assert np.array_equal(plain[0], plain[1])


def test_marker_labels_and_drop_lines_are_drawn(gl, scene):
    qpos = straight_pose(scene)
    video = dataclasses.replace(SMALL, width=160, height=120)
    markers = [[0.04, 0.0, 0.1]]
    plain = frame(scene, qpos, still(video, markers=markers))
    shown = dataclasses.replace(video, overlay=True)
    labelled = frame(scene, qpos, still(shown, markers=markers, marker_labels=["t = 1"]))
    assert len(added_pixels(labelled, plain)) >= 20
    with pytest.raises(ValueError, match="1 marker_labels given for 2 markers"):
        still(markers=np.zeros((2, 3)), marker_labels=["a"])
    # the drop line: magenta pixels below the marker, down toward the floor
    rgb = plain.astype(int)
    magenta = (rgb[..., 0] > rgb[..., 1] + 40) & (rgb[..., 2] > rgb[..., 1] + 40)
    rows = np.flatnonzero(magenta.any(axis=1))
    assert rows.max() - rows.min() > 20


def test_the_last_video_frame_has_no_dark_bottom_band(gl, run_dir, tmp_path):
    out = tmp_path / "last.mp4"
    options = RenderOptions(video=VideoOptions(fps=10, width=96, height=64))
    render.render_run(run_dir, out, options, progress=False)
    _, frames = read_video(out)
    last = frames[-1].astype(float).mean(axis=-1)
    # the bottom rows look like the rows just above them (floor), not black
    assert last[-2:].mean() > 0.7 * last[-12:-2].mean()
    assert (last[-1] < 10).mean() < 0.05


def test_marker_labels_close_together_are_laid_out_apart(gl, scene, monkeypatch):
    """Three markers 4 mm apart (a few pixels in the default view): their labels overlapped."""
    boxes = []
    draw = render.overlay.draw_labels
    monkeypatch.setattr(
        render.overlay, "draw_labels", lambda *args, **kwargs: boxes.extend(draw(*args, **kwargs))
    )
    markers = [[0.04, 0.0, 0.100], [0.04, 0.0, 0.104], [0.04, 0.0, 0.108]]
    labels = [f"goal t = {t:.2f} s" for t in (0.4, 1.0, 2.0)]
    video = dataclasses.replace(SMALL, width=640, height=480, overlay=True)  # the videos' size
    frame(scene, straight_pose(scene), still(video, markers=markers, marker_labels=labels))
    assert len(boxes) == 3 and all(box is not None for box in boxes)
    for a, b in [(0, 1), (0, 2), (1, 2)]:
        (a0, a1, a2, a3), (b0, b1, b2, b3) = boxes[a], boxes[b]
        assert not (a0 < b2 and b0 < a2 and a1 < b3 and b1 < a3)
