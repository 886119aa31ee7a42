"""Benchmark: the candidate stage of `vsprite build` on a Dask LocalCluster vs in-process.

Same synthetic fish sprites (64 x 64 RGBA), the default candidate stage
(``vsprite.precompute.costs.fast_transition_topk``), timed in-process and on a
``LocalCluster`` of 1 and 2 worker processes (one thread each, as
``vsprite build --workers N`` starts them), in one run. Checks that every
cluster result is identical to the in-process one. The rest of the build does not
run on the cluster, so it is left out.

    python bench/bench_distributed.py --size 30000
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--size", type=int, default=30000)
    p.add_argument("--tile", type=int, default=64)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = p.parse_args(argv)

    from distributed import Client, LocalCluster

    from vsprite.precompute.costs import fast_transition_topk, sprite_features
    from vsprite.precompute.graph import dask_chunk_mapper
    from vsprite.precompute.graph.synthetic import swimming_sprites

    s = swimming_sprites(args.size, tile=args.tile, seed=1)
    features = sprite_features(s.tiles, s.velocity, s.area)
    nir = s.next_in_run()
    small = (s.tiles[:300].copy(), s.velocity[:300].copy(), s.area[:300].copy(),
             nir[:300].copy())

    def warm():  # compile (or load from numba's cache) the kernels
        fast_transition_topk(sprite_features(*small[:3]), small[3], progress=False)

    warm()

    t = time.perf_counter()
    local = fast_transition_topk(features, nir, progress=False)
    base = time.perf_counter() - t
    print(f"N = {args.size}, {args.tile}x{args.tile} RGBA tiles")
    print(f"  in-process          : {base:8.2f} s")
    for workers in args.workers:
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            mapper = dask_chunk_mapper(client)
            # Compile the kernels in the workers first (numba's cache on disk
            # makes that a load; a real cluster pays it once per worker).
            client.run(warm)
            t = time.perf_counter()
            remote = fast_transition_topk(features, nir, progress=False, map_chunks=mapper)
            seconds = time.perf_counter() - t
        same = np.array_equal(remote.target, local.target) and np.array_equal(
            remote.cost, local.cost)
        print(f"  LocalCluster of {workers:2d}  : {seconds:8.2f} s   ({seconds / base:.2f}x "
              f"in-process; result {'identical' if same else 'DIFFERS'})", flush=True)


if __name__ == "__main__":
    main()
