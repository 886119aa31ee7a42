"""Benchmark: whole-frame video textures (``vsprite texture``).

1. Analysis time (random mode: all-pairs distances, window, candidates, pruning,
   component, value iteration) for clips of ``--frames`` frames at ``--size``,
   against the bare float32 matrix products of the same shape and blocking in
   the same run (the upper-triangle blocks the analysis multiplies), and the
   ratio; and the symmetric mode's analysis (mirrored pairs only) for comparison.
2. The loop dynamic programme (table, back-pointers, scheduling) for
   ``--loop-lengths`` L and ``--primitives`` primitive loops.
3. Synthesis speed of random, symmetric and hybrid play in frames per second,
   against real time (the clip's frame rate).

    python bench/bench_texture.py                        # 1,000 and 5,000 frames at 320x240
    python bench/bench_texture.py --frames 200 --size 160x120 --loop-lengths 100 \\
        --primitives 100 --steps 100000                  # a quick check

The clip is synthetic: a textured plate drifting and turning slowly, with noise,
so that the frames are all different but similar (like a waving tree). 5,000
frames at 320x240 hold 1.2 GB of pixels and take several minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def synthetic_clip(frames: int, size, seed: int = 0) -> np.ndarray:
    """A slowly drifting, gently swaying texture with noise, ``(N, H, W, 3)`` uint8."""
    w, h = size
    rng = np.random.default_rng(seed)
    big = rng.integers(0, 256, (h // 4 + 16, w // 4 + 16, 3)).astype(np.float32)
    # A smooth plate: upsample coarse noise (nearest, then a box blur).
    plate = np.repeat(np.repeat(big, 4, axis=0), 4, axis=1)
    kernel = 5
    for axis in (0, 1):
        plate = sum(np.roll(plate, s, axis=axis) for s in range(kernel)) / kernel
    out = np.empty((frames, h, w, 3), dtype=np.uint8)
    for t in range(frames):
        dx = int(8 + 6 * np.sin(2 * np.pi * t / 97.0) + 2 * np.sin(2 * np.pi * t / 23.0))
        dy = int(8 + 5 * np.sin(2 * np.pi * t / 61.0))
        frame = plate[dy:dy + h, dx:dx + w] + rng.normal(0, 3, (h, w, 3))
        out[t] = np.clip(frame, 0, 255)
    return out


def bare_products(n: int, dim: int) -> float:
    """Seconds for the float32 block products of an ``n x dim`` Gram matrix's upper triangle."""
    from vsprite.precompute.costs import block_rows_for

    rows = min(block_rows_for(dim), n)
    rng = np.random.default_rng(1)
    a = rng.standard_normal((rows, dim), dtype=np.float32)
    b = rng.standard_normal((rows, dim), dtype=np.float32)
    blocks = -(-n // rows)
    np.matmul(a, b.T)  # warm up BLAS threads
    t0 = time.perf_counter()
    for i in range(blocks):
        np.matmul(a, a.T)  # a diagonal block: numpy uses the symmetric product, as there
        for _ in range(i + 1, blocks):
            np.matmul(a, b.T)
    return time.perf_counter() - t0


def bench_analysis(n: int, size) -> None:
    from vsprite.precompute.texture import TextureOptions, analyse

    frames = synthetic_clip(n, size)
    analyse(frames[:min(n, 300)], 30.0, "random", TextureOptions(), progress=False)  # warm up
    t0 = time.perf_counter()
    analysis = analyse(frames, 30.0, "random", TextureOptions(), progress=False)
    total = time.perf_counter() - t0
    dim = int(np.prod(frames.shape[1:]))
    bare = bare_products(n, dim)
    parts = ", ".join(f"{k} {v:.2f} s" for k, v in analysis.timings.items())
    print(f"analysis  {n:6d} frames {size[0]}x{size[1]}: {total:8.2f} s ({parts}); "
          f"bare matrix products {bare:8.2f} s; ratio {total / bare:5.2f}; "
          f"{analysis.graph.n_edges} edges")
    t0 = time.perf_counter()
    analyse(frames, 30.0, "symmetric", TextureOptions(), progress=False)
    symmetric = time.perf_counter() - t0
    print(f"          symmetric mode (mirrored pairs only): {symmetric:8.2f} s, "
          f"{total / symmetric:5.1f} x faster than random mode's analysis")


def bench_loops(length: int, primitives: int, frames: int = 2000) -> None:
    from vsprite.precompute.texture import PrimitiveLoops, compound_loop_table, find_loop

    rng = np.random.default_rng(2)
    source = rng.integers(20, frames, primitives)
    span = rng.integers(10, max(12, length // 2), primitives)
    target = np.maximum(source - span + 1, 0)
    loops = PrimitiveLoops(source.astype(np.int64), target.astype(np.int64),
                           rng.uniform(0.01, 0.1, primitives))
    compound_loop_table(loops, 8)  # compile
    t0 = time.perf_counter()
    compound_loop_table(loops, length)
    table = time.perf_counter() - t0
    t0 = time.perf_counter()
    loop = find_loop(loops, length)
    whole = time.perf_counter() - t0
    print(f"loops     L = {length:4d}, {primitives:4d} primitive loops: table {table:7.3f} s, "
          f"table + choice + schedule {whole:7.3f} s (loop of {loop.length} frames, "
          f"{loop.jumps.shape[0]} jumps)")


def bench_synthesis(steps: int, frames: int = 1000, degree: int = 8, fps: float = 30.0) -> None:
    from vsprite.texture import TexturePlayer, texture_from_arrays

    rng = np.random.default_rng(3)
    src = np.r_[np.arange(frames - 1), np.repeat(np.arange(frames), degree)]
    tgt = np.r_[np.arange(1, frames), rng.integers(0, frames, frames * degree)]
    keep = src != tgt
    src, tgt = src[keep], tgt[keep]
    cost = np.where(tgt == src + 1, 0.0, rng.uniform(0.05, 1.0, src.shape[0]))
    order = np.lexsort((cost, src))
    offsets = np.zeros(frames + 1, np.int64)
    np.cumsum(np.bincount(src, minlength=frames), out=offsets[1:])
    symmetry = np.zeros(frames)
    symmetry[rng.choice(frames, frames // 20, replace=False)] = 0.4
    symmetry[[0, -1]] = 1.0
    tex = texture_from_arrays(
        {"fps": fps, "alpha": 0.99, "sigma": 0.3, "mode": "random"},
        {"frames": np.zeros((frames, 2, 2, 3), np.uint8), "edge_offsets": offsets,
         "edge_target": tgt[order], "edge_cost": cost[order],
         "value": rng.uniform(0, 1, frames), "symmetry": symmetry})
    for mode in ("random", "symmetric", "hybrid"):
        TexturePlayer(tex, mode=mode).take(1000)  # compile
        player = TexturePlayer(tex, mode=mode, seed=1, chunk=65536)
        t0 = time.perf_counter()
        player.take(steps)
        rate = steps / (time.perf_counter() - t0)
        print(f"synthesis {mode:9s}: {rate / 1e6:7.2f} M frames/s = {rate / fps:12,.0f} x real "
              f"time at {fps:g} fps ({frames} frames, {tex.n_edges} edges)")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, nargs="*", default=[1000, 5000])
    parser.add_argument("--size", default="320x240", help="WxH of the analysed frames")
    parser.add_argument("--loop-lengths", type=int, nargs="*", default=[200, 500])
    parser.add_argument("--primitives", type=int, nargs="*", default=[200, 500])
    parser.add_argument("--steps", type=int, default=2_000_000,
                        help="frames synthesised per mode")
    args = parser.parse_args(argv)
    size = tuple(int(v) for v in args.size.lower().split("x"))
    print("(timings on a shared machine are noisy; compare the ratio)")
    for n in args.frames:
        bench_analysis(n, size)
    for length in args.loop_lengths:
        for count in args.primitives:
            bench_loops(length, count)
    if args.steps:
        bench_synthesis(args.steps)


if __name__ == "__main__":
    main()
