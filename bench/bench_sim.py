"""Benchmark: one simulation step (decide, flock and integrate), in ms per step.

By default every sprite flocks (the most expensive controller: the grid built by
counting sort, the neighbour queries, then the table lookup and the move), in a
tank sized so that each sprite starts with about ``--neighbours`` flockmates
within the neighbour radius; after ``--warmup`` steps the school has drawn
together to the density its separation radius allows. ``--controller`` times
another controller instead. The goal for 100,000 sprites on the reference 2-core
machine is at most 5 ms per step.

    python bench/bench_sim.py                      # 1,000 / 10,000 / 100,000 sprites
    python bench/bench_sim.py --sizes 1000 --steps 50
    python bench/bench_sim.py --bundle assets/fish.vsb

Without ``--bundle`` it uses the default bundle when one is installed, and
otherwise a synthetic bundle from the simulation tests' helper.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _bundle(path):
    from engine.bundle import default_bundle_path, load_bundle

    if path:
        return load_bundle(path)
    if default_bundle_path().exists():
        return load_bundle()
    sys.path.insert(0, str(ROOT / "tests" / "engine" / "sim"))
    from sim_bundles import make_bundle

    return make_bundle(Path(tempfile.mkdtemp()) / "synthetic.vsb")


def bench(bundle, n, steps, neighbours, controller, warmup=100, every=None, seed=0):
    """Time ``steps`` single steps of ``n`` sprites; see the module docstring."""
    import numba
    from scipy.spatial import cKDTree

    from engine.sim import FlockSettings, World

    body = bundle.tile_size / bundle.tile_scale
    radius = FlockSettings.for_size(body).neighbour_radius
    half = math.sqrt(n * math.pi * radius ** 2 / neighbours) / 2
    world = World(bundle, bounds=((-half, -half, -half), (half, half, half)), seed=seed)
    if every is not None:
        world.set_flocking(every=every)
    world.add(n, controller=controller)
    rng = np.random.default_rng(seed)
    world.set_goal(None, rng.uniform(0, 2 * np.pi, n))  # for scripted sprites
    world.set_pointer((0.0, 0.0, 0.0))                   # for mouse sprites
    world.set_keys({"right", "up"})                      # for keyboard sprites
    t0 = time.perf_counter()
    world.step(1)  # compiles (or loads the cache) and warms up
    first = time.perf_counter() - t0
    world.step(warmup)  # past the first disorder, towards a steady school

    def timed(clock):
        out = []
        for _ in range(steps):
            t0 = clock()
            world.step(1)
            out.append(clock() - t0)
        return np.array(out) * 1e3

    wall = timed(time.perf_counter)
    # The same work on one thread, by the thread's CPU clock: a number that other
    # processes on the machine disturb far less than the wall-clock one.
    world.parallel = False
    world.step(1)
    serial = timed(time.thread_time)
    world.parallel = None
    plane = world.to_plane(world.position)
    sample = plane[rng.choice(n, min(n, 2000), replace=False)]
    mates = cKDTree(plane).query_ball_point(sample, radius, return_length=True) - 1
    return {"n": n, "median_ms": float(np.median(wall)), "min_ms": float(wall.min()),
            "serial_ms": float(np.median(serial)), "first_s": first,
            "threads": numba.get_num_threads(), "mates": float(np.mean(mates)),
            "clamps": world.stats["clamps"]}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1_000, 10_000, 100_000])
    parser.add_argument("--steps", type=int, default=200, help="timed steps per size")
    parser.add_argument("--neighbours", type=float, default=8.0,
                        help="mean flockmates within the neighbour radius at the start")
    parser.add_argument("--controller", default="flock",
                        help="flock (default), scripted, mouse, keyboard or free")
    parser.add_argument("--warmup", type=int, default=100, help="untimed steps first")
    parser.add_argument("--every", type=int, default=None,
                        help="flocking goal period in steps (default: FlockSettings.every)")
    parser.add_argument("--bundle", default=None)
    args = parser.parse_args(argv)
    bundle = _bundle(args.bundle)
    print(f"bundle: {bundle!r}; controller: {args.controller}")
    print(f"{'sprites':>9} {'ms/step':>9} {'min ms':>8} {'1-thread CPU ms':>16} "
          f"{'speed-up':>9} {'threads':>8} {'flockmates':>11} {'first call s':>13}")
    for n in args.sizes:
        r = bench(bundle, n, args.steps, args.neighbours, args.controller, args.warmup,
                  args.every)
        print(f"{r['n']:>9,} {r['median_ms']:>9.3f} {r['min_ms']:>8.3f} {r['serial_ms']:>16.3f} "
              f"{r['serial_ms'] / r['median_ms']:>9.2f} {r['threads']:>8} {r['mates']:>11.1f} "
              f"{r['first_s']:>13.2f}")
        if n == 100_000:
            verdict = "meets" if r["median_ms"] <= 5.0 else "misses"
            print(f"          goal <= 5 ms per step for 100,000 sprites: {verdict}")
    print("ms/step: wall clock, median, all threads; 1-thread CPU ms: the same steps on "
          "one thread, by its CPU clock.")


if __name__ == "__main__":
    main()
