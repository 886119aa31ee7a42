"""Controllers steer creatures where they are asked to go, and walls keep them in."""

from __future__ import annotations

import numpy as np

from vsprite.sim import World

WIDE = ((-1e5, -1e5, -10.0), (1e5, 1e5, 10.0))


def _speeds(bundle):
    return np.linalg.norm(bundle.velocity, axis=1)


def test_holding_right_for_60_steps_moves_in_plus_x(bundle):
    # Every sprite of the footage as a start, so most start heading elsewhere.
    world = World(bundle, seed=1)
    world.add(bundle.n_sprites, position=(0, 0, 0), controller="keyboard",
              sprite=np.arange(bundle.n_sprites))
    world.set_keys({"right"})
    start = world.position.copy()
    world.step(60)
    move = world.position - start
    assert (move[:, 0] > 0.9 * np.linalg.norm(move[:, :2], axis=1)).all()
    assert move[:, 0].min() > 0.5 * 60 * _speeds(bundle).mean()
    assert (world.goal[:, 0] == 1).all()


def test_every_key_direction_is_followed(bundle):
    for keys, angle in (({"up"}, 90), ({"a", "s"}, 225), ({"s"}, 270)):
        world = World(bundle, bounds=WIDE, seed=2)
        world.add(50, position=(0, 0, 0), controller="keyboard")
        world.set_keys(keys)
        world.step(30)  # turn first
        start = world.position.copy()
        world.step(100)
        move = (world.position - start)[:, :2]
        heading = np.degrees(np.arctan2(move[:, 1], move[:, 0]))
        error = (heading - angle + 180) % 360 - 180
        assert np.abs(error).max() < 8, (keys, error)


def test_goals_between_compass_directions_do_not_snap(bundle):
    """A goal at 30 degrees is followed at 30 degrees, not at 0 or 45."""
    errors = {}
    for trim in (0.0, None):
        world = World(bundle, bounds=WIDE, seed=4)
        if trim is not None:
            world.heading_trim = trim
        goals = np.radians(np.arange(0, 360, 10.0))
        ids = world.add(len(goals) * 4, position=(0, 0, 0), controller="scripted")
        world.set_goal(ids, np.repeat(goals, 4))
        world.step(100)
        start = world.position.copy()
        world.step(300)
        move = (world.position - start)[:, :2]
        heading = np.arctan2(move[:, 1], move[:, 0])
        errors[trim] = np.degrees(np.abs((heading - np.repeat(goals, 4) + np.pi)
                                         % (2 * np.pi) - np.pi))
    assert errors[None].max() < 8, errors[None]
    # The plain interpolation alone is far off for some goals: the trim matters.
    assert errors[0.0].max() > 15
    thirty = errors[None].reshape(-1, 4)[3]
    assert thirty.max() < 8


def test_pointer_is_reached_in_time_and_the_creature_stays_near(bundle):
    world = World(bundle, seed=3)
    rng = np.random.default_rng(1)
    n = 100
    start = np.column_stack([rng.uniform(-190, 190, n), rng.uniform(-80, 80, n), np.zeros(n)])
    world.add(n, position=start, controller="mouse")
    target = np.array([150.0, 80.0, 0.0])
    world.set_pointer(target)
    distance = np.linalg.norm(start[:, :2] - target[:2], axis=1)
    speed = _speeds(bundle).mean()
    # Bound: the straight distance at 80% of the mean speed, plus time to turn
    # round (the blend-in frames and a half turn).
    allowed = distance / (0.8 * speed) + bundle.blend_frames + 40
    reached = np.full(n, -1)
    farthest_after = np.zeros(n)
    for t in range(1, int(allowed.max()) + 300):
        world.step()
        d = np.linalg.norm(world.position[:, :2] - target[:2], axis=1)
        reached[(reached < 0) & (d <= world.resume_radius)] = t
        farthest_after = np.where(reached > 0, np.maximum(farthest_after, d), 0)
    assert (reached > 0).all()
    assert (reached <= allowed).all(), (reached - allowed).max()
    # Idling near the pointer, it drifts out at most a few steps past the resume
    # radius before it turns back.
    assert farthest_after.max() < world.resume_radius + 10 * _speeds(bundle).max()
    # Near the pointer the creature idles on the free-play table some of the time.
    assert (world.sector < 0).any()


def test_walls_turn_creatures_back_without_clamping(bundle):
    world = World(bundle, seed=6)
    n = 60
    world.add(n, controller="free")
    ids_kb = world.add(20, controller="keyboard")
    world.set_keys({"right", "up"})  # pushes them into a corner
    lo, hi = world.bounds
    near_wall = 0
    for _ in range(1500):
        world.step()
        p = world.position[:, :2]
        near_wall += ((p - lo[:2] < 2.0) | (hi[:2] - p < 2.0)).any(axis=1).sum()
    steps = 1500 * (n + len(ids_kb))
    assert world.stats["clamps"] <= 1e-3 * steps
    assert near_wall <= 5e-3 * steps  # no sliding along the walls
    p = world.position
    assert ((p >= lo) & (p <= hi)).all()


def test_obstacles_are_swum_round(bundle):
    world = World(bundle, seed=8, bounds=((-600, -300, -1), (600, 300, 1)))
    center, radius = np.array([0.0, 0.0, 0.0]), 60.0
    world.set_obstacles([center], [radius])
    rng = np.random.default_rng(2)
    n = 40
    start = np.column_stack([np.full(n, -400.0), rng.uniform(-100, 100, n), np.zeros(n)])
    world.add(n, position=start, controller="keyboard")
    world.set_keys({"right"})
    inside = 0
    for _ in range(500):
        world.step()
        inside += (np.linalg.norm(world.position[:, :2] - center[:2], axis=1) < radius).sum()
    assert inside == 0
    assert (world.position[:, 0] > 100).mean() > 0.9  # they got past it
