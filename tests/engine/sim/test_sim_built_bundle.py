"""The simulation on a bundle made by the real builder (``vsprite.precompute.graph``).

The synthetic swimming fish of ``vsprite.precompute.graph.synthetic`` comes with exact
velocities; ``build_bundle`` makes its graph and tables as ``vsprite build`` does.
"""

from __future__ import annotations

import numpy as np
import pytest

from vsprite.bundle import load_bundle
from vsprite.sim import World

graph = pytest.importorskip("vsprite.precompute.graph")
synthetic = pytest.importorskip("vsprite.precompute.graph.synthetic")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    sprites = synthetic.swimming_sprites(n_sprites=1200, tile=24, seed=0)
    path = tmp_path_factory.mktemp("built") / "fish.vsb"
    graph.build_bundle(sprites, progress=False).save(path)
    return load_bundle(path)


def _heading_errors(world, goals_deg, steps=300, settle=100):
    ids = world.add(len(goals_deg), position=(0.0, 0.0, 0.0), controller="scripted")
    world.set_goal(ids, np.radians(goals_deg))
    world.step(settle)
    start = world.position.copy()
    world.step(steps)
    move = world.to_plane(world.position) - world.to_plane(start)
    heading = np.degrees(np.arctan2(move[:, 1], move[:, 0]))
    return np.abs((heading - goals_deg + 180) % 360 - 180)


def test_built_bundle_is_steered_in_all_directions(built):
    lo = np.array([-1e5, -1e5, -1e5])
    world = World(built, bounds=(lo, -lo), seed=1)
    goals = np.repeat(np.arange(0.0, 360.0, 15.0), 3)
    errors = _heading_errors(world, goals)
    assert np.median(errors) < 5
    assert errors.max() < 15, errors.reshape(-1, 3).max(axis=1)


def test_built_bundle_holding_right_moves_in_plus_x(built):
    lo = np.array([-1e4, 0.0, -1e4])
    world = World(built, bounds=(lo, -lo), seed=2)
    world.add(built.n_sprites, position=(0.0, 0.0, 0.0), controller="keyboard",
              sprite=np.arange(built.n_sprites))  # every start, most heading elsewhere
    world.set_keys({"right"})
    start = world.position.copy()
    world.step(60)
    move = world.to_plane(world.position) - world.to_plane(start)
    assert (move[:, 0] > 0.7 * np.linalg.norm(move, axis=1)).mean() > 0.95
    assert (move[:, 0] > 0).all()
    assert np.median(move[:, 0]) > 0.5 * 60 * np.linalg.norm(built.velocity, axis=1).mean()


def test_built_bundle_long_mixed_run_stays_sane(built):
    world = World(built, seed=3, temperature=0.5)
    world.add(100, controller="flock")
    world.add(20, controller="mouse")
    world.add(20, controller="free")
    world.set_pointer(np.zeros(3))
    lo, hi = world.bounds
    for _ in range(20):
        world.step(1000)
        p = world.position
        assert np.isfinite(p).all() and ((p >= lo) & (p <= hi)).all()
        assert 0 <= world.sprite.min() and world.sprite.max() < built.n_sprites
    assert world.stats["clamps"] <= 1e-3 * 20_000 * len(world)
