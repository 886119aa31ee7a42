"""Benchmark: the steering tables of `vsprite build` (free play, D directions x (N+1) levels).

Times ``vsprite.precompute.graph.steering_tables`` (exactly what build runs after the
graph: the free-play table, one direction table per compass direction solved to
the tolerance, and ``blend_frames`` blend-in levels each) on a graph of 30,000
sprites with ``top-k`` successors each. Two graphs:

- ``fish`` (default): synthetic fish sprites (16 px tiles, to keep the cost stage
  short), their real ``top-k`` candidates, every candidate kept as an edge (no
  pruning: the hardest case for ``top-k``);
- ``random``: runs of zero-cost original transitions plus ``top-k - 1`` random
  jumps per sprite with random costs and random velocities.

Goal: <= 5 s for 8 directions x 6 levels at N = 30,000, top-k 20.

    python bench/bench_value_iteration.py                  # N = 30,000
    python bench/bench_value_iteration.py --sizes 5000 --graph random
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def fish_graph(n, k, seed=0):
    from vsprite.precompute.costs import sprite_features, transition_topk
    from vsprite.precompute.graph import edges_from_arrays
    from vsprite.precompute.graph.synthetic import swimming_sprites

    s = swimming_sprites(n, tile=16, seed=seed)
    cand = transition_topk(sprite_features(s.tiles, s.velocity, s.area), s.next_in_run(),
                           k=k, progress=None)
    ok = cand.target >= 0
    rows = np.repeat(np.arange(n), k).reshape(n, k)
    nir = s.next_in_run()
    src = np.r_[rows[ok], np.flatnonzero(nir)]
    tgt = np.r_[cand.target[ok], np.flatnonzero(nir) + 1]
    cost = np.r_[cand.cost[ok], np.zeros(int(nir.sum()), dtype=np.float32)]
    return edges_from_arrays(src, tgt, cost, n), s.velocity


def random_graph(n, k, seed=0):
    from vsprite.precompute.graph import edges_from_arrays

    rng = np.random.default_rng(seed)
    nir = rng.random(n) > 1 / 100
    nir[-1] = False
    jumps = np.repeat(np.arange(n), k - 1)
    src = np.r_[np.flatnonzero(nir), jumps]
    tgt = np.r_[np.flatnonzero(nir) + 1, rng.integers(0, n, size=jumps.shape[0])]
    cost = np.r_[np.zeros(int(nir.sum())), rng.gamma(2.0, 0.05, size=jumps.shape[0])]
    edges = edges_from_arrays(src, tgt, cost, n)
    # Every node needs an out-edge: the last one loops to the start.
    if (np.diff(edges.offsets) == 0).any():
        missing = np.flatnonzero(np.diff(edges.offsets) == 0)
        edges = edges_from_arrays(np.r_[edges.source(), missing],
                                  np.r_[edges.target, np.zeros_like(missing)],
                                  np.r_[edges.cost, np.full(missing.shape, 0.1)], n)
    angle = np.cumsum(rng.normal(0, 0.1, n))
    velocity = np.stack([np.cos(angle), np.sin(angle)], axis=1) * rng.uniform(0.5, 3, (n, 1))
    return edges, velocity


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[30000])
    p.add_argument("--top-k", type=int, default=20)
    p.add_argument("--directions", type=int, default=8)
    p.add_argument("--blend-frames", type=int, default=5)
    p.add_argument("--graph", choices=("fish", "random"), default="fish")
    p.add_argument("--repeat", type=int, default=3, help="runs; the best is reported")
    args = p.parse_args(argv)

    from vsprite.precompute.graph import BuildOptions, EdgeList, steering_tables

    options = BuildOptions(directions=args.directions, blend_frames=args.blend_frames)
    # Compile (or load the numba cache) outside the timing.
    tiny = EdgeList(np.array([0, 1, 2]), np.array([1, 0], dtype=np.int32),
                    np.array([0.1, 0.2], dtype=np.float32))
    steering_tables(tiny, np.ones((2, 2)), options)
    for n in args.sizes:
        t = time.perf_counter()
        graph, velocity = (fish_graph if args.graph == "fish" else random_graph)(n, args.top_k)
        made = time.perf_counter() - t
        best, tables = np.inf, None
        for _ in range(args.repeat):
            t = time.perf_counter()
            tables = steering_tables(graph, velocity, options)
            best = min(best, time.perf_counter() - t)
        levels = args.blend_frames + 1
        print(f"N = {n} ({args.graph} graph, {graph.n_edges} edges = "
              f"{graph.n_edges / n:.1f} per sprite; made in {made:.1f} s)")
        print(f"  free + {args.directions} directions x {levels} levels: {best:7.3f} s "
              f"(best of {args.repeat}; goal <= 5 s at N = 30,000)")
        print(f"  iterations (free, then per direction): {tables.iterations}")
        print(f"  largest residual: {max(tables.residual_direction + [tables.residual_free]):.2e}"
              f" (mean edge cost {float(graph.cost[graph.cost > 0].mean()):.3g})", flush=True)


if __name__ == "__main__":
    main()
