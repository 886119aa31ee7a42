"""Benchmark: one simulation step (decide, flock and integrate), in ms per step.

By default every sprite flocks (the most expensive controller: the grid built by
counting sort, the neighbour queries, then the table lookup and the move), in a
tank sized so that each sprite starts with about ``--neighbours`` flockmates
within the neighbour radius; after ``--warmup`` steps the school has drawn
together to the density its separation radius allows. ``--controller`` times
another controller instead. The goal for 100,000 sprites on the reference 2-core
machine is at most 5 ms per step (wall clock, both cores).

Two numbers per size: the wall-clock time of a step on all threads, and the CPU
time of the same steps on one thread (the thread's own clock, which other
processes on the machine disturb far less). ``--phases`` splits the one-thread
time into the grid (counting sort and strips), the flocking goals and the step
proper. ``--baseline REV`` times the simulation as committed at git revision
``REV`` (e.g. ``HEAD``) in the same run, alternating step by step with the
working tree's, and prints the ratios.

    python bench/bench_sim.py                      # 1,000 / 10,000 / 100,000 sprites
    python bench/bench_sim.py --sizes 1000 --steps 50
    python bench/bench_sim.py --sizes 100000 --baseline HEAD --phases
    python bench/bench_sim.py --bundle assets/fish.vsb

Without ``--bundle`` it uses the default bundle when one is installed, and
otherwise a synthetic bundle from the simulation tests' helper.
"""

from __future__ import annotations

import argparse
import importlib
import math
import subprocess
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


def _baseline_module(rev):
    """``engine.sim`` as committed at git revision ``rev``, importable as
    ``sim_baseline`` (its relative imports of the rest of the engine point at
    the working tree's)."""
    folder = Path(tempfile.mkdtemp()) / "sim_baseline"
    folder.mkdir()
    listing = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "--name-only", rev,
                              "engine/sim/"], capture_output=True, text=True, check=True)
    for path in listing.stdout.split():
        if not path.endswith(".py"):
            continue
        text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{path}"],
                              capture_output=True, text=True, check=True).stdout
        text = text.replace("from ..", "from engine.")
        (folder / Path(path).name).write_text(text)
    sys.path.insert(0, str(folder.parent))
    return importlib.import_module("sim_baseline")


def _world(sim, bundle, n, neighbours, controller, every, seed):
    body = bundle.tile_size / bundle.tile_scale
    radius = sim.FlockSettings.for_size(body).neighbour_radius
    half = math.sqrt(n * math.pi * radius ** 2 / neighbours) / 2
    world = sim.World(bundle, bounds=((-half, -half, -half), (half, half, half)), seed=seed)
    if every is not None:
        world.set_flocking(every=every)
    world.add(n, controller=controller)
    rng = np.random.default_rng(seed)
    world.set_goal(None, rng.uniform(0, 2 * np.pi, n))  # for scripted sprites
    world.set_pointer((0.0, 0.0, 0.0))                   # for mouse sprites
    world.set_keys({"right", "up"})                      # for keyboard sprites
    return world, radius


def _timed(worlds, steps, clock):
    """Median ms per step of each world, the worlds taking turns step by step (so
    that a change in the machine's load hits all of them alike)."""
    out = [[] for _ in worlds]
    for _ in range(steps):
        for times, world in zip(out, worlds):
            t0 = clock()
            world.step(1)
            times.append(clock() - t0)
    return [float(np.median(t)) * 1e3 for t in out], [float(np.min(t)) * 1e3 for t in out]


def _phases(world, reps=20):
    """One-thread CPU ms of the grid, the flocking goals and the step proper
    (the kernels of the working tree, called one by one on the world's state)."""
    from engine.sim import _kernels as K

    world.step(1)  # grid sized for the present sprites
    n = len(world)
    p = world._params
    (pos, prev, sprite, goal, mode, role, blend, sector, rng, heading, scale,
     script_goal, clamps, trim, flock_goal, flock_phase) = world._state
    (cell_start, cell_of, items, grid_data, grid_flags, todo, strip_start, strip_data,
     sprite_flags) = world._grid
    counts = np.empty((1, int(p[K.P_GRID_GU]) * int(p[K.P_GRID_GV])), np.int32)
    scratch = np.empty(K._scratch_size(world._tables[1]))
    use_grid = p[K.P_USE_GRID] > 0

    def grid():
        if not use_grid:
            return
        K.grid_count(0, n, pos, role, mode, flock_phase, p, cell_of, sprite_flags, counts[0])
        K.grid_offsets(counts, cell_start)
        K.grid_scatter(0, n, cell_of, counts[0], items)
        K.grid_gather(0, n, pos, heading, sprite_flags, p, items, grid_data, grid_flags)
        if p[K.P_HAS_PRED] == 0:
            K.strip_bases(cell_start, p, strip_start)
            K.strip_build(0, strip_start.shape[0], cell_start, grid_data, p, strip_start,
                          strip_data)

    def flock():
        if use_grid:
            K.flock_range(0, n, world.steps, p, cell_start, items, grid_data, grid_flags,
                          todo, strip_start, strip_data, flock_goal)

    def step():
        K.step_range(0, n, p, pos, prev, sprite, goal, mode, blend, sector, rng, heading,
                     scale, script_goal, clamps, trim, *world._tables, world._obstacles,
                     flock_goal, scratch)

    out = {}
    for name, f in (("grid", grid), ("flock", flock), ("step", step)):
        f()
        times = []
        for _ in range(reps):
            t0 = time.thread_time()
            f()
            times.append(time.thread_time() - t0)
        out[name] = float(np.median(times)) * 1e3
    return out


