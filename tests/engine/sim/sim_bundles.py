"""Synthetic sprite bundles with known motion, for the simulation tests.

A "creature" is filmed in runs: inside a run the heading turns slowly and the speed
is steady, so every sprite's velocity is known. The transition graph holds the
original successors (cost 0, as the two-tap cost of a true successor is) plus the
cheapest jumps to other sprites, with a cost that grows with the velocity
difference. The direction, blend-in and free-play tables come from a plain
reference value iteration written the obvious way (FORMAT.md's formulas), so the
tests do not depend on the bundle builder.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from vsprite.bundle import load_bundle, save_bundle


def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def _min_over_edges(values, offsets):
    """Per-sprite minimum of per-edge ``values`` (CSR rows ``offsets``)."""
    return np.minimum.reduceat(values, offsets[:-1])


def value_iteration(edge_offsets, edge_target, edge_cost, term, alpha, tol=1e-6):
    """``V[i] = min over i's edges e=i->j of edge_cost[e] + term[j] + alpha * V[j]``."""
    value = np.zeros(len(edge_offsets) - 1)
    for _ in range(100_000):
        new = _min_over_edges(edge_cost + term[edge_target] + alpha * value[edge_target],
                              edge_offsets)
        if np.abs(new - value).max() < tol:
            return new
        value = new
    raise RuntimeError("value iteration did not converge")


def bundle_arrays(n_runs=24, run_length=40, jumps=6, speed=(1.0, 2.0), turn=0.02,
                  idle_runs=2, blend_frames=5, alpha=0.95, delta=2.0, jump_cost=1.0,
                  tile=8, directions=None, seed=0):
    """Arrays and metadata of a synthetic bundle.

    Run ``r`` heads at ``2*pi*r/n_runs`` in its middle and turns by ``turn`` radians
    per frame; the last ``idle_runs`` runs are slow (``0.6 * speed[0]``). The
    ``directions`` (radians, increasing) default to the 8 compass ones. Returns
    ``(meta, arrays)`` ready for :func:`vsprite.bundle.save_bundle`.
    """
    rng = np.random.default_rng(seed)
    n = n_runs * run_length
    run = np.repeat(np.arange(n_runs), run_length).astype(np.int32)
    t = np.tile(np.arange(run_length), n_runs) - run_length / 2
    base = 2 * np.pi * np.arange(n_runs) / n_runs + rng.uniform(-0.05, 0.05, n_runs)
    turn_rate = rng.uniform(-turn, turn, n_runs)
    run_speed = rng.uniform(speed[0], speed[1], n_runs)
    run_speed[n_runs - idle_runs:] = 0.6 * speed[0]
    heading = base[run] + turn_rate[run] * t
    speed_of = run_speed[run]
    velocity = np.stack([np.cos(heading), np.sin(heading)], 1) * speed_of[:, None]

    # Edges: the original successor (cost 0) and jumps into the `jumps` other runs
    # whose best frame is closest in velocity (one jump per run, the local best, as
    # the builder prunes), plus a fixed penalty so that no jump is free.
    targets, costs, offsets = [], [], [0]
    diff = np.linalg.norm(velocity[:, None, :] - velocity[None, :, :], axis=2)
    for i in range(n):
        row_t, row_c = [], []
        if i + 1 < n and run[i + 1] == run[i]:
            row_t.append(i + 1)
            row_c.append(0.0)
        per_run = diff[i].reshape(n_runs, run_length)
        best_frame = per_run.argmin(axis=1)
        best_diff = per_run[np.arange(n_runs), best_frame]
        best_diff[run[i]] = np.inf
        for r in np.argsort(best_diff, kind="stable")[:jumps]:
            row_t.append(int(r * run_length + best_frame[r]))
            row_c.append(jump_cost + 2.0 * float(best_diff[r]) ** 2)
        targets += row_t
        costs += row_c
        offsets.append(len(targets))
    edge_offsets = np.array(offsets, np.int64)
    edge_target = np.array(targets, np.int32)
    edge_cost = np.array(costs, np.float64)

    graph = csr_matrix((np.ones(len(edge_target)), edge_target, edge_offsets), shape=(n, n))
    if connected_components(graph, directed=True, connection="strong")[0] != 1:
        raise ValueError("synthetic graph is not strongly connected; use more jumps")

    directions = (np.arange(8) * (np.pi / 4) if directions is None
                  else np.asarray(directions, np.float64))
    n_dir = len(directions)
    angle = np.arctan2(velocity[:, 1], velocity[:, 0])
    moving = speed_of > 0.9 * speed[0]
    direction_cost = np.where(moving[None, :],
                              delta * np.abs(_wrap(angle[None, :] - directions[:, None])),
                              delta * np.pi / 2)
    value_direction = np.zeros((n_dir, blend_frames + 1, n))
    zero = np.zeros(n)
    for d in range(n_dir):
        value_direction[d, 0] = value_iteration(edge_offsets, edge_target, edge_cost,
                                                direction_cost[d], alpha)
        for level in range(1, blend_frames + 1):
            prev = value_direction[d, level - 1]
            value_direction[d, level] = _min_over_edges(
                edge_cost + alpha * prev[edge_target], edge_offsets)
    value_free = value_iteration(edge_offsets, edge_target, edge_cost, zero, alpha)

    tiles = np.zeros((n, tile, tile, 4), np.uint8)
    tiles[:, 2:-2, 2:-2] = 255
    arrays = {
        "tiles": tiles,
        "tile_bounds": np.tile(np.array([2, 2, tile - 2, tile - 2], np.uint16), (n, 1)),
        "velocity": velocity.astype(np.float32),
        "depth": np.ones(n, np.float32),
        "scale": np.ones(n, np.float32),
        "run": run,
        "frame": np.arange(n, dtype=np.int32),
        "mirrored": np.zeros(n, np.uint8),
        "source_index": np.arange(n, dtype=np.int32),
        "edge_offsets": edge_offsets,
        "edge_target": edge_target,
        "edge_cost": edge_cost.astype(np.float32),
        "directions": directions.astype(np.float32),
        "direction_cost": direction_cost.astype(np.float32),
        "value_direction": value_direction.astype(np.float32),
        "value_free": value_free.astype(np.float32),
    }
    nonzero = edge_cost[edge_cost > 0]
    meta = {"fps": 25.0, "tile": tile, "tile_scale": 0.25, "alpha": alpha, "p": 1.0,
            "sigma": float(0.5 * nonzero.mean()), "blend_frames": blend_frames,
            "plane": "image", "source": "synthetic", "producer": "tests"}
    return meta, arrays


def make_bundle(path, plane="image", fps=25.0, **kwargs):
    """Write a synthetic bundle to ``path`` and load it back through the validator."""
    meta, arrays = bundle_arrays(**kwargs)
    meta["plane"] = plane
    meta["fps"] = float(fps)
    save_bundle(path, meta, arrays)
    return load_bundle(path)
