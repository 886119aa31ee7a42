"""Symmetric playback on a clip that goes forward and back with pauses."""

import numpy as np
import pytest

from vsprite.assets.synth._backforth import backforth_clip
from vsprite.texture import TexturePlayer
from vsprite.precompute.texture import (TextureOptions, analyse, analyse_symmetry, build_texture,
                                pair_distances, successor_distances, symmetry_weights)


@pytest.fixture(scope="module")
def clip():
    return backforth_clip()


@pytest.fixture(scope="module")
def symmetric(clip):
    return analyse(clip.frames, clip.fps, "symmetric", TextureOptions(), progress=False)


def test_weights_favour_near_frames():
    w = symmetry_weights(5)
    assert w.sum() == pytest.approx(1.0)
    assert (np.diff(w) < 0).all()


def test_symmetric_analysis_finds_the_turning_frames(clip, symmetric):
    turning = clip.truth["turning"]
    points = symmetric.symmetry.points
    assert len(turning) >= 6 and set(clip.truth["pause"]) >= {1, 2}  # odd and even pauses
    for t in turning:
        assert np.abs(points - t).min() <= 1, (t, points)
    for p in points:
        assert np.abs(turning - p).min() <= 1, (p, turning)
    # Mid-motion frames are far from symmetric.
    value = symmetric.symmetry.value
    far = np.abs(np.arange(len(value))[:, None] - turning[None, :]).min(axis=1) > 3
    assert value[far & (np.arange(len(value)) > 5)].max() < 0.45


def test_the_symmetric_analysis_skips_the_all_pairs_matrix(clip, symmetric):
    assert symmetric.distance is None and symmetric.cost is None
    # Same answer when the full matrix is at hand (hybrid mode computes it).
    from vsprite.precompute.costs import distance_matrix, frame_features

    d = distance_matrix(frame_features(clip.frames), progress=False)
    with_matrix = analyse_symmetry(clip.frames, 5, 0.3, 5, distance=d)
    np.testing.assert_array_equal(with_matrix.points, symmetric.symmetry.points)
    np.testing.assert_allclose(with_matrix.value, symmetric.symmetry.value, atol=2e-3)


def test_symmetric_playback_never_jumps_more_than_an_original_step(clip, symmetric):
    texture = build_texture(symmetric)
    seq = TexturePlayer(texture, seed=4).take(5000)
    f = seq.frames.astype(np.int64)
    steps = pair_distances(clip.frames, f[:-1], f[1:])
    assert steps.max() <= successor_distances(clip.frames).max() + 1e-9
    assert set(np.abs(np.diff(f))) == {1}
    # It reverses at the symmetry points (and at the two ends) only, and at each
    # point about as often as the per-visit rule allows.
    d = seq.directions.astype(int)
    reversals = f[1:][d[1:] != d[:-1]]
    allowed = set(symmetric.symmetry.points.tolist()) | {0, len(clip) - 1}
    assert set(reversals.tolist()) <= allowed
    assert len(set(reversals.tolist()) & set(symmetric.symmetry.points.tolist())) >= 3
    assert len(seq.cuts()) == 0


def test_reversal_probabilities_start_at_half_the_symmetry(symmetric):
    sym = symmetric.symmetry
    np.testing.assert_allclose(sym.reversal[sym.points], sym.value[sym.points] / 2, rtol=1e-6)
    assert sym.reversal[0] == sym.reversal[-1] == 1.0
    others = np.setdiff1d(np.arange(1, len(sym.reversal) - 1), sym.points)
    assert not sym.reversal[others].any()
