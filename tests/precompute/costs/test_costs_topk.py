"""The tiled, streaming cost stage against references written the obvious way."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from vsprite.precompute.costs import (CostWeights, binomial_weights, distance_matrix, frame_features,
                              run_bounds, sprite_features, topk_from_matrix,
                              transition_cost_matrix, transition_topk, window_filter)
from vsprite.precompute.graph.synthetic import swimming_sprites


def _runs(n, breaks):
    """next_in_run with run ends at the given indices (and at n-1)."""
    nir = np.ones(n, dtype=bool)
    nir[list(breaks)] = False
    nir[-1] = False
    return nir


def _reference_distance(tiles, velocity, area, w: CostWeights):
    """D[i, j] in float64, straight from the definition in CostWeights."""
    t = tiles.astype(np.float64) / 255.0
    pixels = tiles.shape[1] * tiles.shape[2]
    n = tiles.shape[0]
    speed = np.sqrt(np.mean(np.sum(velocity.astype(np.float64) ** 2, axis=1)))
    mean_area = area.astype(np.float64).mean()
    d = np.zeros((n, n))
    for i in range(n):
        diff = t - t[i]
        rgb = (diff[..., :3] ** 2).sum(axis=(1, 2, 3)) / pixels
        alpha = (diff[..., 3] ** 2).sum(axis=(1, 2)) / pixels
        dv = ((velocity - velocity[i]) ** 2).sum(axis=1) / speed ** 2
        da = ((area - area[i]) / mean_area) ** 2
        d[i] = np.sqrt(w.image * rgb + w.alpha * alpha + w.velocity * dv + w.area * da)
    return d


def _reference_candidates(d, nir, m, k, local, hold_run_ends=True):
    """Windowed costs, local minima and top-k, with plain loops.

    ``hold_run_ends=False`` drops the run ends' rule (the selection before it).
    """
    n = d.shape[0]
    start, end = run_bounds(nir)
    w = binomial_weights(m)
    c = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(n):
            num = den = 0.0
            for t, kk in enumerate(range(-m, m)):
                s, q = i + 1 + kk, j + kk
                if start[i] <= s < end[i] and start[j] <= q < end[j]:
                    num += w[t] * d[s, q]
                    den += w[t]
            if den > 0:
                c[i, j] = num / den
    targets, costs = [], []
    for i in range(n):
        row = c[i].copy()
        row[i] = np.inf
        keep = []
        for j in range(n):
            if j == i or not np.isfinite(row[j]):
                continue
            if hold_run_ends and end[i] == i + 1 and i - local < j < i and j >= start[i]:
                continue  # a run end makes no jump back within L in its own run
            lo, hi = max(j - local, start[j]), min(j + local + 1, end[j])
            if all(row[q] > row[j] or (row[q] == row[j] and q > j)
                   for q in range(lo, hi) if q != j):
                keep.append(j)
        keep.sort(key=lambda j: (row[j], j))
        targets.append(keep[:k])
        costs.append([row[j] for j in keep[:k]])
    return targets, costs


@pytest.fixture(scope="module")
def small_set():
    s = swimming_sprites(150, tile=12, seed=3, run_length=(20, 45))
    rng = np.random.default_rng(0)
    # Noise breaks exact ties between synthetic tiles.
    noise = rng.integers(0, 3, size=s.tiles.shape, dtype=np.uint8)
    tiles = np.minimum(s.tiles.astype(np.int32) + noise, 255).astype(np.uint8)
    return tiles, s.velocity, s.area, s.next_in_run()


# A budget below the whole feature set's size makes the blocks stream through the
# two reusable conversion buffers instead of one converted copy.
@pytest.mark.parametrize("m, local, k, block, budget", [
    (1, 5, 8, 37, None), (2, 3, 6, 50, None), (1, 0, 10, 64, None), (2, 5, 8, 37, 1 << 16)])
def test_tiled_topk_equals_dense_reference(small_set, m, local, k, block, budget):
    tiles, velocity, area, nir = small_set
    weights = CostWeights(image=1.0, alpha=0.7, velocity=0.05, area=0.02)
    features = sprite_features(tiles, velocity, area, weights)
    extra = {} if budget is None else {"budget": budget}
    got = transition_topk(features, nir, k=k, half_width=m, local_window=local,
                          block_rows=block, progress=False, **extra)
    d = _reference_distance(tiles, velocity, area, weights)
    ref_t, ref_c = _reference_candidates(d, nir, m, k, local)
    n = tiles.shape[0]
    mismatched = 0
    for i in range(n):
        row_t = [j for j in got.target[i] if j >= 0]
        if row_t != ref_t[i]:
            mismatched += 1
            continue
        np.testing.assert_allclose(got.cost[i, :len(row_t)], ref_c[i], rtol=2e-4, atol=2e-5)
    assert mismatched == 0
    assert (got.target[got.cost == np.inf] == -1).all()


def test_original_transition_costs_zero_and_run_ends_can_jump(small_set):
    tiles, velocity, area, nir = small_set
    features = sprite_features(tiles, velocity, area)
    got = transition_topk(features, nir, k=10, progress=False)
    has_next = np.flatnonzero(nir)
    # The original successor is the best candidate, at exactly zero cost.
    assert (got.target[has_next, 0] == has_next + 1).all()
    assert (got.cost[has_next, 0] == 0).all()
    # Run ends have candidates (jumps elsewhere), with positive costs.
    ends = np.flatnonzero(~nir)
    assert (got.target[ends, 0] >= 0).all()
    assert (got.cost[ends, 0] > 0).all() and np.isfinite(got.cost[ends, 0]).all()


def _near_behind(targets, nodes, start, local):
    """Per node: does any target lie among the ``local - 1`` nodes before it in its run?"""
    t = np.asarray(targets)
    i = np.asarray(nodes)[:, None]
    return ((t > i - local) & (t < i) & (t >= start[nodes][:, None])).any(axis=1)


@pytest.mark.parametrize("dense", [False, True])
def test_run_ends_make_no_stutter_back(small_set, dense):
    """A run end is held to its neighbours' rule: no jump to the L sprites before it.

    The others get the rule from their zero-cost original successor; without it
    a run end's list holds jumps one or two frames back in its own run.
    """
    tiles, velocity, area, nir = small_set
    local, k = 5, 8
    features = sprite_features(tiles, velocity, area)
    d = distance_matrix(features, progress=False)
    if dense:
        got = topk_from_matrix(transition_cost_matrix(d, 1, nir), nir, k=k, local_window=local)
    else:
        got = transition_topk(features, nir, k=k, local_window=local, block_rows=40,
                              progress=False)
    start, _ = run_bounds(nir)
    ends = np.flatnonzero(~nir)
    # The data has the problem: without the rule some run ends would stutter back.
    before, _ = _reference_candidates(d.astype(np.float64), nir, 1, k, local,
                                      hold_run_ends=False)
    old = [np.array(before[i] + [-1] * (k - len(before[i]))) for i in ends]
    assert _near_behind(old, ends, start, local).sum() >= 2
    assert not _near_behind(got.target[ends], ends, start, local).any()
    assert (got.target[ends] >= 0).all()          # the lists fill up from farther away
    # The same rule every sprite with a successor keeps through that successor.
    inner = np.flatnonzero(nir)
    assert not _near_behind(got.target[inner], inner, start, local).any()


def test_a_periodic_clip_end_jumps_to_the_same_phase():
    """Known truth: the clip's last frame continues whole periods back, never one frame back."""
    period, n, local, k = 12, 75, 4, 10
    t = np.arange(n)
    x = np.arange(24)
    # A soft bar swinging sinusoidally: frames one period apart are equal (but for noise).
    centre = 12 + 7 * np.sin(2 * np.pi * t / period)
    bar = np.exp(-0.5 * ((x[None, :] - centre[:, None]) / 1.5) ** 2)
    frames = np.repeat((200 * bar)[:, None, :, None], 6, axis=1).repeat(3, axis=3)
    rng = np.random.default_rng(5)
    frames = np.clip(frames + rng.normal(0, 1.0, frames.shape), 0, 255).astype(np.uint8)
    nir = np.ones(n, dtype=bool)
    nir[-1] = False
    d = distance_matrix(frame_features(frames), progress=False)
    # Half-width 2: the last frame's cost compares the two frames before the cut,
    # so the swing's direction counts, not only its position.
    got = topk_from_matrix(transition_cost_matrix(d, 2, nir), nir, k=k, local_window=local)
    last = n - 1
    targets = got.target[last][got.target[last] >= 0]
    # Exactly the frames in phase with the missing frame n (j - 2 >= 0 for both taps).
    assert sorted(targets.tolist()) == list(range((n % period), last, period))
    # Without the rule the list would also hold the frame just before the last one.
    before, _ = _reference_candidates(d.astype(np.float64), nir, 2, k, local,
                                      hold_run_ends=False)
    assert last - 1 in before[last]


