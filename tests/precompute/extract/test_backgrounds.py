"""Background models other than the default median: running, image file, key colour."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image



def test_running_median(fishtank_clip, truth_tools):
    from vsprite.precompute.extract import extract_sprites

    video, truth = fishtank_clip
    sprites = extract_sprites(video, background="running", end=200, return_mattes=True)
    fish, iou = truth_tools.match_fish(sprites, truth)
    assert len(sprites) >= 150
    assert iou.mean() >= 0.85
    assert sprites.meta["background"] == "running"


def test_background_image(fishtank_clip, tmp_path, truth_tools):
    from vsprite.assets.synth import FishtankScene
    from vsprite.precompute.extract import extract_sprites

    video, truth = fishtank_clip
    plate = FishtankScene(1, seed=3).background  # the empty tank, exactly
    path = tmp_path / "empty.png"
    Image.fromarray(np.clip(plate + 0.5, 0, 255).astype(np.uint8)).save(path)
    sprites = extract_sprites(video, background=str(path), end=150, return_mattes=True)
    fish, iou = truth_tools.match_fish(sprites, truth)
    assert iou.mean() >= 0.9
    assert sprites.meta["background"].startswith("image:")


def test_background_image_of_wrong_size(fishtank_clip, tmp_path):
    from vsprite.errors import VspriteError
    from vsprite.precompute.extract import extract_sprites

    video, _ = fishtank_clip
    path = tmp_path / "small.png"
    Image.new("RGB", (100, 80)).save(path)
    with pytest.raises(VspriteError, match="small.png: background image is 100x80"):
        extract_sprites(video, background=str(path))


def _green_screen_clip(folder, frames=30, size=(160, 120)):
    """A red disc moving right on a #00ff00 screen with noise; returns true centres."""
    rng = np.random.default_rng(0)
    folder.mkdir()
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w]
    centres = []
    for t in range(frames):
        cx, cy = 40.0 + 2.0 * t, 60.0 + 10 * np.sin(t / 5)
        img = np.empty((h, w, 3), np.float64)
        img[:] = (0, 255, 0)
        img[np.hypot(xx - cx, yy - cy) <= 12] = (200, 30, 40)
        img += rng.normal(0, 3, img.shape)
        Image.fromarray(np.clip(img, 0, 255).astype(np.uint8)).save(folder / f"f{t}.png")
        centres.append((cx, cy))
    return np.array(centres)


def test_key_colour(tmp_path):
    from vsprite.precompute.extract import extract_sprites

    centres = _green_screen_clip(tmp_path / "frames")
    sprites = extract_sprites(tmp_path / "frames", background="#00ff00", fps=25)
    assert sprites.meta["background"] == "key:#00ff00"
    assert sprites.fps == 25
    assert len(sprites) == 30
    err = np.hypot(*(sprites.centroid - centres[sprites.frame]).T)
    assert np.median(err) < 0.5
    # Moving right at 2 px per frame at constant size: depth 1, velocity (2, 0).
    np.testing.assert_allclose(np.median(sprites.velocity[:, 0]), 2.0, rtol=0.1)


@pytest.mark.parametrize("text", ["#00ff0", "#gg0000", "nosuchfile.png"])
def test_bad_background_option(text):
    from vsprite.errors import VspriteError
    from vsprite.precompute.extract import parse_background

    with pytest.raises(VspriteError, match="--background"):
        parse_background(text)
