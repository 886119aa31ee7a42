"""Flocking: the grid query against brute force, and the school's behaviour."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.distance import pdist

from vsprite.sim import World


def _flat_school(bundle, n, seed, half=(600.0, 400.0), **flocking):
    """``n`` flocking sprites at z = 0 (so plane distances are true distances)."""
    world = World(bundle, seed=seed, bounds=((-half[0], -half[1], -1), (half[0], half[1], 1)))
    world.set_flocking(**flocking)
    world.add(n, controller="flock")
    world.set_position(None, np.column_stack([world.position[:, :2], np.zeros(n)]))
    return world


def _reference_flock(position, heading, role, flocks, f):
    """All-pairs Reynolds terms, written plainly (the kernel's formulas)."""
    n = len(position)
    unit = heading / np.maximum(np.linalg.norm(heading, axis=1, keepdims=True), 1e-9)
    unit[np.linalg.norm(heading, axis=1) <= 1e-9] = 0
    any_predator = (role == 1).any()
    out = np.zeros((n, 2))
    for k in np.flatnonzero(flocks):
        off = position[k] - position          # from each other sprite to k
        d2 = (off ** 2).sum(1)
        others = np.arange(n) != k
        if any_predator:
            mates = others & (role == role[k])
        else:
            mates = others
        near = mates & (d2 < f.neighbour_radius ** 2)
        close = mates & (d2 < f.separation_radius ** 2)
        s2 = f.separation_radius ** 2
        push = (s2 - d2[close]) / (d2[close] + 0.05 * s2)
        sep = (off[close] * push[:, None]).sum(0) / (2.1 * f.separation_radius)
        goal = f.separation * sep
        if near.any():
            goal += f.alignment * unit[near].mean(0)
            goal += f.cohesion * (-off[near]).mean(0) / f.neighbour_radius
        if any_predator and role[k] == 0:
            threat = others & (role == 1) & (d2 < f.fear_radius ** 2)
            d = np.sqrt(d2[threat])
            goal += f.flee * (off[threat] * ((1 - d / f.fear_radius) / d)[:, None]).sum(0)
        elif any_predator:
            prey = others & (role == 0) & (d2 < f.hunt_radius ** 2)
            if prey.any():
                j = np.flatnonzero(prey)[np.argmin(d2[prey])]
                goal += f.chase * -off[j] / np.sqrt(d2[j])
        out[k] = goal
    return out


@pytest.mark.parametrize("predators", [0, 6])
def test_grid_query_matches_brute_force(bundle, predators):
    world = World(bundle, seed=9, bounds=((-500, -300, -1), (500, 300, 1)))
    world.set_flocking(every=1)
    world.add(400, controller="flock")
    world.add(50, controller="free")  # neighbours too, but not flocking themselves
    if predators:
        world.set_role(np.arange(predators), "predator")
    world.step(30)  # clumped, with real headings
    position, heading = world.position.copy(), world.heading.copy()
    world.step()
    plane = position[:, :2].astype(np.float64)
    flocks = world.controller == 3
    expected = _reference_flock(plane, heading.astype(np.float64), world.role, flocks,
                                world.flocking)
    got = world.flock_goal
    assert np.abs(expected[flocks]).max() > 0.5  # the terms are not trivially zero
    assert np.allclose(got[flocks], expected[flocks], atol=2e-3, rtol=2e-3)


def test_flock_goals_are_staggered_over_steps(bundle):
    world = _flat_school(bundle, 200, seed=1, every=4)
    world.step(8)
    before = world.flock_goal.copy()
    world.step()
    changed = (world.flock_goal != before).any(axis=1)
    # A quarter of the school recomputes its goal at each step.
    assert abs(changed.mean() - 0.25) < 0.05


def test_separation_keeps_a_minimum_distance(bundle):
    world = _flat_school(bundle, 150, seed=0)
    closest = []
    for t in range(500):
        world.step()
        if t >= 150:
            closest.append(pdist(world.position[:, :2]).min())
    separation = world.flocking.separation_radius
    assert min(closest) > 0.15 * separation
    assert np.median(closest) > 0.35 * separation
    assert world.stats["clamps"] == 0


def _order(world):
    h = world.heading / np.maximum(np.linalg.norm(world.heading, axis=1, keepdims=True), 1e-9)
    return float(np.linalg.norm(h.mean(0)))


def test_alignment_raises_the_order_parameter(bundle):
    orders = {}
    for alignment in (1.0, 0.0):
        values = []
        for seed in (0, 1):
            world = _flat_school(bundle, 150, seed=seed, alignment=alignment)
            for t in range(450):
                world.step()
                if t >= 150 and t % 5 == 0:
                    values.append(_order(world))
        orders[alignment] = np.mean(values)
    assert orders[1.0] > 0.45
    assert orders[1.0] > 2 * orders[0.0], orders


@pytest.mark.parametrize("predator_scale", [1.0, 1.3])
def test_predators_get_closer_to_prey_than_prey_to_each_other(bundle, predator_scale):
    predator_to_prey, prey_to_prey = [], []
    for seed in (0, 1):
        world = _flat_school(bundle, 150, seed=seed)
        predators = world.add(4, controller="flock", role="predator", scale=predator_scale,
                              position=(0.0, 0.0, 0.0))
        prey = np.arange(150)
        for t in range(500):
            world.step()
            if t >= 150 and t % 5 == 0:
                p = world.position[:, :2]
                tree = cKDTree(p[prey])
                predator_to_prey.append(tree.query(p[predators])[0].mean())
                prey_to_prey.append(tree.query(p[prey], k=2)[0][:, 1].mean())
    ratio = np.mean(predator_to_prey) / np.mean(prey_to_prey)
    # Bigger (hence faster) predators catch up; equal ones still get closer.
    assert ratio < (0.85 if predator_scale == 1.0 else 0.5), ratio


def test_coincident_sprites_separate(bundle):
    world = World(bundle, seed=0, bounds=((-400, -400, -1), (400, 400, 1)))
    world.add(10, position=(0.0, 0.0, 0.0), sprite=3, controller="flock")
    world.step(60)
    assert pdist(world.position[:, :2]).min() > 1.0


def test_wide_separation_still_matches_brute_force(bundle):
    """A separation radius beyond the neighbour radius: the search reaches two
    grid rows each way (each strip holds five rows), and sprites outside the
    neighbour radius still push."""
    world = World(bundle, seed=4, bounds=((-500, -300, -1), (500, 300, 1)))
    f = world.flocking
    world.set_flocking(every=1, separation_radius=1.7 * f.neighbour_radius)
    world.add(300, controller="flock")
    world.step(20)
    position, heading = world.position.copy(), world.heading.copy()
    world.step()
    flocks = world.controller == 3
    expected = _reference_flock(position[:, :2].astype(np.float64),
                                heading.astype(np.float64), world.role, flocks,
                                world.flocking)
    assert np.abs(expected).max() > 0.5
    assert np.allclose(world.flock_goal, expected, atol=2e-3, rtol=2e-3)


@pytest.mark.parametrize("predators", [0, 3])
def test_serial_and_parallel_flocking_agree_exactly(bundle, predators):
    """Flocking with sprites added on the way (the grid and its strips grow), in a
    world large enough that the parallel driver builds the grid in parallel too
    (vsprite.sim._contract.GRID_PARALLEL_MIN), gives the same bits on one thread as
    on all: without predators (strips, SIMD sums) and with (grid rows)."""
    from vsprite.sim import _contract

    worlds = []
    for parallel in (False, True):
        world = World(bundle, seed=12, bounds=((-3000, -2000, -1), (3000, 2000, 1)))
        world.parallel = parallel
        world.add(1500, controller="flock")
        world.step(10)
        world.add(_contract.GRID_PARALLEL_MIN, controller="flock")
        world.add(100, controller="free")  # neighbours that do not flock
        world.set_role(np.arange(predators), "predator")
        world.step(10)
        worlds.append(world)
    serial, parallel = worlds
    for name in ("position", "sprite", "heading", "goal", "flock_goal", "blend", "sector"):
        assert np.array_equal(getattr(serial, name), getattr(parallel, name)), name


def test_ground_plane_flocking_matches_brute_force(ground_bundle):
    """On the ground plane the motion-plane v is world -z: the grid, its strips
    and the sums work in (x, -z)."""
    world = World(ground_bundle, seed=3, bounds=((-500, 0, -300), (500, 10, 300)))
    world.set_flocking(every=1)
    world.add(400, controller="flock")
    world.step(30)
    plane, heading = world.to_plane(world.position), world.heading.copy()
    world.step()
    flocks = world.controller == 3
    expected = _reference_flock(plane, heading.astype(np.float64), world.role, flocks,
                                world.flocking)
    assert np.abs(expected).max() > 0.5
    assert np.allclose(world.flock_goal, expected, atol=2e-3, rtol=2e-3)
