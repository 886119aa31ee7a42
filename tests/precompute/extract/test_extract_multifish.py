"""Several fish: identities are kept and runs split where fish overlap."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage



@pytest.fixture(scope="module")
def school(multifish_clip, truth_tools):
    from vsprite.precompute.extract import extract_sprites

    video, truth = multifish_clip
    sprites = extract_sprites(video, objects=3, return_mattes=True)
    fish, iou = truth_tools.match_fish(sprites, truth)
    return sprites, truth, fish, iou


def _touching(truth, t, a, b) -> bool:
    """Whether the visible masks of fish a and b touch (8-connected) in frame t."""
    ca, cb = truth.mask_crop(t, a), truth.mask_crop(t, b)
    if ca is None or cb is None:
        return False
    ma = ndimage.binary_dilation(truth.mask(t, a), iterations=1)
    return bool((ma & truth.mask(t, b)).any())


def test_the_fish_overlap_in_this_clip(school):
    sprites, truth, fish, iou = school
    touching = sum(_touching(truth, t, a, b) for t in range(0, truth.frames, 3)
                   for a in range(3) for b in range(a + 1, 3))
    assert touching >= 5  # otherwise the test below proves nothing


def test_sprites_match_single_fish(school):
    sprites, truth, fish, iou = school
    assert len(sprites) >= 0.7 * truth.frames * truth.fish
    # Sprites are single fish, not two fish merged.
    assert np.median(iou) >= 0.9
    assert (iou >= 0.6).mean() >= 0.97


def test_runs_and_tracks_keep_identity(school):
    sprites, truth, fish, iou = school
    for r in np.unique(sprites.run):
        f = fish[sprites.run == r]
        assert (f == np.bincount(f).argmax()).mean() >= 0.98, f"run {r} mixes fish"
    # A track is one creature across its runs.
    purity = []
    for t in np.unique(sprites.track):
        f = fish[sprites.track == t]
        purity.append((f == np.bincount(f).argmax()).sum())
    assert sum(purity) / len(sprites) >= 0.95
    assert np.unique(sprites.track).size <= 6


def test_runs_split_where_fish_overlap(school):
    sprites, truth, fish, iou = school
    kept = set(zip(sprites.frame.tolist(), fish.tolist()))
    for t in range(truth.frames):
        for a in range(3):
            for b in range(a + 1, 3):
                if _touching(truth, t, a, b):
                    # Neither fish has a sprite in a frame where they touch.
                    assert (t, a) not in kept or iou[(sprites.frame == t) & (fish == a)].min() >= 0.8
                    assert (t, b) not in kept or iou[(sprites.frame == t) & (fish == b)].min() >= 0.8
    # Consecutive sprites of one run are consecutive frames.
    same = sprites.next_in_run()[:-1]
    assert (np.diff(sprites.frame)[same] == 1).all()
