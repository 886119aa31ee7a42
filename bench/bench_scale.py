"""Benchmark: `vsprite build` end to end at library scale: time and peak memory vs N.

For each N, in a fresh process: synthetic fish sprites (``--tile`` px RGBA,
``vsprite.precompute.graph.synthetic``), then ``build_bundle`` with the default options
(the fast candidate stage) and ``BuiltBundle.save``. Prints the build's time,
the process's peak resident memory (``VmHWM``, which includes the sprites
themselves) and the memory before the build, then fits ``peak = a + b N`` and
``time = c N + e N^2`` to the two largest sizes and projects them to
``--project`` sprites (default 1,000,000). Goal (issue 16): N = 200,000 within
8 GB on this machine.

    python bench/bench_scale.py --sizes 20000 50000 --tile 32
    python bench/bench_scale.py --sizes 50000 100000 200000 --tile 32   # long
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT.parent))

from bench_costs import _current_rss_mb, _rss_mb, _run  # noqa: E402


def worker_build(n, tile, out, queue):
    from vsprite.precompute.graph import BuildOptions, build_bundle
    from vsprite.precompute.graph.synthetic import swimming_sprites

    t = time.perf_counter()
    sprites = swimming_sprites(n, tile=tile, seed=1)
    made = time.perf_counter() - t
    before_peak, before = _rss_mb(), _current_rss_mb()
    t = time.perf_counter()
    built = build_bundle(sprites, BuildOptions(), progress=False)
    build = time.perf_counter() - t
    t = time.perf_counter()
    path = built.save(Path(out) / f"scale_{n}.vsb")
    save = time.perf_counter() - t
    size = path.stat().st_size
    path.unlink()
    queue.put({"made": made, "build": build, "save": save, "peak_mb": _rss_mb(),
               "before_mb": before, "before_peak_mb": before_peak, "file_mb": size / 2**20,
               "sprites_kept": int(built.meta["stats"]["sprites"]),
               "tiles_mb": sprites.tiles.nbytes / 2**20})


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[20000, 50000])
    p.add_argument("--tile", type=int, default=32)
    p.add_argument("--project", type=int, default=1_000_000)
    args = p.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            r = _run(worker_build, n, args.tile, tmp)
            rows.append((n, r))
            print(f"N = {n:7d} ({args.tile}px tiles, {r['tiles_mb']:.0f} MB): build "
                  f"{r['build']:8.1f} s + save {r['save']:.1f} s; peak RSS {r['peak_mb']:7.0f} MB "
                  f"({r['before_mb']:.0f} MB before the build: the sprites; their making "
                  f"peaked at {r['before_peak_mb']:.0f} MB); bundle {r['file_mb']:.0f} MB, "
                  f"{r['sprites_kept']} sprites kept", flush=True)
    if len(rows) >= 2:
        (n1, r1), (n2, r2) = rows[-2], rows[-1]
        slope = (r2["peak_mb"] - r1["peak_mb"]) / (n2 - n1)
        base = r2["peak_mb"] - slope * n2
        # time = c N + e N^2 through both points
        import numpy as np

        c, e = np.linalg.solve([[n1, n1 * n1], [n2, n2 * n2]], [r1["build"], r2["build"]])
        big = args.project
        print(f"fit on N = {n1}, {n2}: peak ~ {base:.0f} MB + {1024 * slope:.2f} KB per sprite; "
              f"build ~ {c * 1e3:.3f} ms N + {e * 1e9:.3f} ns N^2")
        print(f"projected at N = {big}: peak {base + slope * big:.0f} MB, build "
              f"{(c * big + e * big * big) / 3600:.1f} h on this machine")


if __name__ == "__main__":
    main()