def test_streaming_matches_topk_from_dense_matrix(small_set):
    tiles, velocity, area, nir = small_set
    features = sprite_features(tiles, velocity, area)
    streamed = transition_topk(features, nir, k=7, half_width=2, local_window=4,
                               block_rows=40, progress=False)
    c = transition_cost_matrix(distance_matrix(features, block_rows=33, progress=False), 2, nir)
    dense = topk_from_matrix(c, nir, k=7, local_window=4)
    agree = (streamed.target == dense.target).all(axis=1)
    assert agree.mean() == 1.0
    np.testing.assert_allclose(streamed.cost, dense.cost, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("budget", [None, 1 << 12])  # 4 kB: streamed through the buffers
def test_distance_matrix_of_frames_matches_definition(budget):
    rng = np.random.default_rng(1)
    frames = rng.integers(0, 256, size=(61, 9, 7, 3), dtype=np.uint8)
    frames[5] = frames[4]  # a duplicate frame: distance exactly 0 off the diagonal too
    extra = {} if budget is None else {"budget": budget}
    d = distance_matrix(frame_features(frames), block_rows=16, progress=False, **extra)
    f = frames.reshape(61, -1).astype(np.float64) / 255.0
    # Squared differences summed over channels, averaged over pixels.
    ref = np.sqrt(((f[:, None, :] - f[None, :, :]) ** 2).sum(axis=2) / (9 * 7))
    np.testing.assert_allclose(d, ref, atol=2e-4)
    assert (d == d.T).all()
    assert (np.diag(d) == 0).all()
    assert d[4, 5] < 1e-3


def test_window_filter_and_transition_costs_never_cross_run_breaks():
    rng = np.random.default_rng(2)
    n = 30
    d = rng.uniform(0.1, 1.0, size=(n, n)).astype(np.float32)
    d = (d + d.T) / 2
    np.fill_diagonal(d, 0)
    nir = _runs(n, [9, 10, 19])  # runs 0-9, 10, 11-19, 20-29
    filt = window_filter(d, 1, nir)
    cost = transition_cost_matrix(d, 1, nir)
    # Interior: the two-tap formulas.
    assert filt[5, 25] == pytest.approx((d[4, 24] + d[5, 25]) / 2)
    assert cost[5, 25] == pytest.approx((d[5, 24] + d[6, 25]) / 2)
    # j starts a run: only the tap D[i+1, j] exists (renormalised).
    assert cost[5, 11] == pytest.approx(d[6, 11])
    # i ends a run: only the tap D[i, j-1] exists.
    assert cost[9, 25] == pytest.approx(d[9, 24])
    # i ends a run and j starts one: nothing is known.
    assert cost[9, 20] == np.inf
    # A one-sprite run (10) has no valid tap towards a run start ...
    assert cost[10, 11] == np.inf
    # ... and the original successor always costs 0.
    assert (cost[np.flatnonzero(nir), np.flatnonzero(nir) + 1] == 0).all()
    # Binomial window: weights 1, 3, 3, 1 over 8.
    np.testing.assert_allclose(binomial_weights(2), [1 / 8, 3 / 8, 3 / 8, 1 / 8])
    cost2 = transition_cost_matrix(d, 2, nir)
    want = (d[4, 23] + 3 * d[5, 24] + 3 * d[6, 25] + d[7, 26]) / 8
    assert cost2[5, 25] == pytest.approx(want, rel=1e-6)


def test_streaming_never_holds_the_full_matrix():
    n = 3000
    rng = np.random.default_rng(4)
    tiles = rng.integers(0, 256, size=(n, 4, 4, 4), dtype=np.uint8)
    nir = np.ones(n, dtype=bool)
    nir[::100] = False
    features = sprite_features(tiles)
    tracemalloc.start()
    try:
        transition_topk(features, nir, k=5, block_rows=256, progress=False)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    full = n * n * 4
    assert peak < full / 4, f"peak {peak / 1e6:.1f} MB vs full matrix {full / 1e6:.1f} MB"


@pytest.fixture(scope="module")
def odd_set():
    """61 sprites (a size that is a multiple of no block size but 1 and 61)."""
    s = swimming_sprites(61, tile=8, seed=5, run_length=(9, 20))
    rng = np.random.default_rng(1)
    noise = rng.integers(0, 3, size=s.tiles.shape, dtype=np.uint8)
    tiles = np.minimum(s.tiles.astype(np.int32) + noise, 255).astype(np.uint8)
    return sprite_features(tiles, s.velocity, s.area), s.next_in_run()


@pytest.mark.parametrize("budget", [None, 1 << 10])  # 1 kB: every block streamed
def test_every_block_size_gives_the_dense_top_k(odd_set, budget):
    # Issue 10: with blocks no taller than the halo (m + L), several leading row
    # blocks clamp to the same first row and reused a block that was too short;
    # the merge then read past it (garbage costs such as 4.6e-44).
    features, nir = odd_set
    k, m, local = 6, 1, 5
    c = transition_cost_matrix(distance_matrix(features, progress=False), m, nir)
    dense = topk_from_matrix(c, nir, k=k, local_window=local)
    extra = {} if budget is None else {"budget": budget}
    for rows in range(1, 71):
        got = transition_topk(features, nir, k=k, half_width=m, local_window=local,
                              block_rows=rows, progress=False, **extra)
        same = (got.target == dense.target).all(axis=1)
        assert same.all(), f"block_rows={rows}: rows {np.flatnonzero(~same).tolist()} differ"
        np.testing.assert_allclose(got.cost, dense.cost, rtol=1e-5, atol=1e-6,
                                   err_msg=f"block_rows={rows}")
