"""Goals between the bundle's compass directions steer as well as goals on them:
the world solves direction tables in the gaps (vsprite.sim._directions)."""

from __future__ import annotations

import numpy as np
import pytest
from sim_bundles import value_iteration

from vsprite.bundle import default_bundle_path, load_bundle
from vsprite.sim import World
from vsprite.sim._directions import DIRECTION_GAIN, refined_tables

WIDE = ((-1e6, -1e6, -10.0), (1e6, 1e6, 10.0))
HALFWAY = np.radians(22.5 + 45.0 * np.arange(8))


def test_refined_tables_solve_the_bellman_equation_of_the_new_directions(bundle):
    directions, dcost, values = refined_tables(bundle)
    assert len(directions) == 16
    assert np.allclose(directions[::2], bundle.directions)
    # Every table weighs heading DIRECTION_GAIN times the bundle's term.
    assert np.allclose(dcost[::2], DIRECTION_GAIN * bundle.direction_cost, rtol=1e-5)
    # Truth for the synthetic bundle (sim_bundles): delta = 2 per radian for the
    # moving sprites, delta * pi / 2 for the idle ones, at 22.5 degrees.
    theta = np.radians(22.5)
    heading = np.arctan2(bundle.velocity[:, 1], bundle.velocity[:, 0]).astype(np.float64)
    moving = np.linalg.norm(bundle.velocity, axis=1) > 0.9
    truth = DIRECTION_GAIN * np.where(
        moving, 2.0 * np.abs((heading - theta + np.pi) % (2 * np.pi) - np.pi), np.pi)
    assert np.allclose(dcost[1], truth, atol=1e-3)
    # A bundle direction's table: the Bellman equation of its (gained) term.
    own = value_iteration(bundle.edge_offsets, bundle.edge_target,
                          bundle.edge_cost.astype(np.float64),
                          DIRECTION_GAIN * bundle.direction_cost[0].astype(np.float64),
                          bundle.alpha)
    assert np.allclose(values[0, 0], own, rtol=1e-4, atol=1e-3)
    expected = value_iteration(bundle.edge_offsets, bundle.edge_target,
                               bundle.edge_cost.astype(np.float64), truth, bundle.alpha)
    assert np.allclose(values[1, 0], expected, rtol=1e-4, atol=1e-3)
    # Blend-in level 1: one backup without the direction term.
    e = bundle.edge_offsets
    level1 = np.minimum.reduceat(bundle.edge_cost + bundle.alpha * expected[bundle.edge_target],
                                 e[:-1])
    assert np.allclose(values[1, 1], level1, rtol=1e-4, atol=1e-3)


def _halfway_error_deg(bundle, **settings):
    world = World(bundle, bounds=WIDE, seed=2, wall_margin=0.0, **settings)
    goal = np.repeat(HALFWAY, 4)
    ids = world.add(len(goal), position=np.zeros((len(goal), 3)), controller="scripted")
    world.set_goal(ids, goal)
    world.step(200)
    errors = []
    for _ in range(200):
        world.step(1)
        move = (world.position - world.previous_position)[:, :2]
        angle = np.arctan2(move[:, 1], move[:, 0])
        errors.append(np.abs((angle - goal + np.pi) % (2 * np.pi) - np.pi))
    return float(np.degrees(np.median(errors)))


def test_halfway_goals_on_the_fish_head_where_asked():
    if not default_bundle_path().exists():
        pytest.skip("the default bundle is not installed")
    fish = load_bundle()
    blended = _halfway_error_deg(fish, max_direction_gap=None)
    solved = _halfway_error_deg(fish)
    # Measured: 15.5 deg blending the two compass tables, 7.5 with solved tables
    # (the footage holds 2-4x fewer sprites heading half-way than on compass).
    assert solved < 0.7 * blended
    assert solved < 10.0


def test_bundle_tables_alone_when_asked(bundle):
    world = World(bundle, max_direction_gap=None)
    assert np.allclose(world.table_directions, bundle.directions)
    assert len(World(bundle).table_directions) == 16
