"""Benchmark: scripted animation — beam search and hill climbing, 1 and 4 sprites.

For each sprite count the scene is a star of crossing paths: sprite ``k`` swims an
even-pace straight path through the centre of the tank (the paths of several
sprites cross there), with anti-collision between all of them. Timed separately:
the path tables (N cheapest paths forward and backward of every node), beam
search (all sprites, one after another), and hill climbing with exactly
``--iterations`` replacement attempts per sprite (patience off).

    python bench/bench_animate.py                         # 10,000 sprites, 300 frames
    python bench/bench_animate.py --sprites 2000 --steps 150 --iterations 200
    python bench/bench_animate.py --bundle assets/fish.vsb

Without ``--bundle`` the bundle is built by ``vsprite build`` from a synthetic
sprite set (``vsprite.precompute.graph.synthetic.swimming_sprites``: a fish seen from
above swimming in every direction, 32 px tiles) of ``--sprites`` sprites, and
cached in ``--cache`` (default: the system's temporary folder).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def synthetic_bundle(n_sprites: int, cache: Path, seed: int = 0):
    from vsprite.bundle import load_bundle

    path = cache / f"bench_animate_swim{n_sprites}_s{seed}.vsb"
    if not path.exists():
        from vsprite.precompute.graph import BuildOptions, build_bundle
        from vsprite.precompute.graph.synthetic import swimming_sprites

        t0 = time.perf_counter()
        sprites = swimming_sprites(n_sprites, tile=32, seed=seed)
        build_bundle(sprites, BuildOptions(), source="synthetic", progress=False).save(path)
        print(f"built {path} in {time.perf_counter() - t0:.1f} s")
    return load_bundle(path)


def star_scene(bundle, sprites: int, steps: int, beam: int, iterations: int, seed: int):
    """Scene text: ``sprites`` even-pace straight paths through the centre."""
    from vsprite.precompute.animate import body_length

    body = body_length(bundle)
    speed = float(np.median(np.hypot(*bundle.velocity.T)))
    length = 0.8 * speed * steps / body           # body lengths, at 80 % of median speed
    duration = steps / bundle.fps
    lines = [
        'units = "body"',
        "[output]", f"duration = {duration!r}",
        "[search]", f"beam_width = {beam}", f"iterations = {iterations}",
        f"patience = {max(iterations, 1)}", "time_budget = 1e9", f"seed = {seed}",
    ]
    for k in range(sprites):
        angle = np.pi * k / max(sprites, 1) + 0.3
        a = -0.5 * length * np.array([np.cos(angle), np.sin(angle)])
        b = -a
        if k % 2:
            a, b = b, a
        lines += ["[[sprites]]", f'id = "s{k}"', f"start = [{a[0]:.4f}, {a[1]:.4f}]"]
        lines += ["[[constraints]]", 'type = "path"', f'sprite = "s{k}"',
                  f"points = [[{a[0]:.4f}, {a[1]:.4f}], [{b[0]:.4f}, {b[1]:.4f}]]",
                  'timing = "even"']
    if sprites > 1:
        lines += ["[[constraints]]", 'type = "anti-collision"', "min_distance = 1.0"]
    return "\n".join(lines) + "\n"


def bench(bundle, sprites, steps, beam, iterations, table_size, seed):
    from vsprite.precompute.animate import (Evaluator, HillClimber, build_problem, continuation,
                                    parse_scene, path_tables)
    from vsprite.precompute.animate._beam import beam_search
    from vsprite.precompute.animate._plan import TABLE_HOP_COST, Plan
    from vsprite.precompute.animate._terms import CollisionTerm

    scene = parse_scene(star_scene(bundle, sprites, steps, beam, iterations, seed), "bench")
    p = build_problem(scene, bundle)
    ev = Evaluator(p)
    nodes = np.zeros((sprites, p.n), np.int64)
    pos = np.zeros((sprites, p.n, 2))
    planned = np.zeros(sprites, bool)

    t0 = time.perf_counter()
    for i in p.order:
        nodes[i] = beam_search(p, i, pos, planned, beam)
        pos[i] = ev.positions(i, nodes[i])[0]
        planned[i] = True
    t_beam = time.perf_counter() - t0
    cost_beam = Plan(p, nodes.copy(), pos.copy()).total_cost()
    collide = [t for t in p.terms if isinstance(t, CollisionTerm)]
    collisions_beam = collide[0].collisions(pos) if collide else None

    t0 = time.perf_counter()
    tables = path_tables(p.graph, table_size, TABLE_HOP_COST * p.unit)
    t_tables = time.perf_counter() - t0

    climber = HillClimber(p, ev, tables, continuation(p), np.random.default_rng(seed))
    t0 = time.perf_counter()
    stats = climber.run(nodes, iterations, turn=100, patience=max(iterations, 1))
    t_hill = time.perf_counter() - t0
    for i in range(sprites):
        pos[i] = ev.positions(i, nodes[i])[0]
    cost_hill = Plan(p, nodes, pos).total_cost()
    return {
        "sprites": sprites, "steps": p.n, "beam_s": t_beam, "tables_s": t_tables,
        "hill_s": t_hill, "attempts": stats.attempts, "accepted": stats.accepted,
        "ms_per_attempt": 1e3 * t_hill / max(stats.attempts, 1),
        "cost_beam": cost_beam, "cost_hill": cost_hill,
        "collisions_beam": collisions_beam,
        "collisions": collide[0].collisions(pos) if collide else None,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sprites", type=int, default=10_000,
                        help="sprites in the synthetic bundle (default 10,000)")
    parser.add_argument("--steps", type=int, default=300, help="frames of animation")
    parser.add_argument("--beam", type=int, default=100, help="beam width")
    parser.add_argument("--iterations", type=int, default=1000,
                        help="hill-climbing replacements per sprite")
    parser.add_argument("--fish", type=int, nargs="+", default=[1, 4],
                        help="animated sprite counts")
    parser.add_argument("--table-size", type=int, default=64, help="N of the path tables")
    parser.add_argument("--bundle", default=None, help="use this bundle instead")
    parser.add_argument("--cache", default=tempfile.gettempdir(),
                        help="folder for the synthetic bundle")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    from vsprite.bundle import load_bundle

    bundle = load_bundle(args.bundle) if args.bundle else synthetic_bundle(
        args.sprites, Path(args.cache), args.seed)
    print(f"bundle: {bundle!r}")
    bench(bundle, 1, min(args.steps, 20), min(args.beam, 10), 10, 8, args.seed)  # compile
    print(f"{'sprites':>7} {'frames':>6} {'beam s':>7} {'tables s':>8} {'hill s':>7} "
          f"{'tries':>6} {'kept':>5} {'ms/try':>7} {'cost beam':>10} {'cost hill':>10} "
          f"{'hill/beam':>9} {'collisions beam->hill':>21}")
    for k in args.fish:
        r = bench(bundle, k, args.steps, args.beam, args.iterations, args.table_size,
                  args.seed)
        ratio = r["cost_hill"] / r["cost_beam"] if r["cost_beam"] else float("nan")
        collisions = "-" if r["collisions"] is None else \
            f"{r['collisions_beam']} -> {r['collisions']}"
        print(f"{r['sprites']:>7} {r['steps']:>6} {r['beam_s']:>7.2f} {r['tables_s']:>8.2f} "
              f"{r['hill_s']:>7.2f} {r['attempts']:>6} {r['accepted']:>5} "
              f"{r['ms_per_attempt']:>7.2f} {r['cost_beam']:>10.4g} {r['cost_hill']:>10.4g} "
              f"{ratio:>9.3f} {collisions:>21}")


if __name__ == "__main__":
    main()
