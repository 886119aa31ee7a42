"""A World of several bundles: each sprite plays its own species' graph, walks as
it would alone, flocks with every species or only its own, and one renderer call
draws them all."""

from __future__ import annotations

import numpy as np
import pytest
from sim_bundles import bundle_arrays

from vsprite.bundle import Bundle
from vsprite.errors import VspriteError
from vsprite.sim import World

WIDE = ((-1e5, -1e5, -10.0), (1e5, 1e5, 10.0))


def _species(colour, sigma=None, **kwargs):
    """An in-memory synthetic bundle with solid tiles of ``colour`` (and the
    given ``sigma``)."""
    meta, arrays = bundle_arrays(**kwargs)
    if sigma is not None:
        meta["sigma"] = float(sigma)
    tiles = arrays["tiles"]
    tiles[..., :3] = np.where(tiles[..., 3:] > 0, np.asarray(colour, np.uint8), 0)
    return Bundle(meta, arrays)


@pytest.fixture(scope="module")
def fish():
    return _species((255, 0, 0), n_runs=24, seed=0)


@pytest.fixture(scope="module")
def crab(fish):
    # Another graph (other runs, fewer tiles) whose costs are in units half as big
    # as the fish's (exactly: a power of 2 keeps the world's cost scaling exact).
    return _species((0, 0, 255), sigma=fish.sigma / 2, n_runs=20, seed=7)


def _edges(bundle):
    src = np.repeat(np.arange(bundle.n_sprites), np.diff(bundle.edge_offsets))
    return set(zip(src.tolist(), np.asarray(bundle.edge_target).tolist()))


def _populate(world, bundle, n, first_id, positions, tiles):
    ids = world.add(n, position=positions, sprite=tiles, controller="scripted", bundle=bundle)
    assert ids[0] == first_id
    world.set_goal(ids, np.linspace(0, 2 * np.pi, n, endpoint=False) + 0.1)
    world.set_controller(ids[::5], "free")
    world.set_controller(ids[1::5], "mouse")
    world.set_controller(ids[2::5], "keyboard")
    return ids


def test_each_sprite_plays_only_its_own_bundles_tiles_and_edges(fish, crab):
    world = World([fish, crab], seed=4, temperature=0.3)
    assert world.bundles == (fish, crab) and world.bundle is fish
    a = world.add(40, controller="flock")
    b = world.add(40, controller="scripted", bundle=crab)
    world.set_goal(b, 1.0)
    c = world.add(20, controller="mouse", bundle=1)
    world.set_pointer((0.0, 0.0, 0.0))
    assert (world.bundle_index == np.repeat([0, 1, 1], [40, 40, 20])).all()
    with pytest.raises(ValueError):
        world.bundle_index[0] = 1  # read-only
    own_edges = [_edges(fish), _edges(crab)]
    world.record_transitions()
    world.step(120)
    log = world.transition_log()
    for ids, species in ((a, 0), (np.concatenate([b, c]), 1)):
        came, went = log["from"][:, ids], log["to"][:, ids]
        size = world.bundles[species].n_sprites
        assert came.min() >= 0 and went.max() < size
        assert set(zip(came.ravel().tolist(), went.ravel().tolist())) <= own_edges[species]
    # The shown tiles and costs are the bundle's own (the costs in its own units).
    came, went, cost = world.last_transitions
    for k in range(world.n):
        bundle = world.bundles[world.bundle_index[k]]
        e0, e1 = bundle.edge_offsets[came[k]], bundle.edge_offsets[came[k] + 1]
        edge = e0 + np.flatnonzero(np.asarray(bundle.edge_target[e0:e1]) == went[k])[0]
        assert cost[k] == pytest.approx(float(bundle.edge_cost[edge]), rel=1e-6, abs=1e-7)
    assert (world.sprite == went).all()
    assert (world.mirrored == 0).all()


