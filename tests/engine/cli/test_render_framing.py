"""`vsprite render` / `play` frame the footage (issue 24, item 4).

With no ``--size`` the picture is the first bundle's footage (its size and
aspect: a 4:3 camera gives a 4:3 video, not a crop of it into 1280x720), ``play``
shrinks it to fit the screen; the fish that ships is no exception.
The scripted pointer of a headless clip visits the near floor as well as the far.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import av
import numpy as np
import pytest

from vsprite.app import Player
from vsprite.cli import _options, play

VSPRITE = [sys.executable, "-m", "vsprite.precompute"]


def vsprite(*args, cwd):
    return subprocess.run([*VSPRITE, *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def video_size(path) -> tuple[int, int]:
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        return stream.codec_context.width, stream.codec_context.height


@pytest.fixture(scope="module")
def walkers(opencv_sample, tmp_path_factory):
    """A bundle of OpenCV's vtest.avi: pedestrians on a floor, a 768x576 (4:3) camera."""
    from vsprite.bundle import load_bundle
    from vsprite.precompute.extract import extract_sprites
    from vsprite.precompute.graph import BuildOptions, build_bundle

    sprites = extract_sprites(opencv_sample("vtest.avi"), objects=8, end=300, progress=False)
    built = build_bundle(sprites, BuildOptions(), source="vtest.sprites", progress=False)
    path = built.save(tmp_path_factory.mktemp("framing") / "vtest.vsb")
    bundle = load_bundle(path)
    assert bundle.meta["frame_size"] == [768, 576] and bundle.meta["plane"] == "ground"
    return bundle


def test_render_without_size_writes_the_footage_picture(walkers, tmp_path):
    out = tmp_path / "walkers.mp4"
    proc = vsprite("render", walkers.path, "--count", "1", "--frames", "2", "-o", out,
                   cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert video_size(out) == (768, 576)  # the footage's 4:3, uncropped
    assert "768x576" in proc.stdout


def test_size_still_wins(walkers, tmp_path):
    out = tmp_path / "wide.mp4"
    proc = vsprite("render", walkers.path, "--count", "1", "--frames", "2", "--size",
                   "320x180", "-o", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert video_size(out) == (320, 180)


def test_the_default_fish_renders_at_its_footage_size(tmp_path):
    """No exception for the fish that ships: its 480x360 tank, not a 16:9 crop of it."""
    out = tmp_path / "fish.mp4"
    proc = vsprite("render", "--count", "1", "--frames", "1", "-o", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert video_size(out) == (480, 360)


def test_play_without_a_display_renders_the_footage_picture(walkers, tmp_path,
                                                            run_without_display):
    out = tmp_path / "clip.mp4"
    proc = run_without_display([*VSPRITE, "play", str(walkers.path), "--frames", "2",
                                "--fallback-output", str(out)], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert video_size(out) == (768, 576)  # under the 1280 px cap of an unknown screen


def _bundle(frame_size, path="clip.vsb"):
    return SimpleNamespace(meta={"frame_size": frame_size}, path=Path(path))


def test_the_footage_picture_has_even_sides_within_the_size_limits():
    footage_picture, DEFAULT_SIZE = _options.footage_picture, _options.DEFAULT_SIZE
    assert footage_picture(_bundle([767, 431])) == (768, 432)  # encoders need even sides
    assert footage_picture(_bundle(None)) == DEFAULT_SIZE      # no footage size recorded
    assert footage_picture(_bundle([20000, 10000])) == (8192, 4096)  # --size's 8192 limit
    assert footage_picture(_bundle([8, 6])) == (22, 16)  # and its 16, keeping the aspect


def test_play_shrinks_the_footage_picture_to_fit_the_screen(monkeypatch):
    monkeypatch.setattr(play, "_screen_size", lambda: (1024, 600))
    assert play.window_picture(_bundle([768, 576])) == (720, 540)  # 90% of 600 rows
    assert play.window_picture(_bundle([320, 240])) == (320, 240)  # never enlarged
    monkeypatch.setattr(play, "_screen_size", lambda: None)  # no screen known
    assert play.window_picture(_bundle([1920, 1080])) == (1280, 720)
    assert play.window_picture(_bundle([1080, 1920])) == (720, 1280)
    assert _options.even_picture((1920, 1080), (1280, 1280)) == (1280, 720)


def test_the_scripted_pointer_visits_the_near_and_the_far_floor(walkers):
    size = tuple(walkers.meta["frame_size"])
    player = Player(walkers, control="mouse", size=size, seed=0)
    fps = walkers.fps
    lo, hi = player.world.bounds
    # The rows of the picture the tank's floor fills: its far edge to its near one.
    floor = player.camera.project(np.array([[0.0, 0.0, lo[2]], [0.0, 0.0, hi[2]]]))[:, 1]
    top, bottom = max(0.0, floor[0]), min(float(size[1]), floor[1])
    pointer_rows, feet_rows = [], []
    for i in range(300):  # a 30 s clip at the footage's 10 fps: 8 spots
        player.apply_scripted_input(i / fps)
        player.world.step()
        pointer_rows.append(player.camera.project(player._pointer[None])[0, 1])
        feet_rows.append(player.camera.project(player.world.position[:1].astype(float))[0, 1])
    span = (max(pointer_rows) - min(pointer_rows)) / (bottom - top)  # 0.19 before
    assert span > 0.5, (min(pointer_rows), max(pointer_rows), top, bottom)
    # The walker follows: its drawn height (proportional to its feet's distance
    # below the horizon) changes by more than half over the clip (1.43x before).
    horizon = walkers.meta["camera"]["horizon_row"]
    heights = np.array(feet_rows) - horizon
    assert heights.max() / heights.min() > 1.5, (heights.min(), heights.max())
