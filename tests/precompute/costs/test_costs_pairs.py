"""Distances of chosen pairs: the same D as the all-pairs matrix, for frames and sprites."""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.precompute.costs import (CostWeights, distance_matrix, frame_features, pair_distances,
                              sprite_features, successor_distances)


@pytest.fixture(scope="module")
def frames():
    rng = np.random.default_rng(7)
    f = rng.integers(0, 256, size=(40, 11, 9, 3), dtype=np.uint8)
    f[6] = f[5]  # a duplicate: distance exactly 0
    return f


def _pairs(n, count, seed):
    rng = np.random.default_rng(seed)
    return rng.integers(0, n, size=count), rng.integers(0, n, size=count)


def test_frame_pairs_equal_the_distance_matrix(frames):
    d = distance_matrix(frame_features(frames), block_rows=16, progress=False)
    a, b = _pairs(len(frames), 300, 1)
    got = pair_distances(frames, a, b)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, d[a, b], rtol=1e-5, atol=2e-6)
    # The same through the features object, and exactly the definition in float64.
    np.testing.assert_allclose(pair_distances(frame_features(frames), a, b), got,
                               rtol=1e-12, atol=0)
    f = frames.reshape(len(frames), -1).astype(np.float64)
    ref = np.sqrt(((f[a] - f[b]) ** 2).sum(axis=1) / (11 * 9)) / 255.0
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=0)
    assert pair_distances(frames, [5, 3], [6, 3]).tolist() == [0.0, 0.0]


def test_sprite_pairs_follow_the_weights_and_extra_terms():
    rng = np.random.default_rng(2)
    n = 30
    tiles = rng.integers(0, 256, size=(n, 8, 8, 4), dtype=np.uint8)
    velocity = rng.normal(size=(n, 2))
    area = rng.uniform(20, 60, size=n)
    weights = CostWeights(image=0.8, alpha=1.7, velocity=0.3, area=0.05)
    features = sprite_features(tiles, velocity, area, weights)
    d = distance_matrix(features, progress=False)
    a, b = _pairs(n, 200, 3)
    np.testing.assert_allclose(pair_distances(features, a, b), d[a, b], rtol=1e-5, atol=2e-6)
    # The extra terms count: without them the distances differ.
    plain = pair_distances(sprite_features(tiles, weights=weights), a, b)
    assert np.abs(plain - d[a, b]).max() > 0.01


def test_successor_distances_and_bad_indices(frames):
    d = distance_matrix(frame_features(frames), progress=False)
    i = np.arange(len(frames) - 1)
    np.testing.assert_allclose(successor_distances(frames), d[i, i + 1], rtol=1e-5, atol=2e-6)
    assert successor_distances(frames)[5] == 0.0
    with pytest.raises(ValueError, match="out of range"):
        pair_distances(frames, [0], [len(frames)])
    with pytest.raises(ValueError, match="out of range"):
        pair_distances(frames, [0, 1], [1])
    with pytest.raises(ValueError, match="uint8"):
        pair_distances(frames.astype(np.float32), [0], [1])