@pytest.mark.parametrize("temperature", [0.0, 0.3])
def test_a_species_walks_in_a_shared_world_as_it_would_alone(fish, crab, temperature):
    """The crab's costs are scaled by sigma_fish / sigma_crab (exactly 2), so one
    temperature and one novelty mean the same to both: its sprites make every
    choice they make in a world of their own."""
    rng = np.random.default_rng(1)
    n = 60
    positions = rng.uniform(-300, 300, (n, 3)) * [1, 1, 0]
    tiles = rng.integers(0, crab.n_sprites, n)
    alone = World(crab, bounds=WIDE, seed=9, temperature=temperature, wall_margin=50.0)
    shared = World([fish, crab], bounds=WIDE, seed=9, temperature=temperature,
                   wall_margin=50.0)
    for world in (alone, shared):
        world.set_pointer((40.0, -20.0, 0.0))
        world.set_keys({"up", "right"})
    _populate(alone, 0, n, 0, positions, tiles)
    _populate(shared, crab, n, 0, positions, tiles)
    fish_ids = shared.add(30, controller="flock")   # the other species swims by
    assert (shared.bundle_index[fish_ids] == 0).all()
    for _ in range(4):
        alone.step(40)
        shared.step(40)
        np.testing.assert_array_equal(shared.sprite[:n], alone.sprite)
        np.testing.assert_array_equal(shared.position[:n], alone.position)
        np.testing.assert_array_equal(shared.last_transitions[2][:n],
                                      alone.last_transitions[2])


def _flock_goal_expected(world, apart):
    """Ground truth of alignment alone: the mean unit heading of each sprite's
    neighbours (of its own species with ``apart``), from the state before a step."""
    radius = world.flocking.neighbour_radius
    pos = world.to_plane(world.position)
    head = np.asarray(world.heading, np.float64)
    unit = head / np.linalg.norm(head, axis=1, keepdims=True)
    species = world.bundle_index
    out = np.zeros((world.n, 2))
    for k in range(world.n):
        d2 = ((pos - pos[k]) ** 2).sum(axis=1)
        mates = (d2 < radius ** 2) & (np.arange(world.n) != k)
        if apart:
            mates &= species == species[k]
        if mates.any():
            out[k] = unit[mates].mean(axis=0)
    return out


@pytest.mark.parametrize("predators", [False, True])
def test_flocking_mixes_species_or_keeps_them_apart(fish, crab, predators):
    """With alignment alone, a sprite's flocking goal is the mean heading of its
    flockmates: of every species with ``species="mix"``, of its own with
    ``"apart"``. Both the strips (no predators) and the predator path."""
    rng = np.random.default_rng(5)
    goals = {}
    for species in ("mix", "apart"):
        world = World([fish, crab], bounds=WIDE, seed=2, wall_margin=0.0)
        body = world.body_size
        world.set_flocking(separation=0.0, cohesion=0.0, alignment=1.0, every=1,
                           neighbour_radius=6 * body, species=species)
        n = 40
        for bundle in (0, 1):
            world.add(n, position=np.column_stack([rng.uniform(-8 * body, 8 * body, (n, 2)),
                                                   np.zeros(n)]),
                      controller="flock", bundle=bundle)
        if predators:
            # Far from everyone (no fear, no hunt): only the kernel's path changes.
            world.add(1, position=(5e4, 5e4, 0.0), controller="flock", role="predator")
        expected = _flock_goal_expected(world, species == "apart")
        world.step(1)
        got = np.asarray(world.flock_goal, np.float64)
        np.testing.assert_allclose(got[:2 * n], expected[:2 * n], atol=2e-4)
        goals[species] = got[:2 * n]
    # Keeping apart changed who follows whom.
    assert np.abs(goals["mix"] - goals["apart"]).max() > 0.05


def test_species_apart_keeps_their_distance_from_each_other(fish, crab):
    """Apart, a sprite still keeps off the other species (separation counts every
    sprite): two sprites of different species alone together push apart."""
    for predators in (False, True):
        world = World([fish, crab], bounds=WIDE, seed=2, wall_margin=0.0)
        body = world.body_size
        world.set_flocking(separation=1.0, cohesion=0.0, alignment=0.0, every=1,
                           species="apart")
        world.add(1, position=(0.0, 0.0, 0.0), controller="flock")
        world.add(1, position=(0.5 * body, 0.0, 0.0), controller="flock", bundle=1)
        if predators:
            world.add(1, position=(5e4, 5e4, 0.0), controller="flock", role="predator")
        world.step(1)
        goal = world.flock_goal
        assert goal[0, 0] < -0.1 and goal[1, 0] > 0.1


def test_several_bundles_step_the_same_on_any_thread_count_and_every_run(fish, crab):
    def run(parallel):
        world = World([fish, crab], seed=11, temperature=0.2)
        world.set_flocking(species="apart")
        world.add(300, controller="flock")
        world.add(200, controller="flock", bundle=crab)
        world.add(50, controller="scripted", bundle=crab)
        world.set_goal(np.arange(500, 550), 2.0)
        world.parallel = parallel
        world.step(60)
        return world.sprite.copy(), world.position.copy(), world.flock_goal.copy()

    serial, again, parallel = run(False), run(False), run(True)
    for x, y, z in zip(serial, again, parallel):
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(x, z)


