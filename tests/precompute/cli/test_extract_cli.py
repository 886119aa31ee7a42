"""`vsprite extract` and `vsprite inspect FILE.sprites` as a user runs them."""

from __future__ import annotations

import re

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest


def vsprite(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "vsprite.precompute", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def assert_user_error(result, *needles):
    """Non-zero exit, one line on stderr naming the problem, no traceback."""
    assert result.returncode != 0
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert re.match(r"vsprite [a-z ]+: error: ", lines[0])
    for needle in needles:
        assert needle in lines[0], lines[0]


def assert_nothing_written(folder):
    leftovers = [p.name for p in folder.iterdir() if p.suffix == ".sprites" or ".tmp" in p.name]
    assert leftovers == []


@pytest.fixture(scope="module")
def small_tank(tmp_path_factory):
    from vsprite.assets.synth import write_fishtank

    path = tmp_path_factory.mktemp("cli") / "tank.mp4"
    write_fishtank(path, frames=90, seed=4, size=(240, 180))
    return path


def test_extract_then_inspect(small_tank, tmp_path):
    out = tmp_path / "tank.sprites"
    r = vsprite("extract", small_tank, "-o", out, "--tile", "48", "--end", "#80")
    assert r.returncode == 0, r.stderr
    assert "sprites in" in r.stderr and "frames had no usable sprite" in r.stderr
    r = vsprite("inspect", out, "--json", "--sheet", tmp_path / "sheet.png")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["kind"] == "sprites" and info["tile"] == 48
    assert info["frames_read"] == 80
    assert 0 < info["frames_with_sprites"] <= 80
    assert info["sprites"] >= 60 and info["runs"] >= 1
    from PIL import Image

    with Image.open(tmp_path / "sheet.png") as im:
        assert im.size[0] == 8 * 96
    r = vsprite("inspect", out)
    assert r.returncode == 0 and "sprites" in r.stdout and "coverage" in r.stdout


def test_missing_file(tmp_path):
    r = vsprite("extract", tmp_path / "nope.mp4", "-o", tmp_path / "x.sprites")
    assert_user_error(r, "nope.mp4", "no such file")
    assert_nothing_written(tmp_path)


def test_not_a_video(tmp_path):
    bad = tmp_path / "notes.mp4"
    bad.write_text("this is not a video\n" * 100)
    r = vsprite("extract", bad, "-o", tmp_path / "x.sprites")
    assert_user_error(r, "notes.mp4", "not a video file")
    assert_nothing_written(tmp_path)


def test_zero_frames(tmp_path):
    import av

    empty = tmp_path / "empty.avi"
    c = av.open(str(empty), "w")
    s = c.add_stream("mpeg4", rate=30)
    s.width, s.height, s.pix_fmt = 64, 48, "yuv420p"
    c.start_encoding()
    c.close()
    r = vsprite("extract", empty, "-o", tmp_path / "x.sprites")
    assert_user_error(r, "empty.avi", "no frames")
    assert_nothing_written(tmp_path)


def test_nothing_moves(tmp_path):
    from vsprite.io import open_video_writer

    still = tmp_path / "still.mp4"
    rng = np.random.default_rng(0)
    scene = rng.integers(0, 255, (120, 160, 3)).astype(np.float64)
    with open_video_writer(still, fps=30) as w:
        for _ in range(40):
            w.write(np.clip(scene + rng.normal(0, 2, scene.shape), 0, 255).astype(np.uint8))
    r = vsprite("extract", still, "-o", tmp_path / "x.sprites")
    assert_user_error(r, "still.mp4", "--threshold")
    assert_nothing_written(tmp_path)


def test_background_of_wrong_size(small_tank, tmp_path):
    from PIL import Image

    plate = tmp_path / "plate.png"
    Image.new("RGB", (100, 50)).save(plate)
    r = vsprite("extract", small_tank, "-o", tmp_path / "x.sprites", "--background", plate)
    assert_user_error(r, "plate.png", "100x50", "240x180")
    assert_nothing_written(tmp_path)


def test_output_in_missing_folder(small_tank, tmp_path):
    r = vsprite("extract", small_tank, "-o", tmp_path / "nowhere" / "x.sprites")
    assert_user_error(r, "nowhere", "does not exist")


def test_bad_options(small_tank, tmp_path):
    r = vsprite("extract", small_tank, "-o", tmp_path / "x.sprites", "--background", "#12345")
    assert_user_error(r, "--background #12345")
    r = vsprite("extract", small_tank, "-o", tmp_path / "x.sprites", "--start", "#500")
    assert_user_error(r, "tank.mp4", "no frames in the range")
    r = vsprite("inspect", small_tank)
    assert_user_error(r, "tank.mp4")
    assert_nothing_written(tmp_path)


def _cpu_seconds(pid) -> float:
    """User + system CPU time of a process (Linux /proc; elapsed time elsewhere)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return time.monotonic() - _START.get(pid, time.monotonic())


_START: dict = {}


def test_ctrl_c_leaves_nothing(tmp_path):
    from vsprite.io import open_video_writer

    # A long, cheap clip: a square gliding over a static texture.
    clip = tmp_path / "long.mp4"
    rng = np.random.default_rng(1)
    base = rng.integers(40, 200, (240, 320, 3)).astype(np.uint8)
    with open_video_writer(clip, fps=30) as w:
        for t in range(2400):
            f = base.copy()
            x = 20 + (t * 3) % 240
            f[100:140, x:x + 40] = (250, 250, 30)
            w.write(f)
    out = tmp_path / "long.sprites"
    proc = subprocess.Popen([sys.executable, "-m", "vsprite.precompute", "extract", str(clip), "-o",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _START[proc.pid] = time.monotonic()
    # Wait until it is working: imports take about 1.5 s of CPU; interrupt at 2.5 s.
    deadline = time.monotonic() + 60
    while _cpu_seconds(proc.pid) < 2.5 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "extraction finished before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert "Traceback" not in stderr
    assert "interrupted" in stderr
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if ".tmp" in p.name] == []