def bench(bundle, n, steps, neighbours, controller, warmup=100, every=None, seed=0,
          baseline=None, phases=False):
    """Time ``steps`` single steps of ``n`` sprites; see the module docstring."""
    import numba
    from scipy.spatial import cKDTree

    import engine.sim as current

    sims = [current] + ([baseline] if baseline is not None else [])
    worlds, firsts = [], []
    for sim in sims:
        world, radius = _world(sim, bundle, n, neighbours, controller, every, seed)
        t0 = time.perf_counter()
        world.step(1)  # compiles (or loads the cache) and warms up
        firsts.append(time.perf_counter() - t0)
        world.step(warmup)  # past the first disorder, towards a steady school
        worlds.append(world)
    wall, wall_min = _timed(worlds, steps, time.perf_counter)
    # The same work on one thread, by the thread's CPU clock.
    for world in worlds:
        world.parallel = False
        world.step(1)
    serial, _ = _timed(worlds, steps, time.thread_time)
    for world in worlds:
        world.parallel = None
    world = worlds[0]
    plane = world.to_plane(world.position)
    rng = np.random.default_rng(seed)
    sample = plane[rng.choice(n, min(n, 2000), replace=False)]
    mates = cKDTree(plane).query_ball_point(sample, radius, return_length=True) - 1
    result = {"n": n, "median_ms": wall[0], "min_ms": wall_min[0], "serial_ms": serial[0],
              "first_s": firsts[0], "threads": numba.get_num_threads(),
              "mates": float(np.mean(mates)), "clamps": world.stats["clamps"]}
    if baseline is not None:
        result.update(base_median_ms=wall[1], base_serial_ms=serial[1])
    if phases:
        result["phases"] = _phases(world)
    return result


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
    parser.add_argument("--baseline", default=None, metavar="REV",
                        help="also time engine/sim as committed at git revision REV")
    parser.add_argument("--phases", action="store_true",
                        help="split the one-thread time into grid, flocking and step")
    parser.add_argument("--bundle", default=None)
    args = parser.parse_args(argv)
    bundle = _bundle(args.bundle)
    baseline = _baseline_module(args.baseline) if args.baseline else None
    print(f"bundle: {bundle!r}; controller: {args.controller}")
    header = (f"{'sprites':>9} {'ms/step':>9} {'min ms':>8} {'1-thread CPU ms':>16} "
              f"{'speed-up':>9} {'threads':>8} {'flockmates':>11} {'first call s':>13}")
    if baseline is not None:
        header += f" {'base ms/step':>13} {'base CPU ms':>12} {'ratio wall':>11} {'ratio CPU':>10}"
    print(header)
    for n in args.sizes:
        r = bench(bundle, n, args.steps, args.neighbours, args.controller, args.warmup,
                  args.every, baseline=baseline, phases=args.phases)
        line = (f"{r['n']:>9,} {r['median_ms']:>9.3f} {r['min_ms']:>8.3f} "
                f"{r['serial_ms']:>16.3f} {r['serial_ms'] / r['median_ms']:>9.2f} "
                f"{r['threads']:>8} {r['mates']:>11.1f} {r['first_s']:>13.2f}")
        if baseline is not None:
            line += (f" {r['base_median_ms']:>13.3f} {r['base_serial_ms']:>12.3f} "
                     f"{r['base_median_ms'] / r['median_ms']:>11.2f} "
                     f"{r['base_serial_ms'] / r['serial_ms']:>10.2f}")
        print(line)
        if "phases" in r:
            ph = r["phases"]
            print(f"          one thread: grid {ph['grid']:.3f} ms, flocking {ph['flock']:.3f} ms, "
                  f"step {ph['step']:.3f} ms")
        if n == 100_000:
            verdict = "meets" if r["median_ms"] <= 5.0 else "misses"
            print(f"          goal <= 5 ms per step for 100,000 sprites: {verdict}")
    print("ms/step: wall clock, median, all threads; 1-thread CPU ms: the same steps on "
          "one thread, by its CPU clock" + ("; ratio: baseline / now." if baseline else "."))


if __name__ == "__main__":
    main()
