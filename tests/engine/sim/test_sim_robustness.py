"""A million steps with random controller switches, and reproducibility."""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.sim import Controller, World

KEY_SETS = [set(), {"right"}, {"left", "up"}, {"s"}, {"a", "w"}, {"left", "right"}]


def _shake(world, rng):
    """Random controller switches and inputs, as a restless player would."""
    n = len(world)
    ids = rng.choice(n, size=rng.integers(1, 15), replace=False)
    world.set_controller(ids, int(rng.integers(0, len(Controller))))
    if rng.random() < 0.05:
        world.set_role(rng.choice(n, 3, replace=False), rng.choice(["prey", "predator"]))
    world.set_keys(KEY_SETS[rng.integers(len(KEY_SETS))])
    lo, hi = world.bounds
    world.set_pointer(None if rng.random() < 0.1 else rng.uniform(lo, hi))
    angles = rng.uniform(0, 2 * np.pi, n)
    angles[rng.random(n) < 0.1] = np.nan
    world.set_goal(None, angles)
    if rng.random() < 0.02:
        world.temperature = float(rng.choice([0.0, 0.5, 2.0]))


def test_a_million_steps_stay_finite_in_range_and_moving(bundle):
    world = World(bundle, seed=7, temperature=0.5, bounds=((-600, -400, -50), (600, 400, 50)))
    world.set_obstacles([[0.0, 0.0, 0.0]], [30.0])
    n = 100
    world.add(n, controller="flock")
    world.set_role(np.arange(5), "predator")
    rng = np.random.default_rng(7)
    lo, hi = world.bounds
    n_tiles = bundle.n_sprites
    total, chunk, sample = 1_000_000, 500, 50
    seen_lo, seen_hi = world.position.copy(), world.position.copy()
    for _ in range(total // chunk):
        _shake(world, rng)
        start = world.position.copy()
        moved = np.zeros(n)
        animated = np.zeros(n, bool)
        for _ in range(chunk // sample):
            world.step(sample - 1)
            tile = world.sprite.copy()
            world.step(1)
            animated |= world.sprite != tile
            moved = np.maximum(moved, np.linalg.norm(world.position - start, axis=1))
            seen_lo = np.minimum(seen_lo, world.position)
            seen_hi = np.maximum(seen_hi, world.position)
        p = world.position
        assert np.isfinite(p).all() and np.isfinite(world.heading).all()
        assert np.isfinite(world.goal).all()
        assert ((p >= lo) & (p <= hi)).all()
        s = world.sprite
        assert s.min() >= 0 and s.max() < n_tiles
        assert world.blend.min() >= 0 and world.blend.max() <= bundle.blend_frames
        assert world.sector.min() >= -1 and world.sector.max() < len(world.table_directions)
        # Not stuck: every sprite moves (a creature held against a corner by
        # the keys hovers there, so only a little), and its animation does not
        # freeze on one tile.
        assert moved.min() > 1.0
        assert animated.all()
    assert world.steps == total
    # ... and no sprite is trapped in a part of the tank.
    extent = (hi - lo)[:2]
    assert ((seen_hi - seen_lo)[:, :2] > 0.6 * extent).all()
    # The safety net is a last resort: almost never needed.
    assert world.stats["clamps"] <= 1e-4 * total * n, world.stats


def _scenario(bundle, seed, parallel=None, n=300):
    world = World(bundle, seed=seed, temperature=1.0)
    world.parallel = parallel
    world.add(n // 2, controller="flock")
    world.add(n // 4, controller="mouse")
    world.add(n - len(world), controller="scripted")
    world.set_role(np.arange(5), "predator")
    rng = np.random.default_rng(seed)
    for _ in range(10):
        _shake(world, rng)
        world.step(30)
    return world


def _state(world):
    return [world.position, world.sprite, world.heading, world.goal, world.blend,
            world.rng_state, world.flock_goal]


def test_the_same_seed_gives_the_same_trajectories(bundle):
    a, b, c = _scenario(bundle, 5), _scenario(bundle, 5), _scenario(bundle, 6)
    for x, y in zip(_state(a), _state(b)):
        assert np.array_equal(x, y)
    assert not np.array_equal(a.position, c.position)


@pytest.mark.parametrize("n", [300, 1500])
def test_serial_and_parallel_kernels_agree_exactly(bundle, n):
    serial = _scenario(bundle, 3, parallel=False, n=n)
    parallel = _scenario(bundle, 3, parallel=True, n=n)
    for x, y in zip(_state(serial), _state(parallel)):
        assert np.array_equal(x, y)
