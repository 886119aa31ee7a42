"""The transition graph and its future-cost tables; building sprite bundles.

Generic over nodes with CSR out-edges, so whole-frame video textures use the
same machinery as sprites:

Graph
    :class:`EdgeList` ``(offsets, target, cost)``; :func:`edges_from_arrays`;
    :func:`prune_candidates` (threshold against the original transition; the
    local-minimum half of the pruning is in :func:`vsprite.precompute.costs.transition_topk`);
    :func:`largest_scc`; :func:`subgraph`.

Dead ends, for graphs that keep every node (whole-frame video textures)
    :func:`reaching` (the nodes with a path into a set); :func:`close_to_component`
    (no edge leaves the component, every node reaches it, through added
    candidate jumps where needed); :func:`fill_dead_ends` (a node without
    out-edges gets its cheapest candidate).

Values (``F[e] = cost[e] + node_cost[j] + alpha V[j]``, ``V[i] = min_e F[e]``)
    :func:`value_iteration` (policy iteration with a Gauss-Seidel fallback; the
    Bellman residual comes back in :class:`ValueResult`), :func:`bellman_backup`,
    :func:`bellman_residual`, :func:`blend_in_values`, :func:`direction_cost`,
    :func:`compass_directions`.

Bundles
    :class:`BuildOptions`, :func:`build_bundle` -> :class:`BuiltBundle`
    ``(meta, arrays)`` with ``.save(path)``; :func:`steering_tables` (the
    free-play, direction and blend-in tables of any graph of moving sprites); :func:`greedy_rollouts` and
    :func:`heading_error` follow the tables as the runtime does.

On a Dask cluster
    ``with cluster(scheduler=ADDRESS or workers=N) as map_chunks:
    build_bundle(..., map_chunks=map_chunks)`` (:func:`dask_chunk_mapper` for a
    ``Client`` of your own): the same bundle, byte for byte.
"""

from typing import TYPE_CHECKING

from vsprite.lazy import lazy_exports

from ._options import MIN_SPRITES, BuildOptions

# The rest loads numba and scipy on first use, so that importing this package
# (the CLI reads BuildOptions' defaults) stays cheap.
_LAZY = {
    "BuiltBundle": "._build", "SteeringTables": "._build", "build_bundle": "._build",
    "run_ids": "._build", "steering_tables": "._build", "tile_bounds": "._build",
    "velocity_coverage": "._build",
    "dask_chunk_mapper": "._distributed", "cluster": "._distributed",
    "EdgeList": "._edges", "edges_from_arrays": "._edges", "largest_scc": "._edges",
    "prune_candidates": "._edges", "subgraph": "._edges",
    "close_to_component": "._dead_ends", "fill_dead_ends": "._dead_ends",
    "reaching": "._dead_ends",
    "greedy_rollouts": "._rollout", "heading_error": "._rollout",
    "padded_successors": "._rollout",
    "ValueResult": "._values", "bellman_backup": "._values", "bellman_residual": "._values",
    "blend_in_values": "._values", "compass_directions": "._values",
    "direction_cost": "._values", "value_iteration": "._values",
}

if TYPE_CHECKING:  # what static tools and IDEs follow; at run time each name
    # loads on first use (tests/test_packaging.py keeps the two in step)
    from ._build import (
        BuiltBundle, SteeringTables, build_bundle, run_ids, steering_tables, tile_bounds,
        velocity_coverage)
    from ._distributed import cluster, dask_chunk_mapper
    from ._edges import EdgeList, edges_from_arrays, largest_scc, prune_candidates, subgraph
    from ._dead_ends import close_to_component, fill_dead_ends, reaching
    from ._rollout import greedy_rollouts, heading_error, padded_successors
    from ._values import (
        ValueResult, bellman_backup, bellman_residual, blend_in_values, compass_directions,
        direction_cost, value_iteration)

__all__ = ["MIN_SPRITES", "BuildOptions", *_LAZY]


__getattr__ = lazy_exports(__name__, _LAZY, globals())