def test_a_bundle_joins_through_add_and_tiles_are_checked_per_species(fish, crab):
    world = World(fish, seed=3)
    world.add(5)
    assert world.bundles == (fish,) and (world.bundle_index == 0).all()
    ids = world.add(4, bundle=crab, sprite=crab.n_sprites - 1)
    assert world.bundles == (fish, crab) and (world.bundle_index[ids] == 1).all()
    assert (world.sprite[ids] == crab.n_sprites - 1).all()
    assert world.add(1, bundle=crab)[0] == 9 and len(world.bundles) == 2  # known: no copy
    assert crab.n_sprites < fish.n_sprites
    fish_tile = fish.n_sprites - 1  # a fish tile, but not a crab one
    with pytest.raises(VspriteError, match=f"sprite index {fish_tile} is outside the "
                                           rf"bundle's 0\.\.{crab.n_sprites - 1}"):
        world.add(1, bundle=crab, sprite=fish_tile)
    world.set_sprite(ids, 3)
    assert (world.sprite[ids] == 3).all()
    world.set_sprite(np.arange(5), fish_tile)
    with pytest.raises(VspriteError, match=rf"0\.\.{crab.n_sprites - 1}"):
        world.set_sprite(np.arange(10), fish_tile)
    world.step(5)


@pytest.mark.parametrize("change, words", [
    ({"plane": "ground"}, "motion plane image vs ground"),
    ({"fps": 50.0}, "frame rate 25.0 vs 50.0"),
    ({"blend_frames": 3}, "blend-in frames 5 vs 3"),
])
def test_bundles_that_cannot_share_a_world_are_refused_in_one_line(fish, change, words):
    meta, arrays = bundle_arrays(seed=3, blend_frames=change.get("blend_frames", 5))
    meta.update({k: v for k, v in change.items() if k != "blend_frames"})
    other = Bundle(meta, arrays)
    for attempt in (lambda: World([fish, other]), lambda: World(fish).add(1, bundle=other)):
        with pytest.raises(VspriteError) as err:
            attempt()
        message = str(err.value)
        assert words in message and "cannot share a world" in message
        assert "\n" not in message and "(" in message  # says how to fix it


def test_bundles_with_other_directions_are_refused(fish):
    meta, arrays = bundle_arrays(seed=3, directions=np.linspace(0, 2 * np.pi, 6,
                                                                endpoint=False))
    with pytest.raises(VspriteError, match="direction tables differ"):
        World([fish, Bundle(meta, arrays)])


def test_bad_bundle_arguments_say_what_is_wrong(fish, crab):
    world = World([fish, crab])
    with pytest.raises(VspriteError, match=r"bundle 2 is outside this world's 0\.\.1"):
        world.add(1, bundle=2)
    with pytest.raises(VspriteError, match="vsprite.Bundle or an index"):
        world.add(1, bundle="crab.vsb")
    with pytest.raises(VspriteError, match="at least one bundle"):
        World([])
    with pytest.raises(VspriteError, match="species = 'both'"):
        world.set_flocking(species="both")


def test_a_two_bundle_world_renders_both_species_in_one_call(gl, fish, crab):
    from vsprite.render import Camera, Renderer

    world = World([fish, crab], bounds=((-200, -200, -10), (200, 200, 10)), seed=1)
    world.add(1, position=(-60.0, 0.0, 0.0))
    world.add(1, position=(60.0, 0.0, 0.0), bundle=crab)
    world.step(1)
    size = (200, 120)
    renderer = Renderer(gl, world.bundles, size=size, clear_color=(0, 0, 0))
    camera = Camera(position=(0, 0, 300), target=(0, 0, 0), size=size)
    renderer.render(camera, world.draw_positions(1.0), world.sprite,
                    bundle_index=world.bundle_index)
    image = renderer.read_pixels()
    for k, channel in ((0, 0), (1, 2)):
        x, y = np.round(camera.project(world.position[k][None])[0]).astype(int)
        pixel = image[y, x].astype(int)
        assert pixel[channel] > 200 and pixel[2 - channel] < 30, (k, pixel)
    # Nothing else drawn: the two squares and black.
    lit = image.max(axis=2) > 0
    assert 0 < lit.mean() < 0.2
    renderer.release()
