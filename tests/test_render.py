"""Offscreen rendering of runs (software EGL here: Mesa llvmpipe)."""

import os
import subprocess
import sys
import zipfile

import imageio_ffmpeg
import numpy as np
import pytest

from stiffflop_sim import model as model_lib
from stiffflop_sim import render, simulate
from stiffflop_sim.controller import ControllerGains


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
    record = simulate.run_trajectory(
        scene,
        *simulate.demo_trajectory("static"),
        duration=0.3,
        gains=ControllerGains(ramp_time=0.0),
        model_file=model_lib.SCENE_XML,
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
    info = render.render_run(run_dir, out, fps=10, width=160, height=120, progress=False)
    # 0.3 s at 10 fps: frames at t = 0, 0.1, 0.2 s
    assert info == {"frames": 3, "fps": 10.0, "seconds": 0.3, "path": str(out)}
    meta, frames = read_video(out)
    assert meta["size"] == (160, 120)
    assert len(frames) == 3
    assert all(frame.astype(float).var() > 100.0 for frame in frames)  # not blank
    assert not list(out.parent.glob(".*partial*"))  # the temporary file was renamed


def test_target_marker_is_drawn_where_a_target_is_given_and_hidden_otherwise(gl, run_dir, scene):
    blob = np.load(run_dir / "run.npz")
    common = dict(times=blob["time"], fps=10, width=320, height=240, camera="free")
    with_target = list(
        render.render_frames(
            scene, blob["qpos"], tip_target=blob["tip_target"], tip=blob["tip"], **common
        )
    )
    without = list(render.render_frames(scene, blob["qpos"], trail=False, **common))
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
    common = dict(width=320, height=240, camera="free", trail=False)
    plain = next(iter(render.render_frames(scene, qpos, **common)))
    marked = next(iter(render.render_frames(scene, qpos, markers=[[0.03, -0.03, 0.12]], **common)))
    rgb = added_pixels(marked, plain)
    assert len(rgb) >= 10
    assert np.mean((rgb[:, 0] > rgb[:, 1]) & (rgb[:, 2] > rgb[:, 1])) > 0.5  # magenta


def test_tip_trail_is_drawn_in_orange(gl, run_dir, scene):
    blob = np.load(run_dir / "run.npz")
    # the frame at t = 0.2 s: its trail is the tip's path over the first 0.2 s
    common = dict(times=blob["time"], tip=blob["tip"], fps=10, width=320, height=240, camera="free")
    without = list(render.render_frames(scene, blob["qpos"], trail=False, **common))[-1]
    with_trail = list(render.render_frames(scene, blob["qpos"], **common))[-1]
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
    with pytest.raises(ValueError, match=r"unknown camera 'top'.*'front'.*'perspective'.*free"):
        render.render_run(run_dir, out, camera="top")
    with pytest.raises(ValueError, match="offwidth.*offheight"):
        render.render_run(run_dir, out, width=3840, height=2160)
    with pytest.raises(ValueError, match="even integer"):
        render.render_run(run_dir, out, width=161, height=120)
    for fps in (0, -5, float("nan")):
        with pytest.raises(ValueError, match="fps"):
            render.render_run(run_dir, out, fps=fps)
    with pytest.raises(ValueError, match=r"markers has shape \(2,\)"):
        render.render_run(run_dir, out, markers=[0.0, 0.1])
    assert not out.exists()


def _python(code: str, **env_changes) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env.update(env_changes)
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
    )


def test_user_choice_of_gl_backend_is_kept():
    code = "import os, stiffflop_sim.render; print(os.environ['MUJOCO_GL'])"
    assert _python(code, MUJOCO_GL="glfw").stdout.strip() == "glfw"
    assert _python(code).stdout.strip() == "egl"


def test_renders_headless_even_when_mujoco_was_imported_first(gl):
    code = (
        "import mujoco, numpy as np\n"
        "from stiffflop_sim import model, render\n"
        "m = model.load_model()\n"
        "frame = next(iter(render.render_frames(m, m.qpos0[None], width=64, height=48)))\n"
        "print(frame.shape, frame.std() > 5)\n"
    )
    result = _python(code, DISPLAY="")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "(48, 64, 3) True"
