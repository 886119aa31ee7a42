"""The default build (fast candidates) against `vsprite build --exact`."""

from __future__ import annotations

import numpy as np

from vsprite.precompute.graph import BuildOptions, build_bundle


def _original_edges(arrays) -> set:
    """(source sprite, target sprite) of the edges that follow the footage."""
    src = np.repeat(np.arange(arrays["edge_offsets"].shape[0] - 1),
                    np.diff(arrays["edge_offsets"]))
    tgt = arrays["edge_target"]
    index = arrays["source_index"]
    follows = index[tgt] == index[src] + 1
    return set(zip(index[src[follows]].tolist(), index[tgt[follows]].tolist()))


def test_fast_and_exact_builds_agree(fish_sprites, fish_built):
    exact = build_bundle(fish_sprites, BuildOptions(exact=True), source="fish.sprites",
                         progress=False)
    assert fish_built.meta["options"]["exact"] is False
    assert exact.meta["options"]["exact"] is True
    fast_stats, exact_stats = fish_built.meta["stats"], exact.meta["stats"]
    # The same component, and the same original-successor edges.
    np.testing.assert_array_equal(fish_built.arrays["source_index"],
                                  exact.arrays["source_index"])
    assert _original_edges(fish_built.arrays) == _original_edges(exact.arrays)
    # Nearly the same jumps: edges within 2 %, and the same steering.
    assert abs(fast_stats["edges"] - exact_stats["edges"]) <= 0.02 * exact_stats["edges"]
    err_fast = np.array(fast_stats["rollout_heading_error_deg"])
    err_exact = np.array(exact_stats["rollout_heading_error_deg"])
    assert np.abs(err_fast - err_exact).max() <= 3.0
    assert abs(fish_built.meta["sigma"] - exact.meta["sigma"]) <= 0.01 * exact.meta["sigma"]
