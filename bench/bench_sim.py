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
proper. ``--baseline REV`` times the engine as committed at git revision ``REV``
(e.g. ``HEAD``), or as it is in another checkout (a folder, e.g. from ``git
worktree add /tmp/old HEAD``), in the same run, and prints the ratios: each side
runs in a subprocess of its own (importing one engine; two copies of the
simulation in one process measured a copy of the very same code 5x slower
than the original), the two taking turns for ``--rounds`` rounds per size, and
each number is the median over the rounds.

    python bench/bench_sim.py                      # 1,000 / 10,000 / 100,000 sprites
    python bench/bench_sim.py --sizes 1000 --steps 50
    python bench/bench_sim.py --sizes 100000 --baseline HEAD --phases
    python bench/bench_sim.py --sizes 100000 --controller scripted --baseline /tmp/old
    python bench/bench_sim.py --bundle assets/fish.vsb

Without ``--bundle`` it uses the default bundle when one is installed, and
otherwise a synthetic bundle from the simulation tests' helper.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _checkout import runtime_path  # noqa: E402
#: On one side of a --baseline run: the import name of the runtime being timed
#: (``engine`` in checkouts from before the one import name, ``vsprite`` after).
_PACKAGE_ENV = "VSPRITE_BENCH_PACKAGE"


def _runtime(sub: str):
    """The runtime's module ``sub`` (``bundle``, ``sim``) of the side being timed."""
    import importlib

    return importlib.import_module(f"{os.environ.get(_PACKAGE_ENV, 'vsprite')}.{sub}")


def _bundle(path):
    default_bundle_path = _runtime("bundle").default_bundle_path
    load_bundle = _runtime("bundle").load_bundle

    if path:
        return load_bundle(path)
    if default_bundle_path().exists():
        return load_bundle()
    sys.path.insert(0, str(ROOT / "tests" / "engine" / "sim"))
    from sim_bundles import make_bundle

    return make_bundle(Path(tempfile.mkdtemp()) / "synthetic.vsb")


def _baseline_checkout(rev):
    """A folder holding the ``engine`` package of the baseline: ``rev`` itself if
    it is a checkout (a folder with ``engine/``), else the package as committed
    at git revision ``rev``, extracted into a folder named after the commit (so
    that numba's cache of its kernels survives from one run to the next)."""
    folder = Path(rev)
    if (folder / "engine" / "__init__.py").exists():
        return folder.resolve()
    try:
        commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", rev],
                                capture_output=True, text=True, check=True).stdout.strip()
    except subprocess.CalledProcessError:
        raise SystemExit(f"bench_sim: {rev!r} is neither a checkout folder nor a git "
                         "revision") from None
    folder = Path(tempfile.gettempdir()) / f"vsprite-bench-baseline-{commit[:12]}"
    if not (folder / "engine" / "__init__.py").exists():
        folder.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "engine"],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder


