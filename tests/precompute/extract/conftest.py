"""Shared, expensive data of the extraction tests: synthetic footage with truth."""

from __future__ import annotations

import numpy as np
import pytest


def matte_iou(matte, truth_crop) -> float:
    """IoU of an extracted ``(x0, y0, alpha u1)`` matte (alpha >= 0.5) and a truth crop."""
    if truth_crop is None:
        return 0.0
    x0, y0, alpha = matte
    tx0, ty0, tm = truth_crop
    m = alpha >= 128
    ux0, uy0 = min(x0, tx0), min(y0, ty0)
    ux1 = max(x0 + m.shape[1], tx0 + tm.shape[1])
    uy1 = max(y0 + m.shape[0], ty0 + tm.shape[0])
    a = np.zeros((uy1 - uy0, ux1 - ux0), bool)
    b = np.zeros_like(a)
    a[y0 - uy0:y0 - uy0 + m.shape[0], x0 - ux0:x0 - ux0 + m.shape[1]] = m
    b[ty0 - uy0:ty0 - uy0 + tm.shape[0], tx0 - ux0:tx0 - ux0 + tm.shape[1]] = tm
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 0.0


def match_fish(sprites, truth):
    """For each sprite: the true fish whose visible mask overlaps its matte most, and the IoU."""
    fish = np.zeros(len(sprites), np.int64)
    iou = np.zeros(len(sprites))
    for i in range(len(sprites)):
        scores = [matte_iou(sprites.mattes[i], truth.mask_crop(int(sprites.frame[i]), k))
                  for k in range(truth.fish)]
        fish[i] = int(np.argmax(scores))
        iou[i] = scores[fish[i]]
    return fish, iou


@pytest.fixture(scope="session")
def truth_tools():
    """The helpers above, for test modules (the test folders are not packages)."""
    import types

    return types.SimpleNamespace(matte_iou=matte_iou, match_fish=match_fish)


@pytest.fixture(scope="session")
def fishtank_clip(tmp_path_factory):
    """600 frames (20 s) of one fish, 480x360, encoded as the generator does."""
    from vsprite.assets.synth import load_truth, write_fishtank

    path = tmp_path_factory.mktemp("fishtank") / "tank.mp4"
    video, truth_path = write_fishtank(path, frames=600, seed=3, fish=1)
    return video, load_truth(truth_path)


@pytest.fixture(scope="session")
def fishtank_sprites(fishtank_clip):
    from vsprite.precompute.extract import extract_sprites

    video, truth = fishtank_clip
    sprites = extract_sprites(video, return_mattes=True)
    fish, iou = match_fish(sprites, truth)
    return sprites, truth, fish, iou


@pytest.fixture(scope="session")
def multifish_clip(tmp_path_factory):
    """450 frames of three fish that cross and overlap."""
    from vsprite.assets.synth import load_truth, write_fishtank

    path = tmp_path_factory.mktemp("multifish") / "school.mp4"
    video, truth_path = write_fishtank(path, frames=450, seed=2, fish=3)
    return video, load_truth(truth_path)
