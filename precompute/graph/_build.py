"""``vsprite build``: from a sprite set to the arrays and metadata of a sprite bundle.

Stages: windowed transition costs and the best candidates of every sprite
(:mod:`vsprite.precompute.costs`), pruning against the original transition, the largest
strongly connected component, then the value tables: free play, one table per
compass direction and its blend-in levels.

Units. Costs are in the units of :class:`vsprite.precompute.costs.CostWeights` (about an
RMS per-pixel difference), raised to the power ``p``. ``sigma`` and ``delta``
are given as multiples of measured scales, so that the defaults suit any
footage: ``sigma`` (temperature of ``exp(-F/sigma)``, and the pruning margin
``sigma * ln(1/keep_ratio)``) in units of the mean non-zero candidate cost;
``delta`` (direction cost per radian) in units of the mean non-zero edge cost of
the final graph; ``still_speed`` (below which a sprite's heading fades out of the
direction term) as a fraction of the median sprite speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vsprite.errors import VspriteError
from vsprite.precompute.costs import fast_transition_topk, sprite_features, transition_topk

from ._edges import EdgeList, largest_scc, prune_candidates, subgraph
from ._footage_camera import footage_camera_meta
from ._options import COMPRESSED_ARRAYS, MIN_SPRITES, BuildOptions
from ._rollout import greedy_rollouts, heading_error
from ._values import (bellman_residual, blend_in_values, compass_directions, direction_cost,
                      value_iteration)


@dataclass
class BuiltBundle:
    """What :func:`build_bundle` returns: ready for :func:`vsprite.bundle.save_bundle`."""

    meta: dict
    arrays: dict
    compress: tuple = COMPRESSED_ARRAYS

    def save(self, path):
        """Validate and write the bundle atomically (``vsprite.bundle.save_bundle``)."""
        from vsprite.bundle import save_bundle

        return save_bundle(path, self.meta, self.arrays, compress=self.compress)


def tile_bounds(tiles: np.ndarray, chunk: int = 8192) -> np.ndarray:
    """Opaque bounds ``x0, y0, x1, y1`` (exclusive) of each tile; zeros if empty.

    In chunks of tiles, so the temporary masks stay small for any N.
    """
    if tiles.shape[0] > chunk:
        return np.concatenate([tile_bounds(tiles[a:a + chunk], chunk)
                               for a in range(0, tiles.shape[0], chunk)])
    opaque = tiles[..., 3] > 0                       # (N, T, T): y, x
    cols = opaque.any(axis=1)                        # (N, T) over x
    rows = opaque.any(axis=2)                        # (N, T) over y
    t = tiles.shape[1]
    x0 = np.argmax(cols, axis=1)
    x1 = t - np.argmax(cols[:, ::-1], axis=1)
    y0 = np.argmax(rows, axis=1)
    y1 = t - np.argmax(rows[:, ::-1], axis=1)
    bounds = np.stack([x0, y0, x1, y1], axis=1)
    bounds[~cols.any(axis=1)] = 0
    return bounds.astype(np.uint16)


def run_ids(next_in_run: np.ndarray) -> np.ndarray:
    """Run id per node from the original-successor flags (0, 1, ... in order)."""
    n = next_in_run.shape[0]
    out = np.zeros(n, dtype=np.int32)
    if n > 1:
        out[1:] = np.cumsum(~next_in_run[:-1])
    return out


def individual_ids(sprites) -> np.ndarray | None:
    """The individual each sprite shows (FORMAT.md ``individual``), from the
    extraction's track ids: a mirrored copy is its original's individual, and
    footage that never shows two tracks in one frame is one creature (the
    tracker lost it and found it again), individual 0. None: no track ids."""
    arrays = sprites.arrays()
    track = arrays.get("track")
    if track is None or len(track) == 0:
        return None
    track = np.asarray(track, np.int64).copy()
    mirrored = np.asarray(arrays.get("mirrored", np.zeros(len(track))), bool)
    if mirrored.any() and (~mirrored).any():
        # The extraction numbers a mirrored copy's track after all originals.
        offset = int(track[~mirrored].max()) + 1
        back = track[mirrored] - offset
        if back.min() >= 0 and back.max() < offset:
            track[mirrored] = back
    frame = np.asarray(arrays["frame"], np.int64)[~mirrored]
    pairs = np.unique(np.stack([frame, track[~mirrored]], 1), axis=0)
    if len(np.unique(pairs[:, 0])) == len(pairs):
        return np.zeros(len(track), np.int32)
    return np.unique(track, return_inverse=True)[1].astype(np.int32).reshape(-1)


def velocity_coverage(velocity: np.ndarray, directions: np.ndarray,
                      still_speed: float) -> np.ndarray:
    """Sprites moving within +-pi/D of each direction (and at least ``still_speed``)."""
    v = np.asarray(velocity, dtype=np.float64)
    heading = np.arctan2(v[:, 1], v[:, 0])
    moving = np.hypot(v[:, 0], v[:, 1]) >= still_speed
    half = np.pi / len(directions)
    diff = np.abs(np.angle(np.exp(1j * (heading[None, :] - directions[:, None]))))
    return ((diff <= half) & moving[None, :]).sum(axis=1)


@dataclass
class SteeringTables:
    """The value tables of one graph (see :func:`steering_tables`)."""

    directions: np.ndarray          # (D,) float64 radians
    direction_cost: np.ndarray      # (D, N) float32
    value_direction: np.ndarray     # (D, L, N) float32
    value_free: np.ndarray          # (N,) float32
    delta: float
    still_speed: float
    residual_free: float
    residual_direction: list
    iterations: list


def steering_tables(graph: EdgeList, velocity: np.ndarray,
                    options: BuildOptions = BuildOptions()) -> SteeringTables:
    """Free-play, direction and blend-in tables of a graph of moving sprites.

    ``delta``, ``still_speed`` and the tolerance are scaled as the module says:
    by the mean non-zero edge cost and the median speed.
    """
    n = graph.n_nodes
    velocity = np.asarray(velocity, dtype=np.float64)
    positive_edges = graph.cost[graph.cost > 0]
    edge_unit = float(positive_edges.mean(dtype=np.float64)) if positive_edges.size else 1.0
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    still = options.still_speed * float(np.median(speed)) if n else 0.0
    delta = options.delta * edge_unit
    tol = options.tolerance * edge_unit
    directions = compass_directions(options.directions)
    # Solve with the float32 direction costs the bundle stores, so the stored
    # tables satisfy the runtime's equations exactly up to float32 rounding.
    dcost = direction_cost(velocity, directions, delta, still).astype(np.float32)

    free = value_iteration(graph, options.alpha, tol=tol)
    levels = options.blend_frames + 1
    values = np.empty((options.directions, levels, n), dtype=np.float32)
    residuals, iterations = [], [free.iterations]
    for d in range(options.directions):
        solved = value_iteration(graph, options.alpha, node_cost=dcost[d], tol=tol,
                                 init=free.value)
        values[d] = blend_in_values(graph, solved.value, options.alpha, options.blend_frames)
        residuals.append(solved.residual)
        iterations.append(solved.iterations)
    return SteeringTables(directions, dcost, values, free.value.astype(np.float32), delta,
                          still, free.residual, residuals, iterations)


def build_bundle(sprites, options: BuildOptions = BuildOptions(), source: str | None = None,
                 producer: str = "vsprite build", progress: bool | None = None,
                 map_chunks=None) -> BuiltBundle:
    """Build a sprite bundle from a :class:`~vsprite.precompute.extract.SpriteSet`.

    Parameters
    ----------
    sprites : SpriteSet
        Loaded or freshly extracted sprites.
    options : BuildOptions
    source : str, optional
        Name of the input, for error messages and metadata.
    producer : str
        What made the bundle (e.g. the command line).
    progress : bool or None
        Progress bars (None: on a terminal only).
    map_chunks : callable, optional
        Runs the candidate chunks elsewhere (``map_chunks(problem)``,
        see :func:`vsprite.precompute.costs.fast_transition_topk`), e.g. on a Dask cluster
        (:func:`vsprite.precompute.graph.dask_chunk_mapper`); the bundle is the same.
        Ignored with ``options.exact``.

    Raises
    ------
    VspriteError
        Too few sprites, or a graph without a cycle.
    """
    options.check()
    name = source or (str(sprites.path) if getattr(sprites, "path", None) else "sprites")
    n_in = len(sprites)
    if n_in < MIN_SPRITES:
        raise VspriteError(f"{name}: only {n_in} sprites; vsprite build needs at least "
                           f"{MIN_SPRITES} (extract more footage)")
    next_in_run = sprites.next_in_run()
    if not next_in_run.any():
        raise VspriteError(f"{name}: no sprite has an original successor (every run is one "
                           f"frame long), so there is no motion to learn from")

    # 1. Costs and candidates (the expensive part).
    features = sprite_features(sprites.tiles, sprites.velocity, sprites.area, options.weights)
    if options.exact:
        candidates = transition_topk(features, next_in_run, k=options.top_k,
                                     half_width=options.window,
                                     local_window=options.local_window, progress=progress)
    else:
        candidates = fast_transition_topk(features, next_in_run, k=options.top_k,
                                          half_width=options.window,
                                          local_window=options.local_window,
                                          progress=progress, map_chunks=map_chunks)
    cost = candidates.cost.astype(np.float64) ** options.power
    positive = cost[np.isfinite(cost) & (cost > 0)]
    candidate_unit = float(positive.mean()) if positive.size else 1.0
    sigma = options.sigma * candidate_unit

    # 2. Graph: prune, keep the largest strongly connected component.
    edges = prune_candidates(candidates.target, cost.astype(np.float32), next_in_run, sigma,
                             options.keep_ratio)
    scc = largest_scc(edges)
    if scc.sum() < 2:
        raise VspriteError(
            f"{name}: the transition graph has no cycle, so every walk would reach a dead "
            f"end (try a smaller --keep-ratio, a larger --top-k, or longer footage)")
    graph, kept = subgraph(edges, scc)
    kept_next = next_in_run[kept].copy()
    kept_next[:-1] &= kept[1:] == kept[:-1] + 1
    kept_next[-1] = False

    # 3. Value tables.
    velocity = sprites.velocity[kept].astype(np.float64)
    tables = steering_tables(graph, velocity, options)
    dcost, value_direction, value_free = (tables.direction_cost, tables.value_direction,
                                          tables.value_free)
    directions = tables.directions

    # Every sprite kept (the usual case): the tiles themselves, not a copy (at
    # 200,000 64 px sprites a copy is 3.3 GB more).
    all_kept = kept.shape[0] == n_in and bool((kept == np.arange(n_in)).all())
    tiles = sprites.tiles if all_kept else sprites.tiles[kept]
    arrays = {
        "tiles": tiles,
        "tile_bounds": tile_bounds(tiles),
        "velocity": sprites.velocity[kept].astype(np.float32),
        "depth": sprites.depth[kept].astype(np.float32),
        "scale": sprites.scale[kept].astype(np.float32),
        "run": run_ids(kept_next),
        "frame": sprites.frame[kept].astype(np.int32),
        "mirrored": sprites.mirrored[kept].astype(np.uint8),
        "source_index": kept.astype(np.int32),
        "edge_offsets": graph.offsets,
        "edge_target": graph.target,
        "edge_cost": graph.cost,
        "directions": directions.astype(np.float32),
        "direction_cost": dcost,
        "value_direction": value_direction,
        "value_free": value_free,
    }
    if getattr(sprites, "background", None) is not None:
        arrays["background"] = sprites.background
    individual = individual_ids(sprites)
    if individual is not None:
        arrays["individual"] = np.unique(individual[kept], return_inverse=True)[1].astype(
            np.int32).reshape(-1)

    stats = _statistics(arrays, graph, n_in, options, tables)
    meta_in = dict(sprites.meta)
    meta = {
        "fps": float(meta_in.get("fps", 25.0)),
        "tile": int(sprites.tiles.shape[1]),
        "tile_scale": float(meta_in.get("tile_scale", 1.0)),
        "alpha": float(options.alpha),
        "p": float(options.power),
        "sigma": float(sigma),
        "delta": float(tables.delta),
        "still_speed": float(tables.still_speed),
        "blend_frames": int(options.blend_frames),
        "plane": meta_in.get("plane", "image"),
        "frame_size": meta_in.get("frame_size"),
        "source": meta_in.get("source", name),
        "sprites_file": name,
        "producer": producer,
        "options": options.as_meta(),
        "stats": stats,
    }
    camera = footage_camera_meta(meta_in, sprites.arrays())
    if camera is not None:
        meta["camera"] = camera
    compress = COMPRESSED_ARRAYS if options.compress else ("background",)
    return BuiltBundle(meta, arrays, compress)


def _statistics(arrays, graph: EdgeList, n_in, options, tables: "SteeringTables") -> dict:
    n = graph.n_nodes
    velocity = arrays["velocity"]
    directions = tables.directions
    still = tables.still_speed
    coverage = velocity_coverage(velocity, directions, still)
    # Sample rollouts: from random starts, how well each direction table steers.
    rng = np.random.default_rng(options.seed)
    starts = rng.integers(0, n, size=20)
    d_count = len(directions)
    direction = np.repeat(np.arange(d_count), starts.shape[0])
    paths = greedy_rollouts(arrays, options.alpha, options.blend_frames, direction,
                            np.tile(starts, d_count), options.blend_frames + 100)
    err = heading_error(velocity, paths[:, options.blend_frames + 1:],
                        directions[direction], still)
    err_deg = np.degrees(err.reshape(d_count, -1).mean(axis=1))
    residual_stored = bellman_residual(graph, arrays["value_free"], options.alpha)
    return {
        "sprites_in": int(n_in),
        "sprites": int(n),
        "edges": int(graph.n_edges),
        "mean_successors": float(graph.n_edges / max(n, 1)),
        "scc_fraction": float(n / max(n_in, 1)),
        "jump_edges": int(graph.n_edges - np.count_nonzero(
            arrays["run"][1:] == arrays["run"][:-1])),
        "residual_free": float(tables.residual_free),
        "residual_free_stored": float(residual_stored),
        "residual_direction_max": float(max(tables.residual_direction, default=0.0)),
        "iterations": [int(i) for i in tables.iterations],
        "coverage": [int(c) for c in coverage],
        "rollout_heading_error_deg": [round(float(e), 2) for e in err_deg],
        "mean_edge_cost": float(graph.cost.mean(dtype=np.float64)) if graph.n_edges else 0.0,
    }
