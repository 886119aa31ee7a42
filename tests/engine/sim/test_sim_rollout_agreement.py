"""The build's greedy rollouts (precompute/graph/_rollout.py) and the runtime
kernel take the same decisions under FORMAT.md's rule: pinned here, so that the
two implementations cannot drift apart."""

from __future__ import annotations

import numpy as np

from vsprite.sim import World
from vsprite.precompute.graph._rollout import greedy_rollouts

WIDE = ((-1e6, -1e6, -10.0), (1e6, 1e6, 10.0))


def test_world_walks_the_rollouts_path_under_the_format_rule(bundle):
    steps = 40
    rng = np.random.default_rng(3)
    n = 200
    direction = rng.integers(0, len(bundle.directions), n)
    start = rng.integers(0, bundle.n_sprites, n)
    paths = greedy_rollouts(bundle.arrays(), bundle.alpha, bundle.blend_frames, direction,
                            start, steps)
    # FORMAT.md's rule alone: no novelty, no solved in-between tables, no trim.
    world = World(bundle, bounds=WIDE, wall_margin=0.0, novelty=0.0, max_direction_gap=None)
    world.heading_trim = 0.0
    ids = world.add(n, position=np.zeros((n, 3)), controller="scripted", sprite=start)
    world.set_goal(ids, bundle.directions[direction].astype(np.float64))
    walked = [world.sprite.copy()]
    for _ in range(steps):
        world.step(1)
        walked.append(world.sprite.copy())
    walked = np.array(walked).T
    # The kernel's fast atan2 may put a compass goal a hair off its table, which
    # can only flip exact ties: all but a few walks agree step for step.
    same = (walked == paths).all(axis=1)
    assert same.mean() >= 0.95, same.mean()
