"""`vsprite render` and `vsprite play`: real files, real windows (Xvfb), real fallbacks."""

import subprocess
import sys
from pathlib import Path

import av
import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[3]
VSPRITE = [sys.executable, "-m", "vsprite.precompute"]


def vsprite(*args, cwd, **kwargs):
    return subprocess.run([*VSPRITE, *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=300, **kwargs)


def decoded(path):
    with av.open(str(path)) as container:
        return [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]


def test_render_writes_a_decodable_mp4_with_the_requested_frames(tmp_path):
    out = tmp_path / "school.mp4"
    proc = vsprite("render", "--control", "flock", "--count", "40", "--frames", "24",
                   "--size", "320x240", "-o", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    frames = decoded(out)
    assert len(frames) == 24
    assert frames[0].shape == (240, 320, 3)
    # The fish move: consecutive frames differ, and not only in the readout corner.
    body = [f[60:, :].astype(np.int16) for f in frames]
    assert np.abs(body[-1] - body[0]).mean() > 0.5
    assert f"wrote {out}" in proc.stdout


@pytest.mark.parametrize("control", ["mouse", "keyboard"])
def test_render_is_deterministic_for_a_seed_and_differs_between_seeds(tmp_path, control):
    runs = []
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        proc = vsprite("render", "--control", control, "--frames", "20", "--size", "160x120",
                       "--seed", seed, "-o", tmp_path / name, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        runs.append([np.asarray(Image.open(p)) for p in sorted((tmp_path / name).glob("*.png"))])
    assert len(runs[0]) == 20
    assert all((x == y).all() for x, y in zip(runs[0], runs[1]))
    assert any((x != y).any() for x, y in zip(runs[0], runs[2]))


def test_render_gif(tmp_path):
    out = tmp_path / "fish.gif"
    proc = vsprite("render", "--control", "mouse", "--frames", "6", "--size", "160x120",
                   "-o", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    with Image.open(out) as gif:
        assert gif.n_frames == 6 and gif.size == (160, 120)


@pytest.mark.parametrize("args, message", [
    (["render", "missing.vsb", "-o", "x.mp4"], "missing.vsb: no such file"),
    (["render", "-o", "no/such/folder/x.mp4"], "folder no/such/folder does not exist"),
    (["render", "-o", "x.xyz"], "unknown output format"),
    (["play", "not_a_bundle.txt"], "not_a_bundle.txt: not a vsprite file"),
])
def test_bad_input_gives_one_line_and_no_output(tmp_path, args, message):
    (tmp_path / "not_a_bundle.txt").write_text("hello")
    proc = vsprite(*args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["not_a_bundle.txt"]


def test_play_without_a_display_renders_a_clip_instead(tmp_path, run_without_display):
    proc = run_without_display([*VSPRITE, "play", "--frames", "12", "--size", "160x120"],
                               cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    notice = proc.stderr.strip().splitlines()
    assert len(notice) == 1 and "no display" in notice[0] and "headless clip" in notice[0]
    assert f"wrote {tmp_path / 'vsprite-play.mp4'}" in proc.stdout  # its full path
    assert len(decoded(tmp_path / "vsprite-play.mp4")) == 12


@pytest.mark.parametrize("control", ["mouse", "keyboard", "flock"])
def test_play_opens_a_window_and_closes_cleanly(tmp_path, run_in_display, control):
    proc = run_in_display([*VSPRITE, "play", "--control", control, "--count", "30",
                           "--frames", "15", "--size", "320x240"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr and "no display" not in proc.stderr
    assert not list(tmp_path.iterdir())  # no fallback clip, no stray files


def _frame_png(folder):
    (png,) = sorted(Path(folder).glob("*.png"))
    return np.asarray(Image.open(png).convert("RGB")).astype(np.int16)


def test_render_has_no_readout_unless_asked_for_hud(tmp_path):
    """A clip for a trailer is the scene alone; --hud adds the fps/sprites line."""
    for name, extra in (("clean", []), ("hud", ["--hud"])):
        proc = vsprite("render", "--frames", "1", "--size", "320x180", "--count", "5",
                       "-o", tmp_path / name, *extra, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    clean, hud = _frame_png(tmp_path / "clean"), _frame_png(tmp_path / "hud")
    changed = np.abs(hud - clean).max(axis=2) > 0
    ys, xs = np.nonzero(changed)
    assert changed.sum() > 500  # the readout was drawn ...
    assert ys.max() < 60  # ... as one line of text at the top, nothing else changed


def test_play_hud_is_on_by_default_and_no_hud_hides_it(tmp_path, run_without_display):
    frames = {}
    for name, extra in (("default", []), ("off", ["--no-hud"])):
        proc = run_without_display([*VSPRITE, "play", "--frames", "1", "--size", "320x180",
                                    "--fallback-output", str(tmp_path / name), *extra],
                                   cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        frames[name] = _frame_png(tmp_path / name)
    changed = np.abs(frames["default"] - frames["off"]).max(axis=2) > 0
    assert changed.sum() > 500 and np.nonzero(changed)[0].max() < 60


def test_f12_saves_a_screenshot_into_the_stated_folder(tmp_path, xvfb_display, monkeypatch):
    """A real key press at the X server: the screenshot goes to $VSPRITE_OUTPUT_DIR
    (else the current folder), and its full path is printed."""
    import os
    import select
    import time

    sys.path.insert(0, str(ROOT / "tests" / "engine" / "app"))
    from window_check import XTest

    shots, work = tmp_path / "shots", tmp_path / "work"
    shots.mkdir()
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "WAYLAND_DISPLAY"}
    env.update(DISPLAY=xvfb_display, VSPRITE_OUTPUT_DIR=str(shots), VSPRITE_TIMING="1")
    proc = subprocess.Popen([*VSPRITE, "play", "--frames", "3000", "--size", "320x240"],
                            cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)

    def line_from(stream, prefix, seconds=120):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ready, _, _ = select.select([stream], [], [], 1.0)
            if ready:
                line = stream.readline()
                if line.startswith(prefix):
                    return line.strip()
                if not line:
                    return None
        return None

    try:
        assert line_from(proc.stderr, "vsprite-timing first-frame"), "the window never drew"
        monkeypatch.setenv("DISPLAY", xvfb_display)
        x = XTest()
        try:
            x.move(160, 120)  # no window manager: keys go to the window under the pointer
            x.key(0xFFC9, True)  # XK_F12
            x.key(0xFFC9, False)
            saved = line_from(proc.stdout, "saved ", seconds=30)
            x.key(0xFF1B, True)  # XK_Escape
            x.key(0xFF1B, False)
        finally:
            x.close()
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    expected = shots / "vsprite-screenshot-001.png"
    assert saved == f"saved {expected}"
    with Image.open(expected) as img:
        assert img.size == (320, 240)
    assert list(work.iterdir()) == []
