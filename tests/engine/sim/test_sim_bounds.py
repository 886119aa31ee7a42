"""Positions stay inside ``world.bounds`` exactly, as a user compares them.

Positions are float32 and bounds float64. A float32 clamp onto a wall can round
one ulp outside a float64 bound (issue 10: x = -286.83295 against a bound of
-286.8329366), so these tests pick bounds that float32 rounds *outwards* and
drive sprites into every wall.
"""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.sim import World


def _outward(value: float) -> float:
    """A float64 near ``value`` whose nearest float32 lies farther from zero."""
    x32 = np.float32(value)
    ulp = float(np.spacing(abs(x32)))
    # A quarter of a float32 step nearer zero still rounds to x32.
    return float(x32) - np.sign(float(x32)) * ulp / 4


def _awkward_bounds(plane):
    # Each bound is a float64 value that float32 rounding pushes out of the box.
    lo = [_outward(-286.8329366), _outward(-161.3434), _outward(-80.671717)]
    hi = [_outward(286.8329366), _outward(161.3434), _outward(80.671717)]
    if plane == "ground":
        lo[1], hi[1] = 0.0, _outward(80.671717)
    for v in lo + hi:
        if v:
            assert abs(float(np.float32(v))) > abs(v), "the bounds must round outwards"
    return np.array(lo), np.array(hi)


def _assert_inside(world):
    lo, hi = world.bounds
    p = world.position
    assert p.dtype == np.float32 and lo.dtype == np.float64
    # The comparison a user writes, and the one against float32 bounds.
    assert ((p >= lo) & (p <= hi)).all(), (p.min(0), lo, p.max(0), hi)
    assert ((p >= lo.astype(np.float32)) & (p <= hi.astype(np.float32))).all()


@pytest.mark.parametrize("which", ["bundle", "ground_bundle"])
def test_sprites_driven_into_every_wall_stay_inside_the_bounds(which, request):
    bundle = request.getfixturevalue(which)
    probe = World(bundle)
    lo, hi = _awkward_bounds(probe.plane)
    world = World(bundle, bounds=(lo, hi), seed=1, wall_margin=0.0)
    world.wall_gain = 0.0  # nothing steers them off the walls: the clamp must hold
    angles = np.arange(8) * (np.pi / 4)  # every wall and every corner
    ids = world.add(8 * 6, controller="scripted")
    world.set_goal(ids, np.repeat(angles, 6))
    touched = np.zeros((2, 3), bool)
    for _ in range(40):
        world.step(25)
        _assert_inside(world)
        p = world.position.astype(np.float64)
        lo32, hi32 = (b.astype(np.float32).astype(np.float64) for b in (lo, hi))
        touched[0] |= (np.abs(p - lo) <= np.abs(lo32 - lo) + 1e-4).any(0)
        touched[1] |= (np.abs(p - hi) <= np.abs(hi32 - hi) + 1e-4).any(0)
    axes = [0, 1] if world.plane == "image" else [0, 2]
    # Every wall of the motion plane was reached (the test drove sprites there).
    assert touched[:, axes].all(), touched
    assert world.stats["clamps"] > 0


def test_positions_set_on_a_wall_are_inside(bundle):
    lo, hi = _awkward_bounds("image")
    world = World(bundle, bounds=(lo, hi))
    corners = np.array([lo, hi, [lo[0], hi[1], lo[2]], [hi[0], lo[1], hi[2]]])
    world.add(4, position=corners)
    _assert_inside(world)
    world.set_position([0, 1], corners[2:])
    _assert_inside(world)
    world.add(50)  # spawned positions too
    _assert_inside(world)


def test_shrinking_the_tank_moves_sprites_inside_on_every_axis(bundle):
    world = World(bundle, seed=2)
    world.add(50)
    lo, hi = world.bounds
    small = (lo + 0.4 * (hi - lo), hi - 0.4 * (hi - lo))
    world.set_bounds(small)
    _assert_inside(world)
    assert world.stats["clamps"] > 0
