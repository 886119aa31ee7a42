"""Candidates without the all-pairs product, against the exact all-pairs path."""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.precompute.costs import (candidate_chunk, fast_transition_topk, pair_distances,
                              prepare_candidates, sprite_features, transition_topk)
from vsprite.precompute.costs._candidates import lower_bound_rows, projection_basis
from vsprite.precompute.graph.synthetic import swimming_sprites


def _recall(exact, fast) -> float:
    hits = total = 0
    for e, f in zip(exact.target, fast.target):
        e = e[e >= 0]
        hits += int(np.isin(e, f).sum())
        total += e.size
    return hits / total


def _successor_kept(cand, nir) -> np.ndarray:
    i = np.flatnonzero(nir[:-1])
    return (cand.target[i] == (i + 1)[:, None]).any(axis=1)


def _check_against_exact(features, nir, k=20, half_width=1, local_window=5, min_recall=0.99):
    exact = transition_topk(features, nir, k=k, half_width=half_width,
                            local_window=local_window, progress=False)
    fast = fast_transition_topk(features, nir, k=k, half_width=half_width,
                                local_window=local_window, progress=False)
    assert fast.target.shape == exact.target.shape
    assert _recall(exact, fast) >= min_recall
    # The original successors are candidates in exactly the same rows, at cost 0.
    np.testing.assert_array_equal(_successor_kept(fast, nir), _successor_kept(exact, nir))
    # Every kept candidate is scored exactly: where both keep j, the costs agree
    # (the exact path's float32 Gram-matrix rounding aside).
    same = (fast.target == exact.target) & (fast.target >= 0)
    np.testing.assert_allclose(fast.cost[same], exact.cost[same], rtol=2e-3, atol=2e-4)
    # Rows are sorted by cost, then target; padding only at the end.
    finite = np.isfinite(fast.cost)
    assert (np.diff(np.where(finite, fast.cost, np.inf), axis=1) >= 0).all()
    assert ((fast.target >= 0) == finite).all()
    return exact, fast


@pytest.fixture(scope="module")
def fish():
    s = swimming_sprites(1500, tile=32, seed=3)
    return sprite_features(s.tiles, s.velocity, s.area), s.next_in_run()


def test_projection_gives_a_lower_bound_of_every_distance(fish):
    """D_lb = |[B^T x, r]_a - [B^T x, r]_b| <= D(a, b), and it is tight for near pairs."""
    features, _ = fish
    z = lower_bound_rows(features, projection_basis(features, 32))
    rng = np.random.default_rng(0)
    a = rng.integers(0, features.n, 3000)
    b = np.where(rng.random(3000) < 0.5, rng.integers(0, features.n, 3000),
                 np.minimum(a + 1, features.n - 1))
    exact = pair_distances(features, a, b)
    lower = np.sqrt(((z[a].astype(np.float64) - z[b]) ** 2).sum(axis=1))
    assert (lower <= exact * (1 + 1e-4) + 1e-6).all()
    near = exact < np.quantile(exact, 0.2)
    assert np.median(lower[near] / exact[near]) > 0.5


def test_fast_path_matches_the_exact_top_k_on_synthetic_fish(fish):
    features, nir = fish
    _check_against_exact(features, nir)


def test_fast_path_matches_with_a_wider_window_and_local_rule():
    s = swimming_sprites(900, tile=32, seed=5, run_length=(10, 60))
    features = sprite_features(s.tiles, s.velocity, s.area)
    _check_against_exact(features, s.next_in_run(), k=12, half_width=2, local_window=3)


def test_run_ends_never_jump_back_a_few_frames(fish):
    """The run-end rule of the exact path holds: no jump to the L sprites before."""
    features, nir = fish
    fast = fast_transition_topk(features, nir, k=20, local_window=5, progress=False)
    ends = np.flatnonzero(~nir)
    for i in ends:
        t = fast.target[i][fast.target[i] >= 0]
        assert not ((t < i) & (t > i - 5)).any()
        assert i not in t


def test_chunks_are_independent_of_how_rows_are_split(fish):
    """Any chunking gives the same candidates, bit for bit (the basis of a
    distributed build that writes the same bundle)."""
    features, nir = fish
    problem = prepare_candidates(features, nir, k=10)
    whole = candidate_chunk(problem, (0, features.n))
    for rows in (97, 512):
        parts = [candidate_chunk(problem, r) for r in problem.chunks(rows)]
        np.testing.assert_array_equal(np.concatenate([p.target for p in parts]), whole.target)
        np.testing.assert_array_equal(np.concatenate([p.cost for p in parts]), whole.cost)


def test_fast_path_matches_the_exact_top_k_on_vtest(opencv_sample):
    """Pedestrians of OpenCV's vtest.avi: real tiles, many runs, several walkers."""
    from vsprite.precompute.extract import extract_sprites

    s = extract_sprites(opencv_sample("vtest.avi"), objects=8, end=300, progress=False,
                        mirror=True)
    assert len(s) > 1000
    features = sprite_features(s.tiles, s.velocity, s.area)
    _check_against_exact(features, s.next_in_run())
