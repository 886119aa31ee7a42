"""Benchmark: loading a sprite bundle (``vsprite.bundle.load_bundle``, with validation).

Writes a bundle of N sprites (synthetic fish, 64 x 64 RGBA tiles, 20 edges per
sprite, 8 directions x 6 levels), once with the tiles stored (what `vsprite
build` writes by default) and once deflated (``--compress``), and times
``load_bundle`` on each
(file in the page cache; best of ``--repeat``).

Goal: <= 0.5 s at N = 10,000.

    python bench/bench_bundle_load.py                 # N = 10,000
    python bench/bench_bundle_load.py --sizes 2000
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def make_bundle(n, tile, k, seed=0):
    """Bundle arrays of plausible content, without running the build."""
    from vsprite.precompute.graph import compass_directions, tile_bounds
    from vsprite.precompute.graph.synthetic import swimming_sprites

    s = swimming_sprites(n, tile=tile, seed=seed)
    rng = np.random.default_rng(seed)
    offsets = np.arange(n + 1, dtype=np.int64) * k
    target = rng.integers(0, n, size=n * k).astype(np.int32)
    target[::k] = (np.arange(n) + 1) % n
    d, levels = 8, 6
    arrays = {
        "tiles": s.tiles, "tile_bounds": tile_bounds(s.tiles), "velocity": s.velocity,
        "depth": s.depth, "scale": s.scale, "run": s.run, "frame": s.frame,
        "mirrored": s.mirrored, "source_index": np.arange(n, dtype=np.int32),
        "edge_offsets": offsets, "edge_target": target,
        "edge_cost": rng.uniform(0, 0.2, n * k).astype(np.float32),
        "directions": compass_directions(d).astype(np.float32),
        "direction_cost": rng.uniform(0, 1, (d, n)).astype(np.float32),
        "value_direction": rng.uniform(0, 10, (d, levels, n)).astype(np.float32),
        "value_free": rng.uniform(0, 10, n).astype(np.float32),
    }
    meta = {"fps": 30.0, "tile": tile, "tile_scale": 1.0, "alpha": 0.99, "sigma": 0.5,
            "blend_frames": levels - 1, "p": 1.0, "source": "bench"}
    return meta, arrays


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[10000])
    p.add_argument("--tile", type=int, default=64)
    p.add_argument("--top-k", type=int, default=20)
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args(argv)

    from vsprite.bundle import load_bundle, save_bundle
    from vsprite.precompute.graph._options import COMPRESSED_ARRAYS

    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            meta, arrays = make_bundle(n, args.tile, args.top_k)
            print(f"N = {n} sprites, {args.tile}x{args.tile} tiles, {args.top_k} edges each")
            for label, compress in (("tiles stored (build default)", ()),
                                    ("tiles deflated (--compress) ", COMPRESSED_ARRAYS)):
                path = save_bundle(Path(tmp) / f"b{n}.vsb", meta, arrays, compress=compress)
                load_bundle(path)  # page cache
                best = np.inf
                for _ in range(args.repeat):
                    t = time.perf_counter()
                    bundle = load_bundle(path)
                    best = min(best, time.perf_counter() - t)
                assert bundle.n_sprites == n
                size = path.stat().st_size / 2**20
                print(f"  {label}: {best:6.3f} s  ({size:6.1f} MB file; goal <= 0.5 s at "
                      f"10,000)", flush=True)


if __name__ == "__main__":
    main()
