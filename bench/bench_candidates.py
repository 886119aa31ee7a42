"""Benchmark: candidates without the all-pairs product (issue 16), against the product.

On the same synthetic fish sprites (64 x 64 RGBA, ``vsprite.precompute.graph.synthetic``)
and in the same run, each in a fresh process (its own peak memory, ``VmHWM``):

- fast: ``vsprite.precompute.costs.fast_transition_topk`` (the default of ``vsprite
  build``): projection, lower-bound pass, exact re-ranking;
- product: a bare float32 ``(N x P) @ (P x N)`` (``bench_costs.worker_product``);
- exact: ``vsprite.precompute.costs.transition_topk`` (``vsprite build --exact``), for
  the recall (skip with ``--no-exact``).

Prints the ratio fast / product (goal <= 0.2x at N = 30,000), the recall of the
exact top-k (goal >= 0.99) and whether the original-successor candidates are
identical. With ``--quality`` it then builds both bundles at ``--quality-size``
sprites and compares ``vsprite.sim.measure_quality`` (heading error, exact-repetition
share) of the fast build against the exact one.

    python bench/bench_candidates.py --sizes 5000            # a few minutes
    python bench/bench_candidates.py --sizes 30000 --quality # the issue's benchmark
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT.parent))

from bench_costs import (_current_rss_mb, _load, _rss_mb, _run, make_sprites,  # noqa: E402
                         worker_product)


def _warm():
    from vsprite.precompute.costs import fast_transition_topk, sprite_features, transition_topk

    rng = np.random.default_rng(0)
    tiles = rng.integers(0, 255, size=(300, 8, 8, 4), dtype=np.uint8)
    nir = np.ones(300, dtype=bool)
    f = sprite_features(tiles, rng.normal(size=(300, 2)), np.ones(300))
    fast_transition_topk(f, nir, k=4, progress=False)
    transition_topk(f, nir, k=4, progress=False)


def worker_fast(folder, k, out, queue):
    from vsprite.precompute.costs import _candidates, candidate_chunk, prepare_candidates, sprite_features

    _warm()
    tiles, velocity, area, nir = _load(Path(folder))
    base = _current_rss_mb()
    t = time.perf_counter()
    feats = sprite_features(tiles, velocity, area)
    problem = prepare_candidates(feats, nir, k=k)
    t_prep = time.perf_counter() - t
    parts, evaluations = [], []
    for rows in problem.chunks():
        parts.append(candidate_chunk(problem, rows))
        evaluations.append(_candidates.exact_rerank.last_evaluations)
    elapsed = time.perf_counter() - t
    target = np.concatenate([p.target for p in parts])
    cost = np.concatenate([p.cost for p in parts])
    np.save(Path(out) / "fast_target.npy", target)
    np.save(Path(out) / "fast_cost.npy", cost)
    queue.put({"seconds": elapsed, "prepare_seconds": t_prep, "peak_mb": _rss_mb(),
               "base_mb": base, "exact_distances_per_sprite":
               float(np.concatenate(evaluations).mean())})


def worker_exact(folder, k, out, queue):
    from vsprite.precompute.costs import sprite_features, transition_topk

    _warm()
    tiles, velocity, area, nir = _load(Path(folder))
    t = time.perf_counter()
    cand = transition_topk(sprite_features(tiles, velocity, area), nir, k=k, progress=False)
    elapsed = time.perf_counter() - t
    np.save(Path(out) / "exact_target.npy", cand.target)
    np.save(Path(out) / "exact_cost.npy", cand.cost)
    queue.put({"seconds": elapsed, "peak_mb": _rss_mb()})


def recall(exact_target: np.ndarray, fast_target: np.ndarray) -> float:
    """Share of the exact top-k candidates that the fast path also keeps."""
    hits = total = 0
    for e, f in zip(exact_target, fast_target):
        e = e[e >= 0]
        hits += np.isin(e, f).sum()
        total += e.size
    return hits / max(total, 1)


def successor_edges(target: np.ndarray, nir: np.ndarray) -> np.ndarray:
    """Per sprite with an original successor: is ``i+1`` among its candidates?"""
    i = np.flatnonzero(nir[:-1])
    return (target[i] == (i + 1)[:, None]).any(axis=1)


def worker_quality(n, exact, out, queue):
    import vsprite
    from vsprite.sim import measure_quality
    from vsprite.precompute.graph import BuildOptions, build_bundle
    from vsprite.precompute.graph.synthetic import swimming_sprites

    sprites = swimming_sprites(n, tile=64, seed=1)
    t = time.perf_counter()
    built = build_bundle(sprites, BuildOptions(exact=exact), progress=False)
    seconds = time.perf_counter() - t
    path = Path(out) / f"q_{'exact' if exact else 'fast'}.vsb"
    built.save(path)
    report = measure_quality(vsprite.load_bundle(path), seed=0)
    queue.put({"build_seconds": seconds, "heading_deg": report.heading_error_compass_deg,
               "halfway_deg": report.heading_error_halfway_deg,
               "cycle_share": report.cycle_share, "jump_share": report.jump_share,
               "edges": int(built.meta["stats"]["edges"]),
               "sprites": int(built.meta["stats"]["sprites"])})


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[5000])
    p.add_argument("--top-k", type=int, default=20)
    p.add_argument("--no-exact", action="store_true", help="skip the exact path (no recall)")
    p.add_argument("--quality", action="store_true",
                   help="also compare the bundles' steering quality, fast vs exact")
    p.add_argument("--quality-size", type=int, default=None,
                   help="sprites of the quality builds (default: the last --sizes)")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            folder = make_sprites(n, 64, Path(tmp))
            print(f"N = {n}: {n} tiles of 64x64 RGBA, k = {args.top_k}", flush=True)
            fast = _run(worker_fast, str(folder), args.top_k, tmp)
            prod = _run(worker_product, str(folder), 512 << 20, 1)
            ratio = fast["seconds"] / prod["seconds"]
            print(f"  fast cost + top-k  : {fast['seconds']:8.2f} s   (of which "
                  f"{fast['prepare_seconds']:.1f} s projection; "
                  f"{fast['exact_distances_per_sprite']:.1f} exact distances per sprite; peak RSS "
                  f"{fast['peak_mb']:.0f} MB, {fast['base_mb']:.0f} MB before)", flush=True)
            print(f"  bare float32 matmul: {prod['seconds']:8.2f} s   ({prod['how']})")
            print(f"  ratio fast/matmul  : {ratio:8.3f}x  (goal <= 0.2x)", flush=True)
            if not args.no_exact:
                ex = _run(worker_exact, str(folder), args.top_k, tmp)
                nir = np.load(folder / "next_in_run.npy")
                et, ft = (np.load(Path(tmp) / f"{w}_target.npy") for w in ("exact", "fast"))
                r = recall(et, ft)
                same_succ = np.array_equal(successor_edges(et, nir), successor_edges(ft, nir))
                print(f"  exact (--exact)    : {ex['seconds']:8.2f} s   "
                      f"({ex['seconds'] / prod['seconds']:.2f}x the matmul; fast is "
                      f"{ex['seconds'] / fast['seconds']:.1f}x faster)")
                print(f"  recall of exact    : {r:8.5f}   (goal >= 0.99)")
                print(f"  original successors: {'identical' if same_succ else 'DIFFER'}",
                      flush=True)
            import shutil

            shutil.rmtree(folder, ignore_errors=True)
        if args.quality:
            n = args.quality_size or args.sizes[-1]
            qf = _run(worker_quality, n, False, tmp)
            qe = _run(worker_quality, n, True, tmp)
            print(f"quality at N = {n} (vsprite.sim.measure_quality, seed 0):")
            for name, q in (("exact", qe), ("fast", qf)):
                print(f"  {name:5s}: build {q['build_seconds']:7.1f} s, heading error "
                      f"{q['heading_deg']:.1f} deg (half-way goals {q['halfway_deg']:.1f}), "
                      f"exact repetition {100 * q['cycle_share']:.1f} %, jumps "
                      f"{100 * q['jump_share']:.1f} %, {q['sprites']} sprites, "
                      f"{q['edges']} edges")


if __name__ == "__main__":
    main()
