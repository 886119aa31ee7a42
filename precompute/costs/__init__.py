"""Distances and transition costs, for sprites and for whole frames.

Shared by ``vsprite build`` (sprites) and ``vsprite texture`` (whole-frame video
textures). All pairs run as blocked float32 matrix products
(``|a-b|^2 = |a|^2 + |b|^2 - 2 a.b``), converting uint8 images block by block;
chosen pairs are summed directly from the uint8 images.

Features
    :func:`sprite_features` (premultiplied RGBA tiles, per-channel weights, plus
    velocity and area terms, see :class:`CostWeights`) and :func:`frame_features`
    (RGB frames) return a :class:`TileFeatures`: rows whose Euclidean distance is
    ``D[i, j]``, produced block by block by ``TileFeatures.block(start, stop)``.

Sprites: streaming top-k (never holds N x N)
    :func:`transition_topk` ``(features, next_in_run, k, half_width, local_window)``
    returns :class:`Candidates` ``(target, cost)`` of shape ``(N, k)``: the best
    ``k`` local-minimum successors of every sprite by the windowed cost
    ``C[i -> j] = sum_k w_k D[i+1+k, j+k]`` (two-tap for ``half_width = 1``).

Sprites: candidates without the product (the default of ``vsprite build``)
    :func:`fast_transition_topk` (same arguments) -> the same :class:`Candidates`
    from a low-dimensional lower bound (principal directions of the tiles plus
    the residual norm) and exact costs of the candidates only; recall of the
    exact top-k >= 0.99 (see ``_candidates.py``). Chunks of rows are independent:
    :func:`prepare_candidates` then :func:`candidate_chunk` per row range.

Chosen pairs (no matrix)
    :func:`pair_distances` ``(features, first, second)`` -> ``D[first[k], second[k]]``
    (float64, pixel differences summed exactly in integers; the same ``D`` as
    :func:`distance_matrix`, for sprites or frames; a uint8 frame array stands for
    its :func:`frame_features`), and :func:`successor_distances` -> ``D[i, i+1]``.
    Symmetric video-texture playback needs only these.

Frames: full matrices
    :func:`distance_matrix` ``(features)`` -> ``D`` (N x N float32).
    :func:`window_filter` ``(D, half_width, next_in_run)`` -> ``D'[i, j] =
    sum_k w_k D[i+k, j+k]``; :func:`transition_cost_matrix` -> ``C[i, j]`` as above;
    :func:`topk_from_matrix` ``(C, next_in_run, k, local_window)`` -> the same
    :class:`Candidates` selection as the streaming path.

Candidate selection (both paths)
    Per row the ``k`` cheapest finite ``j != i`` that are local minima of the row
    within ``+-L`` in ``j``'s run. The original successor costs 0 and so rules out
    the jumps within ``L`` of it; a node with no original successor (the end of a
    run, or of a clip) is held to the same rule: no jump to the ``L`` frames
    before it in its own run (they would be a visible stutter back).

Windows and run breaks
    :func:`binomial_weights` ``(m)`` and :func:`run_bounds` ``(next_in_run)``. A
    window tap that would cross a run break is dropped and the other taps
    renormalised; the cost is ``inf`` when no tap remains (see ``_window.py``).
    ``next_in_run[i]`` is true when frame ``i+1`` followed frame ``i`` in the
    source; pass all true but the last for one continuous clip.

The candidates feed :mod:`vsprite.precompute.graph` (pruning, strongly connected
component, value iteration), which is generic over nodes with CSR out-edges.
A whole-frame video texture, for example:

>>> from vsprite.precompute import costs, graph                                  # doctest: +SKIP
>>> d = costs.distance_matrix(costs.frame_features(frames))   # (N, N) float32
>>> c = costs.transition_cost_matrix(d, 1, next_in_run)       # two-tap window
>>> cand = costs.topk_from_matrix(c, next_in_run, k=20, local_window=5)
>>> sigma = 2.5 * cand.mean_nonzero_cost()
>>> edges = graph.prune_candidates(cand.target, cand.cost, next_in_run, sigma)
>>> edges, kept = graph.subgraph(edges, graph.largest_scc(edges))
>>> value = graph.value_iteration(edges, alpha=0.99, tol=1e-9)  # .value, .residual

Units: with the default weights a distance is an RMS per-pixel difference
(colours in [0, 1], squared differences summed over channels), so costs of
sprites and of frames of any size are comparable.
"""

from typing import TYPE_CHECKING

from vsprite.lazy import lazy_exports

from ._weights import CostWeights

# Everything else loads numba on first use, so that importing this package (the
# CLI reads CostWeights' defaults) stays cheap.
_LAZY = {
    "TileFeatures": "._features", "sprite_features": "._features",
    "frame_features": "._features",
    "Candidates": "._topk", "transition_topk": "._topk", "topk_from_matrix": "._topk",
    "distance_matrix": "._topk", "block_rows_for": "._topk",
    "DEFAULT_BLOCK_BUDGET": "._topk",
    "fast_transition_topk": "._candidates", "candidate_chunk": "._candidates",
    "prepare_candidates": "._candidates",
    "pair_distances": "._pairs", "successor_distances": "._pairs",
    "binomial_weights": "._window", "run_bounds": "._window", "window_filter": "._window",
    "transition_cost_matrix": "._window",
}

if TYPE_CHECKING:  # what static tools and IDEs follow; at run time each name
    # loads on first use (tests/test_packaging.py keeps the two in step)
    from ._features import TileFeatures, frame_features, sprite_features
    from ._topk import (
        Candidates, DEFAULT_BLOCK_BUDGET, block_rows_for, distance_matrix, topk_from_matrix,
        transition_topk)
    from ._candidates import candidate_chunk, fast_transition_topk, prepare_candidates
    from ._pairs import pair_distances, successor_distances
    from ._window import binomial_weights, run_bounds, transition_cost_matrix, window_filter

__all__ = ["CostWeights", *_LAZY]


__getattr__ = lazy_exports(__name__, _LAZY, globals())
