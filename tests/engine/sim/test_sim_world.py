"""The World's storage, API checks, time stepping and the choice rule itself."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_bundles import make_bundle

from vsprite.bundle import Bundle
from vsprite.errors import VspriteError
from vsprite.sim import DEFAULT_NOVELTY, Controller, World, keys_to_goal

WIDE = ((-1e5, -1e5, -10.0), (1e5, 1e5, 10.0))  # a tank with walls out of reach


def test_add_grows_capacity_and_keeps_state(bundle):
    world = World(bundle, seed=3, capacity=4)
    first = world.add(3, position=(1.0, 2.0, 3.0), sprite=[5, 6, 7])
    assert first.tolist() == [0, 1, 2]
    more = world.add(10, controller="flock")
    assert more.tolist() == list(range(3, 13))
    assert world.capacity >= 13 and len(world) == 13
    assert world.position[:3].tolist() == [[1.0, 2.0, 3.0]] * 3
    assert world.sprite[:3].tolist() == [5, 6, 7]
    assert (world.controller[3:] == Controller.FLOCK).all()
    lo, hi = world.bounds
    assert ((world.position >= lo) & (world.position <= hi)).all()
    # Views are read-only: state changes go through the API.
    with pytest.raises(ValueError):
        world.position[0, 0] = 5.0
    with pytest.raises(ValueError):
        world.sprite[0] = 1


def test_indices_are_checked_before_any_kernel_sees_them(bundle):
    world = World(bundle)
    world.add(2)
    n_tiles = bundle.n_sprites
    with pytest.raises(VspriteError, match="outside the bundle"):
        world.add(1, sprite=n_tiles)
    with pytest.raises(VspriteError, match="outside the bundle"):
        world.set_sprite([0], -1)
    with pytest.raises(VspriteError, match="sprite id 2 is outside"):
        world.set_controller([2], "mouse")
    with pytest.raises(VspriteError, match="unknown controller"):
        world.set_controller(None, "joystick")
    with pytest.raises(VspriteError, match="inside the bounds"):
        world.set_position([0], (1e9, 0, 0))
    with pytest.raises(VspriteError, match="finite"):
        world.set_pointer((np.nan, 0, 0))
    with pytest.raises(VspriteError):
        world.set_goal([0], np.array([[np.inf, 0.0]]))
    assert len(world) == 2  # the failed add added nothing


def test_in_memory_bundle_is_validated(bundle):
    arrays = bundle.arrays()
    arrays["edge_target"] = arrays["edge_target"].copy()
    arrays["edge_target"][0] = bundle.n_sprites + 7  # would read out of bounds
    with pytest.raises(VspriteError, match="edge_target"):
        World(Bundle(bundle.meta, arrays))


@pytest.mark.parametrize("keys, angle", [
    ({"right"}, 0), ({"d"}, 0), ({"up", "right"}, 45), ({"w"}, 90), ({"left", "up"}, 135),
    ({"a"}, 180), ({"down", "left"}, 225), ({"S"}, 270), ({"down", "d"}, 315),
    ({262, 265}, 45),  # glfw codes: right + up
])
def test_keys_give_the_eight_compass_directions(keys, angle):
    goal = keys_to_goal(keys)
    assert np.allclose(goal, [math.cos(math.radians(angle)), math.sin(math.radians(angle))])


@pytest.mark.parametrize("keys", [set(), {"left", "right"}, {"q", "space"}, {"w", "s"}])
def test_no_key_or_cancelling_keys_mean_free_play(keys):
    assert keys_to_goal(keys) is None


def test_fixed_step_accumulator_is_independent_of_display_rate(bundle):
    fps = bundle.fps
    counts = {}
    for display in (30.0, 60.0, 144.0):
        world = World(bundle)
        world.add(1)
        for _ in range(int(display * 2)):  # two seconds of frames
            alpha = world.advance(1.0 / display)
            assert 0.0 <= alpha < 1.0
        counts[display] = world.steps
    assert all(abs(c - 2 * fps) <= 1 for c in counts.values()), counts
    # A long stall runs at most max_catch_up steps, instead of snowballing.
    world = World(bundle)
    world.add(1)
    world.advance(10.0)
    assert world.steps == world.max_catch_up


def test_draw_positions_interpolate_between_the_last_two_steps(bundle):
    world = World(bundle, bounds=WIDE)
    world.add(5, position=(0, 0, 0), controller="keyboard")
    world.set_keys({"right"})
    world.step(20)
    before, after = world.previous_position.copy(), world.position.copy()
    assert (after[:, 0] > before[:, 0]).all()
    for alpha in (0.0, 0.25, 1.0):
        assert np.allclose(world.draw_positions(alpha), before + alpha * (after - before))
    alpha = world.advance(0.5 / bundle.fps)
    assert np.allclose(world.draw_positions(), world.previous_position
                       + alpha * (world.position - world.previous_position))


def _reference_choice(bundle, sprite, goal, sector, blend, heading, hysteresis):
    """Per sprite: (level, F of every out-edge, interpolated?) by FORMAT.md,
    written plainly.

    The two nearest direction tables are interpolated while the sprite heads
    within a sector of its goal, else the nearer one alone. Level is None where
    the goal sits within 1e-3 of a decision border (the kernel's fast atan2 may
    fall either side).
    """
    d = len(bundle.directions)
    directions = bundle.directions.astype(float)
    wrap = lambda x: (x + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
    out = []
    sin_width = math.sin(min(2 * math.pi / d, math.pi / 2))
    for i, g, old, n, h in zip(sprite, goal, sector, blend, heading.astype(float)):
        e0, e1 = bundle.edge_offsets[i], bundle.edge_offsets[i + 1]
        targets, costs = bundle.edge_target[e0:e1], bundle.edge_cost[e0:e1].astype(float)
        if not g.any():
            out.append((-1, costs + bundle.alpha * bundle.value_free[targets], False))
            continue
        phi = math.atan2(g[1], g[0]) % (2 * math.pi)
        below = np.flatnonzero(directions <= phi)
        a = int(below[-1]) if below.size else d - 1
        b = (a + 1) % d
        gap = (directions[b] - directions[a]) % (2 * math.pi) or 2 * math.pi
        w = ((phi - directions[a]) % (2 * math.pi)) / gap
        nearest = a if w < 0.5 else b
        margin = abs(w - 0.5) * gap
        switch = old < 0
        if not switch and nearest != old:
            excess = (abs(wrap(phi - directions[old]))
                      - abs(wrap(phi - directions[nearest])) - hysteresis)
            switch = excess > 0
            margin = min(margin, abs(excess))
        level = bundle.blend_frames if switch else n
        # Interpolate only while heading roughly at the goal; else the nearer table.
        norm = np.hypot(*h)
        sine = (h[0] * g[1] - h[1] * g[0]) / norm if norm > 0 else 0.0
        aligned = norm > 0 and h @ g > 0 and abs(sine) < sin_width
        if not aligned:
            w = float(w >= 0.5)
        if norm > 0:
            margin = min(margin, abs(abs(sine) - sin_width), abs(h @ g) / norm)
        if margin < 1e-3:
            out.append((None, None, False))
            continue

        def table(t):
            if level == 0:
                return (bundle.direction_cost[t, targets]
                        + bundle.alpha * bundle.value_direction[t, 0, targets])
            return bundle.alpha * bundle.value_direction[t, level - 1, targets]
        out.append((level, costs + (1 - w) * table(a) + w * table(b), 0.05 < w < 0.95))
    return out


@pytest.fixture(scope="module")
def odd_directions_bundle(tmp_path_factory):
    """Five unevenly spaced direction tables."""
    return make_bundle(tmp_path_factory.mktemp("odd") / "odd.vsb",
                       directions=np.radians([10.0, 80.0, 150.0, 200.0, 300.0]))


@pytest.mark.parametrize("which,novelty", [("compass", 0.0), ("uneven", 0.0),
                                           ("compass", DEFAULT_NOVELTY)])
def test_greedy_choice_follows_the_tables(bundle, odd_directions_bundle, which, novelty):
    """Ground truth: without novelty, the kernel's choice minimises F exactly as
    FORMAT.md defines it (interpolated directions, blend-in levels, free play);
    with it, it costs at most the novelty penalty more."""
    bundle = bundle if which == "compass" else odd_directions_bundle
    world = World(bundle, bounds=WIDE, seed=5, novelty=novelty, max_direction_gap=None)
    world.heading_trim = 0.0  # the trim moves the lookup angle on purpose
    rng = np.random.default_rng(0)
    n = 600
    world.add(n, position=(0, 0, 0), controller="scripted")
    checked_levels = set()
    interpolated = 0
    for round_ in range(12):
        angles = rng.uniform(0, 2 * np.pi, n)
        angles[rng.random(n) < 0.2] = np.nan  # some free play
        if round_ % 3:
            # Keep most goals, so that blend counters run down between changes.
            keep = rng.random(n) < 0.8
            old = world.goal_angle()
            angles = np.where(keep & np.isfinite(old), old, angles)
        world.set_goal(None, angles)
        sprite, sector, blend = world.sprite.copy(), world.sector.copy(), world.blend.copy()
        heading = world.heading.copy()
        # The novelty penalty's bound: what a choice may cost above the least F.
        slack = world.novelty * bundle.sigma * (1 + world._arrays["streak"][:n])
        world.step()
        goal = world.goal.copy()
        reference = _reference_choice(bundle, sprite, goal, sector, blend, heading,
                                      0.25 * 2 * math.pi / len(bundle.directions))
        assert (world.sector[np.isfinite(angles)] >= 0).all()
        for k in range(n):
            level, future, mixed = reference[k]
            if level is None:
                continue
            interpolated += mixed
            e0 = bundle.edge_offsets[sprite[k]]
            chosen = np.flatnonzero(bundle.edge_target[e0:e0 + len(future)] == world.sprite[k])
            assert chosen.size, f"sprite {k} moved along no edge"
            # The fast atan2 can shift the weight by ~1e-4: allow near ties only.
            assert future[chosen].min() <= (future.min() + 1e-3 * (1 + abs(future.min()))
                                            + slack[k])
            assert world.blend[k] == max(level - 1, 0)
            checked_levels.add(min(level, 1))
    assert checked_levels == {-1, 0, 1}
    assert interpolated > 500  # blends of two tables were checked, not only one


def test_temperature_draws_follow_the_softmax(bundle):
    temperature = 2.0
    world = World(bundle, bounds=WIDE, seed=11, temperature=temperature)
    n = 40_000
    start = 100
    world.add(n, position=(0, 0, 0), sprite=start)  # free play, same state
    world.step()
    e0, e1 = bundle.edge_offsets[start], bundle.edge_offsets[start + 1]
    targets = bundle.edge_target[e0:e1]
    future = bundle.edge_cost[e0:e1] + bundle.alpha * bundle.value_free[targets]
    p = np.exp(-(future - future.min()) / (bundle.sigma * temperature))
    p /= p.sum()
    freq = np.array([(world.sprite == t).mean() for t in targets])
    assert np.isclose(freq.sum(), 1.0)
    assert np.all(np.abs(freq - p) < 5 * np.sqrt(p * (1 - p) / n) + 1e-3), (freq, p)
    assert (freq > 0).sum() >= 2  # it does draw, not only take the best
    # Greedy takes the minimum for every sprite.
    world.temperature = 0.0
    world.set_sprite(None, start)
    world.step()
    assert (world.sprite == targets[np.argmin(future)]).all()


def test_sector_change_restarts_the_blend_countdown(bundle):
    # Sectors of the bundle's own 8 directions (no tables solved in between).
    world = World(bundle, bounds=WIDE, max_direction_gap=None)
    world.add(1, position=(0, 0, 0), controller="scripted")
    world.set_goal([0], 0.0)
    levels = []
    for _ in range(8):
        world.step()
        levels.append(int(world.blend[0]))
    n = bundle.blend_frames
    assert levels[:n + 1] == list(range(n - 1, -1, -1)) + [0]
    world.set_goal([0], math.radians(10))  # same sector: no restart
    world.step()
    assert world.blend[0] == 0
    world.set_goal([0], math.radians(100))  # new sector
    world.step()
    assert world.blend[0] == n - 1 and world.sector[0] == 2
    world.set_goal([0], math.radians(118))  # just over the border: hysteresis holds
    world.step()
    assert world.sector[0] == 2 and world.blend[0] == n - 2


def test_ground_plane_moves_in_x_and_minus_z(ground_bundle):
    world = World(ground_bundle, seed=2)
    assert world.plane == "ground"
    world.add(1, position=(0.0, 0.0, 0.0), sprite=5, controller="keyboard")
    world.set_keys({"up"})  # plane +y is away from the viewer: world -z
    world.step(1)
    v = ground_bundle.velocity[world.sprite[0]]
    assert np.allclose(world.position[0], [v[0], 0.0, -v[1]], atol=1e-5)
    world.step(59)
    assert world.position[0, 2] < -40 and abs(world.position[0, 1]) == 0.0


def test_choice_tables_give_the_cheapest_edge(bundle, odd_directions_bundle):
    """The greedy choice decided ahead (vsprite.sim._choice.choice_tables) is the
    cheapest out-edge at any weight between two direction tables, the first of
    equals at w = 0 and w = 1, and the cheapest in free play."""
    from vsprite.sim import _choice as C
    from vsprite.sim._world import _kernel_tables

    rng = np.random.default_rng(3)
    for b in (bundle, odd_directions_bundle):
        t = _kernel_tables(b, b.directions, b.direction_cost, b.value_direction)
        offsets, target, cost, future, free_future = (t.edge_offsets, t.edge_target,
                                                      t.edge_cost, t.future, t.free_future)
        choice_w, choice_e, free_best = t.choice_w, t.choice_e, t.free_best
        n_levels, n_sprites, n_dir = future.shape
        checked = 0
        for _ in range(3000):
            level, i, a = rng.integers(n_levels), rng.integers(n_sprites), rng.integers(n_dir)
            bb = (a + 1) % n_dir
            e0, e1 = offsets[i], offsets[i + 1]
            j = target[e0:e1]
            w = float(rng.choice([0.0, 1.0, rng.random()]))
            f = (cost[e0:e1].astype(float) + (1 - w) * future[level, j, a]
                 + w * future[level, j, bb])
            n_seg = choice_e[level, i, a, C.CHOICE_COUNT]
            if n_seg == 0:
                continue  # the step compares the edges itself
            if w == 0.0:
                seg = choice_e[level, i, a, C.CHOICE_AT_ZERO]
            elif w == 1.0:
                seg = choice_e[level, i, a, C.CHOICE_AT_ONE]
            else:
                ends = choice_w[level, i, a]
                seg = choice_e[level, i, a, C.CHOICE_FIRST_SEGMENT + int((w >= ends).sum())]
            if w in (0.0, 1.0):
                assert seg == int(np.argmin(f))  # exactly the first of the cheapest
            else:
                assert f[seg] <= f.min() + 1e-6 * (1 + abs(f.min()))
            checked += 1
        assert checked > 2500
        free = cost.astype(np.float32) + free_future[target]
        for i in range(n_sprites):
            e0, e1 = offsets[i], offsets[i + 1]
            assert free_best[i] == e0 + int(np.argmin(free[e0:e1]))