def _run_in(checkout, args, n):
    """``bench`` of ``n`` sprites in a subprocess that imports the runtime of
    ``checkout`` (``_checkout.runtime_path``); returns its result."""
    if Path(checkout).resolve() == ROOT:  # this checkout: the installed package
        env = dict(os.environ, **{_PACKAGE_ENV: "vsprite"})
    else:
        folder, name = runtime_path(checkout)
        env = dict(os.environ, PYTHONPATH=str(folder), **{_PACKAGE_ENV: name})
    cmd = [sys.executable, str(Path(__file__).resolve()), "--json", "--sizes", str(n),
           "--steps", str(args.steps), "--neighbours", str(args.neighbours),
           "--controller", args.controller, "--warmup", str(args.warmup),
           "--bundle", str(args.bundle_path)]
    if args.every is not None:
        cmd += ["--every", str(args.every)]
    if args.own_tables:
        cmd += ["--own-tables"]
    proc = subprocess.run(cmd, cwd=str(checkout), env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"bench_sim: the run in {checkout} failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _world(sim, bundle, n, neighbours, controller, every, seed, own_tables=False):
    body = bundle.tile_size / bundle.tile_scale
    radius = sim.FlockSettings.for_size(body).neighbour_radius
    half = math.sqrt(n * math.pi * radius ** 2 / neighbours) / 2
    extra = {"max_direction_gap": None} if own_tables else {}
    world = sim.World(bundle, bounds=((-half, -half, -half), (half, half, half)), seed=seed,
                      **extra)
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
    from vsprite.sim import _drivers, _flocking, _grid, _step
    from vsprite.sim import _contract as C

    world.step(1)  # grid sized for the present sprites
    n = len(world)
    p = world._params
    state, tables, grid, memory = world._state, world._tables, world._grid, world._memory
    counts = np.empty((1, int(p[C.P_GRID_GU]) * int(p[C.P_GRID_GV])), np.int32)
    scratch = np.empty(_drivers.scratch_size(tables.edge_offsets))
    use_grid = p[C.P_USE_GRID] > 0

    def build():
        if use_grid:
            _grid.build_grid_serial(n, p, state, grid, counts)

    def flock():
        if use_grid:
            _flocking.flock_range(0, n, world.steps, p, grid, state.flock_goal)

    def step():
        _step.step_range(0, n, world.steps, p, state, tables, world._obstacles, scratch, memory)

    out = {}
    for name, f in (("grid", build), ("flock", flock), ("step", step)):
        f()
        times = []
        for _ in range(reps):
            t0 = time.thread_time()
            f()
            times.append(time.thread_time() - t0)
        out[name] = float(np.median(times)) * 1e3
    return out


def bench(bundle, n, steps, neighbours, controller, warmup=100, every=None, seed=0,
          phases=False, own_tables=False):
    """Time ``steps`` single steps of ``n`` sprites; see the module docstring."""
    import numba
    from scipy.spatial import cKDTree

    current = _runtime("sim")

    sims = [current]
    worlds, firsts = [], []
    for sim in sims:
        world, radius = _world(sim, bundle, n, neighbours, controller, every, seed,
                               own_tables)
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
                        help="also time engine/sim as committed at git revision REV, or as "
                             "it is in the checkout folder REV")
    parser.add_argument("--phases", action="store_true",
                        help="split the one-thread time into grid, flocking and step")
    parser.add_argument("--own-tables", action="store_true",
                        help="steer on the bundle's own tables alone (no solved in-between "
                             "ones): the same walks on both sides of a --baseline whose "
                             "in-between tables differ")
    parser.add_argument("--rounds", type=int, default=3,
                        help="with --baseline: turns each side takes per size")
    parser.add_argument("--bundle", default=None)
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    bundle = _bundle(args.bundle)
    if args.json:  # one side of a --baseline comparison
        for n in args.sizes:
            r = bench(bundle, n, args.steps, args.neighbours, args.controller, args.warmup,
                      args.every, own_tables=args.own_tables)
            print(json.dumps(r))
        return
    baseline = _baseline_checkout(args.baseline) if args.baseline else None
    if baseline is not None:
        if bundle.path is None:
            raise SystemExit("bench_sim: --baseline needs a bundle file")
        args.bundle_path = Path(bundle.path).resolve()
        print(f"baseline: the engine in {baseline}")
    print(f"bundle: {bundle!r}; controller: {args.controller}")
    header = (f"{'sprites':>9} {'ms/step':>9} {'min ms':>8} {'1-thread CPU ms':>16} "
              f"{'speed-up':>9} {'threads':>8} {'flockmates':>11} {'first call s':>13}")
    if baseline is not None:
        header += f" {'base ms/step':>13} {'base CPU ms':>12} {'ratio wall':>11} {'ratio CPU':>10}"
    print(header)
    for n in args.sizes:
        if baseline is None:
            r = bench(bundle, n, args.steps, args.neighbours, args.controller, args.warmup,
                      args.every, phases=args.phases, own_tables=args.own_tables)
        else:
            now, base = [], []
            for _ in range(max(args.rounds, 1)):
                now.append(_run_in(ROOT, args, n))
                base.append(_run_in(baseline, args, n))
            r = {key: float(np.median([x[key] for x in now])) for key in
                 ("median_ms", "min_ms", "serial_ms", "first_s", "mates")}
            r.update(n=n, threads=now[0]["threads"], clamps=now[-1]["clamps"],
                     base_median_ms=float(np.median([x["median_ms"] for x in base])),
                     base_serial_ms=float(np.median([x["serial_ms"] for x in base])))
            if args.phases:
                import vsprite.sim as current

                world = _world(current, bundle, n, args.neighbours, args.controller,
                               args.every, 0, args.own_tables)[0]
                r["phases"] = _phases(world)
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
