"""Replay and video: a short run rendered headless (EGL or OSMesa) and decoded back; bad
input refused in one line before anything is written. Each command runs in a subprocess,
since MuJoCo reads MUJOCO_GL when it is imported."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import imageio.v2 as iio
import numpy as np
import pytest
from PIL import Image

from puma_redundancy.app.replay import GIF_FPS, MP4_FPS, VIDEO_SIZE, frame_steps

ROOT = Path(__file__).resolve().parents[1]
RUN, REPLAY = ROOT / "scripts" / "run_scenario.py", ROOT / "scripts" / "replay.py"
#: A fast half circle: the arm sweeps a good part of the frame in 0.5 s.
FAST = ["--set", "trajectory.period=1.0", "--set", "trajectory.accel_time=0.25", "--set", "sim.duration=0.5"]
_PROBE = "import mujoco; mujoco.Renderer(mujoco.MjModel.from_xml_string('<mujoco/>'), 16, 16).close()"


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    return {**env, **extra}


@pytest.fixture(scope="module")
def gl():
    """The first offscreen OpenGL backend that makes a context here, or skip."""
    for backend in ("egl", "osmesa"):
        probe = subprocess.run([sys.executable, "-c", _PROBE], env=_env(MUJOCO_GL=backend), capture_output=True,
                               timeout=120)
        if probe.returncode == 0:
            return backend
    pytest.skip("no offscreen OpenGL backend: neither MUJOCO_GL=egl nor osmesa makes a context "
                "(install libegl1 or libosmesa6)")


def run(script, *args, cwd, env):
    return subprocess.run([sys.executable, str(script), *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("run")
    r = run(RUN, "pinv", *FAST, "--no-plots", "--out", "o", cwd=cwd, env=_env())
    assert r.returncode in (0, 1) and (cwd / "o" / "record.npz").is_file(), r.stderr  # 1: the fast circle's verdict
    return cwd


def _arm_mask(frame):
    """The links' pixels: light grey (bright, unsaturated); the background is black, the
    obstacle red, the pedestal dark grey, the markers blue and yellow."""
    f = frame.astype(int)
    return (f.min(axis=2) > 110) & (f.max(axis=2) - f.min(axis=2) < 45)


def _trace_pixels(frame):
    """The tool's trace: yellow pixels (red and green high, blue low)."""
    f = frame.astype(int)
    return int(np.count_nonzero((f[..., 0] > 170) & (f[..., 1] > 140) & (f[..., 2] < 90)))


def test_replay_renders_a_real_time_video_of_the_run(saved_run, gl, tmp_path):
    r = run(REPLAY, str(saved_run / "o"), "--video", str(tmp_path / "clip.mp4"), cwd=tmp_path, env=_env(MUJOCO_GL=gl))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"video      {tmp_path / 'clip.mp4'}")
    frames = np.array(iio.mimread(tmp_path / "clip.mp4", memtest=False))
    assert frames.shape == (round(0.5 * MP4_FPS), VIDEO_SIZE[1], VIDEO_SIZE[0], 3)
    # frames differ over time: each from the one before
    steps = np.abs(np.diff(frames.astype(int), axis=0)).mean(axis=(1, 2, 3))
    assert np.all(steps > 0.05), steps
    # the arm is in the picture and moves: its pixels at the end are not those at the start
    first, last = _arm_mask(frames[0]), _arm_mask(frames[-1])
    assert first.mean() > 0.03 and last.mean() > 0.03
    assert (first ^ last).sum() > 0.3 * first.sum()
    # the trace grows with the tool's path
    trace = [_trace_pixels(f) for f in frames]
    assert trace[-1] > 200 and trace[-1] > 5 * max(trace[0], 1)
    assert np.all(np.diff(trace) >= -0.1 * trace[-1])
    # the run's folder is untouched
    assert sorted(p.name for p in (saved_run / "o").iterdir()) == ["metrics.json", "record.npz"]


