"""The synthetic fish tank: determinism, motion coverage, ground truth."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from vsprite.assets.synth import FishtankScene, load_truth, simulate_paths
from vsprite.assets.synth._fishtank import COMPASS, Camera


@pytest.fixture(scope="module")
def default_paths():
    """The motion of the default footage: 1800 frames, one fish, 480x360."""
    return simulate_paths(1800, 1, Camera(480, 360, 480.0), seed=1, fps=30.0)


def test_same_seed_same_frames_and_prefix_stable():
    a = FishtankScene(80, seed=5, fish=2, size=(160, 120))
    b = FishtankScene(40, seed=5, fish=2, size=(160, 120))
    c = FishtankScene(40, seed=6, fish=2, size=(160, 120))
    for t in (0, 17, 39):
        fa, ta = a.render(t)
        fb, tb = b.render(t)
        np.testing.assert_array_equal(fa, fb)
        np.testing.assert_array_equal(ta.centroid, tb.centroid)
    assert not np.array_equal(a.render(17)[0], c.render(17)[0])


def test_all_eight_directions_many_times(default_paths):
    heading = np.degrees(default_paths.heading[:, 0])
    for k, theta in enumerate(np.degrees(COMPASS)):
        near = np.abs((heading - theta + 180) % 360 - 180) < 15
        edges = np.flatnonzero(np.diff(np.r_[0, near.astype(int), 0])).reshape(-1, 2)
        stretches = (edges[:, 1] - edges[:, 0]) >= 15
        assert near.mean() >= 0.05, f"direction {theta} rarely used"
        assert stretches.sum() >= 2, f"direction {theta} never held for long"


def test_sixteen_headings_are_each_held(default_paths):
    """The default fish's footage (assets/build_fish_bundle.sh): 16 headings, the
    half-way ones held as long as the compass ones; the 8-heading footage only
    passes the half-way ones while turning."""
    def longest_holds(paths):
        heading = np.degrees(paths.heading[:, 0])
        out = []
        for theta in np.arange(16) * 22.5:
            near = np.abs((heading - theta + 180) % 360 - 180) < 5
            edges = np.flatnonzero(np.diff(np.r_[0, near.astype(int), 0])).reshape(-1, 2)
            out.append(int((edges[:, 1] - edges[:, 0]).max()) if len(edges) else 0)
        return np.array(out)

    sixteen = simulate_paths(2250, 1, Camera(480, 360, 480.0), seed=1, fps=30.0, headings=16)
    assert (longest_holds(sixteen) >= 15).all()
    assert (longest_holds(default_paths)[1::2] <= 8).all()
    turn = np.degrees(np.abs(np.angle(np.exp(1j * np.diff(sixteen.heading[:, 0])))))
    assert turn.max() <= 5.0 + 1e-6


def test_depth_and_speed_vary(default_paths):
    z = default_paths.position[:, 0, 2]
    assert 1.5 <= z.max() / z.min() <= 2.0
    speed = default_paths.speed[20:, 0]
    assert speed.max() / speed.min() >= 1.8
    # Tail beats faster when swimming faster.
    dphase = np.diff(np.unwrap(default_paths.tail_phase[:, 0]))[20:]
    assert np.corrcoef(dphase, speed[1:] if speed.size > dphase.size else speed)[0, 1] > 0.95


def test_turns_are_smooth(default_paths):
    turn = np.degrees(np.abs(np.angle(np.exp(1j * np.diff(default_paths.heading[:, 0])))))
    assert turn.max() <= 5.0 + 1e-6


def test_fish_stay_mostly_inside():
    scene = FishtankScene(1800, seed=1)
    touches = 0
    for t in range(0, 1800, 30):
        _, truth = scene.render(t)
        x0, y0, m = truth.masks[0]
        touches += x0 == 0 or y0 == 0 or x0 + m.shape[1] == 480 or y0 + m.shape[0] == 360
    assert touches <= 3


def test_visible_masks_respect_occlusion():
    scene = FishtankScene(300, seed=2, fish=3, size=(320, 240))
    overlaps = 0
    for t in range(0, 300, 5):
        _, truth = scene.render(t)
        full = [np.zeros((240, 320), bool) for _ in range(3)]
        for k, entry in enumerate(truth.masks):
            if entry is not None:
                x0, y0, m = entry
                full[k][y0:y0 + m.shape[0], x0:x0 + m.shape[1]] = m
                ys, xs = np.nonzero(full[k])
                np.testing.assert_allclose(truth.centroid[k], (xs.mean(), ys.mean()))
        assert not (full[0] & full[1]).any() and not (full[0] & full[2]).any() \
            and not (full[1] & full[2]).any()
        overlaps += sum(bool(((full[a] | full[b]).sum()) < truth.area[a] + truth.area[b] + 1)
                        for a in range(3) for b in range(a + 1, 3))
    assert overlaps > 0


def test_synth_command_writes_video_and_truth(tmp_path):
    from vsprite.precompute.footage import open_footage

    out = tmp_path / "tank.mp4"
    cmd = [sys.executable, "-m", "vsprite.precompute", "synth", "fishtank", "-o", str(out),
           "--frames", "24", "--seed", "3", "--fish", "2", "--size", "160x120"]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    truth = load_truth(tmp_path / "tank.truth.npz")
    assert truth.frames == 24 and truth.fish == 2 and truth.size == (160, 120)
    assert truth.centroid.shape == (24, 2, 2) and truth.velocity_world.shape == (24, 2, 3)
    assert truth.meta["camera"]["focal"] > 0
    clip = open_footage(out)
    assert clip.size == (160, 120) and sum(1 for _ in clip) == 24
    # The true mask is where the decoded frame differs from the empty tank.
    scene = FishtankScene(24, seed=3, fish=2, size=(160, 120))
    frame = dict(clip)[10]
    from scipy import ndimage

    diff = np.abs(frame.astype(float) - scene.background).sum(-1)
    union = truth.mask(10, 0) | truth.mask(10, 1)
    assert union.sum() > 100
    assert (diff[union] > 30).mean() > 0.8
    assert (diff[~ndimage.binary_dilation(union, iterations=2)] > 60).mean() < 0.01
    # Deterministic: the same command gives the same truth bytes and the same
    # frames. (x264 through PyAV does not always give identical bitstreams here,
    # so the video is compared after decoding.)
    first_truth = (tmp_path / "tank.truth.npz").read_bytes()
    first_frames = np.stack([f for _, f in open_footage(out)]).astype(np.int16)
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    assert (tmp_path / "tank.truth.npz").read_bytes() == first_truth
    again = np.stack([f for _, f in open_footage(out)]).astype(np.int16)
    assert np.abs(again - first_frames).mean() < 0.5


def test_synth_bad_options(tmp_path):
    r = subprocess.run([sys.executable, "-m", "vsprite.precompute", "synth", "fishtank", "-o",
                        str(tmp_path / "no" / "tank.mp4"), "--frames", "5"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert "does not exist" in r.stderr
    r = subprocess.run([sys.executable, "-m", "vsprite.precompute", "synth", "fishtank", "-o",
                        str(tmp_path / "t.mp4"), "--size", "big"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "WIDTHxHEIGHT" in r.stderr
