"""No visible repetition at the default settings, without losing the heading;
the per-step record of the chosen transitions; true speed at any frame rate."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sim_bundles import make_bundle

from vsprite.bundle import default_bundle_path, load_bundle
from vsprite.sim import DEFAULT_NOVELTY, World
from vsprite.sim._quality import exact_period

WIDE = ((-1e6, -1e6, -10.0), (1e6, 1e6, 10.0))
COMPASS = np.radians(np.arange(8) * 45.0)


def _steered(bundle, per_goal=6, warmup=200, window=300, seed=3, **settings):
    """Scripted sprites held on the 8 compass goals in a wall-less tank: the tiles
    shown and the displacements over the last ``window`` steps."""
    world = World(bundle, bounds=WIDE, seed=seed, wall_margin=0.0, **settings)
    goal = np.repeat(COMPASS, per_goal)
    ids = world.add(len(goal), position=np.zeros((len(goal), 3)), controller="scripted")
    world.set_goal(ids, goal)
    world.step(warmup)
    shown, moved = [], []
    for _ in range(window):
        world.step(1)
        shown.append(world.sprite.copy())
        moved.append((world.position - world.previous_position)[:, :2].astype(np.float64))
    return goal, np.array(shown), np.array(moved)


def _cycle_share(shown):
    return np.mean([exact_period(shown[:, k]) > 0 for k in range(shown.shape[1])])


def _median_error_deg(goal, moved):
    angle = np.arctan2(moved[..., 1], moved[..., 0])
    err = np.abs((angle - goal[None, :] + np.pi) % (2 * np.pi) - np.pi)
    return float(np.degrees(np.median(err)))


@pytest.fixture(scope="module")
def many_runs(tmp_path_factory):
    """A synthetic bundle of 36 short runs at speeds 0.8..3 (several creatures'
    worth of footage), where greedy walks settle into loops of 7 to 37 steps."""
    return make_bundle(tmp_path_factory.mktemp("novelty") / "many.vsb", n_runs=36,
                       run_length=30, speed=(0.8, 3.0), seed=5)


def _fish():
    if not default_bundle_path().exists():
        pytest.skip("the default bundle is not installed")
    return load_bundle()


def test_exact_period_finds_the_smallest_period():
    assert exact_period(np.tile([1, 2, 3], 20)) == 3
    assert exact_period(np.arange(60)) == 0
    assert exact_period(np.r_[np.tile([4, 5], 20), 9]) == 0


@pytest.mark.parametrize("which", ["fish", "many_runs"])
def test_default_settings_replay_no_exact_cycle_and_keep_the_heading(which, request):
    bundle = _fish() if which == "fish" else request.getfixturevalue("many_runs")
    # Without the novelty penalty, greedy walks do loop (the defect itself):
    # measured 32% of sprites on the fish and 23-30% on the synthetic bundle.
    goal, shown, _ = _steered(bundle, novelty=0.0)
    assert _cycle_share(shown) >= 0.1
    goal, shown, moved = _steered(bundle)
    assert World(bundle).novelty == DEFAULT_NOVELTY > 0
    assert _cycle_share(shown) == 0.0
    # Measured 1.8-2.1 deg on the fish, 3.5 on the synthetic bundle.
    assert _median_error_deg(goal, moved) <= 5.0


def test_temperature_alone_costs_accuracy_that_novelty_does_not():
    fish = _fish()
    goal, shown, moved = _steered(fish, temperature=0.3, novelty=0.0)
    hot = _median_error_deg(goal, moved)
    goal, shown, moved = _steered(fish)
    assert _median_error_deg(goal, moved) < 0.7 * hot   # measured 2 vs 4.6 deg


def test_last_transitions_and_the_log_name_real_edges(bundle):
    world = World(bundle, seed=4)
    world.add(5, controller="scripted")
    world.set_goal(None, 0.0)
    came, went, cost = world.last_transitions
    assert (came == went).all() and (cost == 0).all()
    world.record_transitions()
    world.step(12)
    log = world.transition_log()
    assert log["from"].shape == log["to"].shape == log["cost"].shape == (12, 5)
    assert (log["to"][-1] == world.sprite).all()
    assert (log["from"][1:] == log["to"][:-1]).all()
    offsets, target, edge_cost = bundle.edge_offsets, bundle.edge_target, bundle.edge_cost
    for f, t, c in zip(log["from"].ravel(), log["to"].ravel(), log["cost"].ravel()):
        out = slice(offsets[f], offsets[f + 1])
        match = target[out] == t
        assert match.any() and np.isclose(edge_cost[out][match], c).any()
    world.record_transitions(False)
    world.step(3)
    assert len(world.transition_log()["to"]) == 0


def test_novelty_must_be_finite_and_not_negative(bundle):
    from vsprite.errors import VspriteError

    with pytest.raises(VspriteError):
        World(bundle, novelty=-1)
    world = World(bundle)
    with pytest.raises(VspriteError):
        world.novelty = float("nan")


def test_high_frame_rate_footage_plays_at_true_speed(tmp_path):
    # 500 fps footage shown at 30 fps needs about 17 steps per frame.
    fast = make_bundle(tmp_path / "fast.vsb", fps=500.0)
    world = World(fast, bounds=WIDE)
    world.add(1, controller="scripted")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for _ in range(30):
            world.advance(1 / 30)
    assert abs(world.steps - 500) <= 1
    assert world.dropped_steps == 0


def test_a_stall_beyond_the_cap_is_counted_and_a_lasting_one_warns(bundle):
    world = World(bundle)
    world.add(1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # one hitch (a first frame's compile) is quiet
        world.advance(10.0)
    assert world.steps == world.max_catch_up
    assert world.dropped_steps >= 10 * bundle.fps - world.max_catch_up - 1
    with pytest.warns(RuntimeWarning, match="max_catch_up"):
        for _ in range(3):  # a simulation that cannot keep up: said once
            world.advance(10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        world.advance(10.0)
    assert world.steps == 5 * world.max_catch_up


def test_the_memory_samples_a_short_cycle_at_many_of_its_tiles(tmp_path):
    """A walk forced round a cycle of 10 tiles: the novelty memory must hold several
    of its tiles, or the penalty falls on one edge of the cycle only. (With a whole
    stride of 10 steps, every remembered tile was the same one.)"""
    from sim_bundles import bundle_arrays

    from vsprite.bundle import save_bundle

    meta, arrays = bundle_arrays()
    n = len(arrays["velocity"])
    # Tiles 0..9 form the cycle; every other tile leads into it.
    target = np.where(np.arange(n) < 10, (np.arange(n) + 1) % 10, 0)
    arrays["edge_offsets"] = np.arange(n + 1, dtype=np.int64)
    arrays["edge_target"] = target.astype(np.int32)
    arrays["edge_cost"] = np.ones(n, np.float32)
    save_bundle(tmp_path / "ring.vsb", meta, arrays)
    world = World(load_bundle(tmp_path / "ring.vsb"), bounds=WIDE, wall_margin=0.0)
    world.add(1, position=np.zeros((1, 3)), controller="scripted", sprite=0)
    world.set_goal(None, [0.0])
    world.step(10 * len(world._memory.recent[0]))
    remembered = world._memory.recent[0]
    assert (remembered >= 0).all()
    assert len(np.unique(remembered)) >= 4