def test_run_scenario_renders_a_gif_at_the_end_of_a_run(gl, tmp_path):
    r = run(RUN, "pinv", *FAST[:4], "--set", "sim.duration=0.2", "--no-plots", "--out", "o", "--video", "v.gif",
            cwd=tmp_path, env=_env(MUJOCO_GL=gl))
    assert r.returncode in (0, 1) and r.stderr == ""  # the exit code is the run's verdict
    assert r.stdout.splitlines()[-1] == "video      v.gif"
    frames = iio.mimread(tmp_path / "v.gif")
    assert len(frames) == round(0.2 * GIF_FPS) == len(frame_steps(200, 1e-3, GIF_FPS))
    assert frames[0].shape[:2] == (VIDEO_SIZE[1], VIDEO_SIZE[0])
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 0.5
    with Image.open(tmp_path / "v.gif") as gif:  # real time: each frame lasts 1 / fps
        assert gif.info["duration"] == 1000 / GIF_FPS


def test_frame_steps_sample_the_record_at_the_frame_times():
    k = frame_steps(4000, 1e-3, 30)
    assert len(k) == 120 and k[0] == 0 and k[1] == 33 and k[3] == 100 and k[-1] == round(119 / 30 / 1e-3)
    assert list(frame_steps(5, 1e-3, 30)) == [0]  # shorter than a frame: the first step


@pytest.mark.parametrize("args, message", [
    (["missing"], "missing: no such folder; valid: a run's output folder"),
    (["empty"], "empty: no record.npz; valid:"),
    (["{run}", "--video", "clip.avi"], "unknown extension '.avi'; valid: .mp4 or .gif"),
    (["{run}", "--video", "/proc/clip.mp4"], "--video /proc/clip.mp4 cannot be written"),
    (["{run}", "--video", "."], "unknown extension '(none)'"),
    (["{run}", "--fps", "0", "--video", "c.mp4"], "--fps must be a number > 0, got 0"),
])
def test_bad_input_exits_2_one_line_nothing_written(saved_run, tmp_path, args, message):
    (tmp_path / "empty").mkdir()
    args = [a.replace("{run}", str(saved_run / "o")) for a in args]
    r = run(REPLAY, *args, cwd=tmp_path, env=_env(MUJOCO_GL="egl"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], r.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["empty"]


def test_run_scenario_refuses_a_bad_video_path_before_running(tmp_path):
    r = run(RUN, "pinv", "--video", "v.avi", cwd=tmp_path, env=_env())
    assert r.returncode == 2 and "unknown extension '.avi'" in r.stderr and r.stdout == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(bool(os.environ.get("DISPLAY")), reason="a display lets GLFW make a context")
def test_no_gl_context_is_one_line_before_the_run(tmp_path):
    r = run(RUN, "pinv", "--video", "v.mp4", cwd=tmp_path, env=_env())
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot render offscreen" in lines[0] and "MUJOCO_GL=egl" in lines[0], r.stderr
    assert list(tmp_path.iterdir()) == []


def test_replay_reads_the_runs_parameters(saved_run):
    from puma_redundancy.app.replay import Replay, _plant_for

    rp = Replay.load(saved_run / "o")
    doc = json.loads((saved_run / "o" / "metrics.json").read_text())
    assert rp.params == doc["params"] and rp.name == "pinv" and rp.duration == pytest.approx(0.5)
    assert _plant_for(rp.params).obstacle is None and _plant_for(rp.params).dt == 1e-3


@pytest.fixture
def display(tmp_path):
    """A virtual X display (Xvfb) for MuJoCo's viewer, or skip."""
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("no Xvfb: the viewer needs a display (apt-get install xvfb)")
    server = subprocess.Popen([xvfb, ":97", "-screen", "0", "1280x1024x24"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    time.sleep(1.0)
    yield ":97"
    server.terminate()
    server.wait(timeout=10)


def test_the_viewer_replays_at_the_asked_speed(saved_run, display, tmp_path):
    """The viewer paces the 0.5 s record at real time × --speed: slowed 10 times it cannot end
    before 5 s, and it takes over a second more than sped up 4 times (0.125 s of pacing). The
    window's start-up (seconds, varying), the same in both, overlaps the first frames, so
    the slow replay's 5 s of pacing keep the gap above a second however long it takes."""
    elapsed = {}
    for speed in ("0.1", "4"):
        start = time.perf_counter()
        r = run(REPLAY, str(saved_run / "o"), "--speed", speed, cwd=tmp_path, env=_env(DISPLAY=display))
        elapsed[speed] = time.perf_counter() - start
        assert r.returncode == 0, r.stderr
    assert elapsed["0.1"] >= 0.5 / 0.1 and elapsed["0.1"] - elapsed["4"] > 1.0, elapsed
    assert list(tmp_path.iterdir()) == []
