"""The synthetic clips for video textures: their structure is what their truth says."""

import argparse

import numpy as np
import pytest

from vsprite.assets.synth import SCENES
from vsprite.assets.synth._backforth import backforth_clip
from vsprite.assets.synth._clip import load_clip_truth
from vsprite.assets.synth._pendulum import pendulum_clip
from vsprite.assets.synth._periodic import periodic_clip
from vsprite.precompute.footage import open_footage
from vsprite.precompute.texture import pair_distances


def test_pendulum_swings_slows_and_rests_while_the_light_dims():
    clip = pendulum_clip()
    t = clip.truth
    period, swing, rest = int(t["period"]), int(t["swing_frames"]), int(t["rest_start"])
    f = clip.frames
    assert f.shape == (288, 48, 64, 3) and f.dtype == np.uint8
    assert np.all(t["amplitude"][:swing] == t["max_amplitude"])
    assert np.all(np.diff(t["amplitude"][swing:rest]) < 0) and not t["amplitude"][rest:].any()
    np.testing.assert_array_equal(t["resting"], np.arange(len(clip)) >= rest)
    # A period apart while swinging: only noise; half a period apart: the other side
    # (except as it passes the bottom, where both halves look alike).
    i = np.arange(swing - period)
    same = pair_distances(f, i, i + period)
    sides = i[np.abs(t["angle"][i]) > 5]
    half = pair_distances(f, sides, sides + period // 2)
    assert same.max() < 0.3 * half.min()
    # Resting frames are all unlike each other (the lamp dims), more so further apart.
    r = np.arange(rest, len(clip) - 10)
    assert (pair_distances(f, r, r + 10) > 2 * pair_distances(f, r, r + 1)).all()
    # Released at the extreme: frame 0 is not the pendulum hanging still.
    assert pair_distances(f, [0], [rest])[0] > 4 * same.mean()


def test_periodic_clip_repeats_exactly_up_to_noise():
    clip = periodic_clip(period=16)
    f = clip.frames
    i = np.arange(len(clip) - 16)
    same = pair_distances(f, i, i + 16)
    for shift in range(1, 16):
        assert pair_distances(f, i, i + shift).min() > 2 * same.max(), shift
    np.testing.assert_array_equal(clip.truth["phase"], np.arange(len(clip)) % 16)


def test_backforth_clip_is_symmetric_about_its_turning_frames():
    clip = backforth_clip()
    x = clip.truth["position"]
    turning = clip.truth["turning"]
    assert len(turning) >= 6
    for c, hold in zip(turning, clip.truth["pause"]):
        # Positions mirror about the turning frame (c may be between two frames).
        r = np.arange(1, 6)
        lo, hi = np.floor(c - r).astype(int), np.ceil(c + r).astype(int)
        ok = (lo >= 0) & (hi < len(x))
        np.testing.assert_allclose(x[lo[ok]], x[hi[ok]], atol=0.5)
        first = int(round(c - (hold - 1) / 2))
        assert clip.truth["held"][first:first + hold].all()
        assert np.all(x[first:first + hold] == x[first])
        assert x[first - 1] != x[first] and x[first + hold] != x[first]
    assert clip.truth["held"].sum() == clip.truth["pause"].sum()


def test_same_seed_same_clip_and_a_shorter_clip_is_a_prefix():
    a = pendulum_clip(frames=60, seed=3)
    b = pendulum_clip(frames=60, seed=3)
    c = pendulum_clip(frames=60, seed=4)
    np.testing.assert_array_equal(a.frames, b.frames)
    assert (a.frames != c.frames).any()
    d = backforth_clip(frames=80, seed=1)
    e = backforth_clip(frames=120, seed=1)
    np.testing.assert_array_equal(d.frames, e.frames[:80])


@pytest.mark.parametrize("name", ["pendulum", "periodic", "backforth"])
def test_scenes_are_registered_for_vsprite_synth(tmp_path, name):
    scene = SCENES[name]
    parser = argparse.ArgumentParser()
    parser.add_argument("-o", "--output")
    scene.add_arguments(parser)
    out = tmp_path / name
    args = parser.parse_args(["-o", str(out), "--frames", "30", "--size", "64x64"])
    video, truth_path = scene.run(args)
    clip = open_footage(video)
    assert clip.size == (64, 64) and sum(1 for _ in clip) == 30
    truth = load_clip_truth(truth_path)
    assert truth["meta"]["scene"] == name and truth["meta"]["frames"] == 30
