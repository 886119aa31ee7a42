"""Benchmark: the transition-cost and top-k stage of `vsprite build`.

For each N it times, in the same run and on the same sprites (synthetic fish,
64 x 64 RGBA, from ``vsprite.precompute.graph.synthetic``):

- the cost stage: ``vsprite.precompute.costs.transition_topk`` (features converted block
  by block, blocked SGEMM, windowed costs, local minima, streaming top-k);
- a bare float32 matrix product of the same shape, ``(N x P) @ (P x N)`` with
  ``P = 64*64*4`` (one call when it fits in memory, else the same blocks), not
  counting the uint8 -> float32 conversion;
- at the naive size (default 2,000): a plain NumPy implementation with per-row
  broadcasting (``((X - X[i])**2).sum(1)`` per row, then the same window and
  top-k), timed on ``--naive-rows`` rows and extrapolated to N.

Each measurement runs in a fresh process so that its peak resident memory
(``VmHWM``, including the uint8 tiles themselves) is its own; times are the best
of ``--repeat`` runs (the machine may be shared).

Goals: cost stage <= 1.5x the bare product; peak <= 2 GB at N = 30,000; >= 50x
faster than the naive implementation at N = 2,000.

    python bench/bench_costs.py                    # N = 2000 (about a minute)
    python bench/bench_costs.py --sizes 2000 10000 30000   # the full benchmark
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _rss_mb() -> float:
    """Peak resident memory of this process (VmHWM: unlike ru_maxrss, it does not
    inherit the parent's peak across fork + exec)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _current_rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def make_sprites(n: int, tile: int, folder: Path) -> Path:
    """Synthetic fish sprites, saved as plain .npy arrays for the workers."""
    from vsprite.precompute.graph.synthetic import swimming_sprites

    s = swimming_sprites(n, tile=tile, seed=1)
    out = folder / f"sprites_{n}_{tile}"
    out.mkdir(exist_ok=True)
    for name in ("tiles", "velocity", "area"):
        np.save(out / f"{name}.npy", getattr(s, name))
    np.save(out / "next_in_run.npy", s.next_in_run())
    return out


def _load(folder: Path):
    return (np.load(folder / "tiles.npy"), np.load(folder / "velocity.npy"),
            np.load(folder / "area.npy"), np.load(folder / "next_in_run.npy"))


def _warm_numba():
    from vsprite.precompute.costs import sprite_features, transition_topk

    rng = np.random.default_rng(0)
    tiles = rng.integers(0, 255, size=(64, 4, 4, 4), dtype=np.uint8)
    nir = np.ones(64, dtype=bool)
    transition_topk(sprite_features(tiles, rng.normal(size=(64, 2)), np.ones(64)), nir,
                    k=4, progress=False)


def worker_costs(folder, k, budget, repeat, queue):
    from vsprite.precompute.costs import sprite_features, transition_topk

    _warm_numba()
    tiles, velocity, area, nir = _load(Path(folder))
    base = _current_rss_mb()
    elapsed = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        feats = sprite_features(tiles, velocity, area)
        cand = transition_topk(feats, nir, k=k, budget=budget, progress=None)
        elapsed = min(elapsed, time.perf_counter() - t)
        del feats
    queue.put({"seconds": elapsed, "peak_mb": _rss_mb(), "base_mb": base,
               "mean_candidates": float((cand.target >= 0).sum(axis=1).mean())})


def worker_product(folder, budget, repeat, queue):
    """The bare product (N x P) @ (P x N), each pair once, as fast as BLAS does it."""
    from vsprite.precompute.costs import block_rows_for, sprite_features

    tiles, velocity, area, nir = _load(Path(folder))
    feats = sprite_features(tiles, velocity, area)
    n, dim = feats.n, feats.dim
    if n * dim * 4 <= 1.5e9 and n * n * 4 <= 1.5e9:
        x, _ = feats.block(0, n)
        np.matmul(x[:64], x[:64].T)  # BLAS warm-up
        elapsed = np.inf
        for _ in range(repeat):
            t = time.perf_counter()
            np.matmul(x, x.T)  # NumPy sees x and x.T share memory: one SYRK call
            elapsed = min(elapsed, time.perf_counter() - t)
        how = "x @ x.T in one call (NumPy uses SYRK: one triangle)"
    else:
        # Too big for one call: the upper triangle of blocks, one SGEMM each, with
        # the cost stage's block size; inputs converted beforehand (not timed).
        rows = block_rows_for(dim, budget)
        xa, _ = feats.block(0, rows)
        xb, _ = feats.block(rows, 2 * rows)
        np.matmul(xa[:64], xb[:64].T)
        sizes = [min(rows, n - a) for a in range(0, n, rows)]
        elapsed = np.inf
        for _ in range(repeat):
            t = time.perf_counter()
            for bi, si in enumerate(sizes):
                for sj in sizes[bi:]:
                    np.matmul(xa[:si], xb[:sj].T)
            elapsed = min(elapsed, time.perf_counter() - t)
        how = f"upper triangle of {len(sizes)}x{len(sizes)} blocks of {rows} rows, one SGEMM each"
    queue.put({"seconds": elapsed, "how": how, "gflops": 1.0 * n * n * dim / elapsed / 1e9})


def worker_naive(folder, k, rows, queue):
    """Per-row broadcasting: D row by row, then the same window and top-k in NumPy."""
    from vsprite.precompute.costs import binomial_weights, run_bounds, sprite_features

    tiles, velocity, area, nir = _load(Path(folder))
    feats = sprite_features(tiles, velocity, area)
    n = feats.n
    x, _ = feats.block(0, n)
    rows = n if rows <= 0 else min(rows, n)
    d = np.empty((n, n), dtype=np.float32)
    t = time.perf_counter()
    for i in range(rows):
        d[i] = np.sqrt(((x - x[i]) ** 2).sum(axis=1))
    t_rows = time.perf_counter() - t
    if rows < n:  # fill the rest exactly (not timed) so the window/top-k part is real
        g = x @ x.T
        nn = (x * x).sum(axis=1)
        d[rows:] = np.sqrt(np.maximum(nn[rows:, None] + nn[None, :] - 2 * g[rows:], 0))
    t = time.perf_counter()
    start, end = run_bounds(nir)
    w = binomial_weights(1)
    idx = np.arange(n)
    for i in range(n):
        num = np.zeros(n)
        den = np.zeros(n)
        for t_, kk in enumerate((-1, 0)):
            s, q = i + 1 + kk, idx + kk
            ok = (start[i] <= s) & (s < end[i]) & (start <= q) & (q < end)
            if ok.any():
                num[ok] += w[t_] * d[s, q[ok]]
                den[ok] += w[t_]
        row = np.where(den > 0, num / np.maximum(den, 1e-300), np.inf)
        row[i] = np.inf
        np.argsort(row, kind="stable")[:k]
    t_rest = time.perf_counter() - t
    queue.put({"seconds": t_rows * n / rows + t_rest, "rows_timed": rows})


def _run(target, *args):
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=target, args=(*args, queue))
    proc.start()
    result = queue.get()
    proc.join()
    return result


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[2000])
    p.add_argument("--tile", type=int, default=64)
    p.add_argument("--top-k", type=int, default=20)
    p.add_argument("--naive-size", type=int, default=2000,
                   help="N at which to run the naive baseline (0: skip)")
    p.add_argument("--naive-rows", type=int, default=200,
                   help="rows of the naive distance loop to time (0: all N)")
    p.add_argument("--budget-mb", type=int, default=512,
                   help="memory for converted feature blocks")
    p.add_argument("--repeat", type=int, default=None,
                   help="timed runs of the stage and of the product, best reported "
                        "(default 3 up to N = 10,000, else 1)")
    args = p.parse_args(argv)
    budget = args.budget_mb << 20
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            t = time.perf_counter()
            folder = make_sprites(n, args.tile, Path(tmp))
            print(f"N = {n}: {n} tiles of {args.tile}x{args.tile} RGBA "
                  f"(made in {time.perf_counter() - t:.1f} s)", flush=True)
            repeat = args.repeat or (3 if n <= 10000 else 1)
            cost = _run(worker_costs, str(folder), args.top_k, budget, repeat)
            prod = _run(worker_product, str(folder), budget, repeat)
            ratio = cost["seconds"] / prod["seconds"]
            print(f"  cost + top-k stage : {cost['seconds']:8.2f} s   peak RSS "
                  f"{cost['peak_mb']:7.0f} MB (of which {cost['base_mb']:.0f} MB before the "
                  f"stage: interpreter, numba, tiles)", flush=True)
            print(f"  bare float32 matmul: {prod['seconds']:8.2f} s   ({prod['how']}; "
                  f"{prod['gflops']:.0f} GFLOPS counting N^2 P multiply-adds)")
            print(f"  ratio cost/matmul  : {ratio:8.2f}x  (goal <= 1.5x)")
            if n >= 30000:
                print(f"  peak memory goal   : {'met' if cost['peak_mb'] <= 2048 else 'MISSED'} "
                      f"(<= 2048 MB)")
            if n == args.naive_size:
                naive = _run(worker_naive, str(folder), args.top_k, args.naive_rows)
                speedup = naive["seconds"] / cost["seconds"]
                print(f"  naive NumPy        : {naive['seconds']:8.2f} s   (per-row "
                      f"broadcasting, {naive['rows_timed']} rows timed, extrapolated)")
                print(f"  speed-up vs naive  : {speedup:8.1f}x  (goal >= 50x)", flush=True)
            shutil_rm(folder)


def shutil_rm(folder: Path):
    import shutil

    shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
