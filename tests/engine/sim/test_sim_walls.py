"""Walls a player understands: steered into a wall, a creature slides along it at
the edge of the view instead of turning back; the pointer is reached anywhere."""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.bundle import default_bundle_path, load_bundle
from vsprite.sim import World
from vsprite.sim._quality import pointer_reach


@pytest.fixture(scope="module")
def fish():
    if not default_bundle_path().exists():
        pytest.skip("the default bundle is not installed")
    return load_bundle()


def _hold_right(fish, seed, slide):
    world = World(fish, seed=seed)
    world.wall_slide = slide
    world.add(1, controller="keyboard")
    world.set_keys({"right"})
    lo, hi = world.playable_box()
    goal, x = [], []
    for _ in range(500):
        world.step(1)
        goal.append(world.goal[0].copy())
        x.append(world.to_plane(world.position[0])[0])
    goal, x = np.array(goal[-300:]), np.array(x[-300:])
    along = np.mean(np.abs(goal[:, 1]) > 0.7)
    gap = np.median(hi[0] - x) / world.body_size
    return along, gap, world.stats["clamps"]


@pytest.mark.parametrize("seed", [0, 1])
def test_held_into_a_wall_the_creature_slides_along_it_in_view(fish, seed):
    along, gap, clamps = _hold_right(fish, seed, slide=True)
    # Measured 0.73-0.80 of the steps heading along the wall; pushed off the
    # wall instead (wall_slide=False, the old rule), 0.10-0.29.
    assert along >= 0.5
    assert _hold_right(fish, seed, slide=False)[0] < along
    # At the edge of the playable area (measured -0.03..-0.09 bodies past it),
    # so the whole body stays nearly in view, and never on the glass.
    assert -0.25 <= gap <= 0.5
    assert clamps == 0


def test_pointer_is_reached_at_20_points_near_every_edge(fish):
    reach, points, misses = pointer_reach(fish, seed=0, count=20)
    assert points == 20
    assert reach >= 0.9, misses   # measured 20 of 20
