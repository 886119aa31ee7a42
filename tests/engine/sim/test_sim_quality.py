"""The quality report measures what it says, on bundles with known truth."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from sim_bundles import make_bundle

from vsprite.bundle import default_bundle_path
from vsprite.sim import format_quality, measure_quality
from vsprite.sim._quality import (GOALS_DEG, HOLD_FRAMES, HOLD_SECONDS, TURN_TOLERANCE_DEG,
                                 _first_turns, footage_coverage, footage_turn_steps,
                                 pointer_points, replays)


@pytest.fixture(scope="module")
def turning(tmp_path_factory):
    """Runs of 60 frames, each turning at its own steady rate of up to 0.1 rad/frame."""
    return make_bundle(tmp_path_factory.mktemp("quality") / "turning.vsb", run_length=60,
                       turn=0.1, jumps=8)


@pytest.mark.parametrize("turn_deg", [90, 180])
def test_footage_turn_latency_matches_the_runs_turn_rates(turning, turn_deg):
    heading = np.unwrap(np.arctan2(turning.velocity[:, 1], turning.velocity[:, 0]))
    run = turning.run
    need = math.radians(turn_deg - TURN_TOLERANCE_DEG)
    fastest = np.inf
    for r in np.unique(run):
        rate = abs(float(np.median(np.diff(heading[run == r]))))
        if rate * ((run == r).sum() - 1) >= need:
            fastest = min(fastest, math.ceil(need / rate - 1e-9))
    assert np.isfinite(fastest)
    assert abs(footage_turn_steps(turning, turn_deg, quantile=0.0) - fastest) <= 1


def test_report_of_a_synthetic_bundle(bundle):
    report = measure_quality(bundle, per_goal=4, pointer_count=9, novelty=0.0)
    assert len(report.heading_error_deg) == 16
    assert 0.0 <= report.cycle_share <= 1.0
    assert 0.0 <= report.replay_share <= 1.0
    assert report.pointer_points == 9
    assert report.footage_turn_steps["180"] is None  # these runs turn slowly
    # The footage's own next frames: the walks along runs keep most steps.
    assert 0.0 <= report.jump_share < 0.5
    text = format_quality(report)
    assert "repetition" in text and "pointer" in text
    json.dumps(report.as_dict())


def test_pointer_points_cover_every_wall(bundle):
    from vsprite.sim import World

    world = World(bundle)
    lo, hi = world.playable_box()
    points = pointer_points(world, 20, seed=1)
    assert points.shape == (20, 2)
    assert ((points >= lo) & (points <= hi)).all()
    near = 0.3 * world.body_size
    for axis in (0, 1):
        assert (points[:, axis] - lo[axis] < near).any()
        assert (hi[axis] - points[:, axis] < near).any()


def test_inspect_quality_json_on_the_default_fish():
    """Issue 13's "done when" figures, at the default settings, on the default fish."""
    if not default_bundle_path().exists():
        pytest.skip("the default bundle is not installed")
    out = subprocess.run([sys.executable, "-m", "vsprite.precompute", "inspect",
                          str(default_bundle_path()), "--quality", "--json"],
                         capture_output=True, text=True, timeout=300, check=True).stdout
    q = json.loads(out)["quality"]
    assert q["cycle_share"] == 0.0
    # The default fish is filmed swimming 16 headings (assets/build_fish_bundle.sh),
    # so the footage holds every goal and every goal is held to 5 degrees
    # (measured 0.8-2.8 deg, the worst at 247.5 over world seeds 0-3; the fish of
    # 8 compass headings measured 4.2-12.6 deg at the half-way goals it only passes).
    assert all(q["goal_held"]), q["footage_hold_s"]
    assert max(q["heading_error_deg"]) <= 5.0, q["heading_error_deg"]
    assert q["heading_error_held_max_deg"] == pytest.approx(max(q["heading_error_deg"]), abs=0.01)
    assert q["heading_error_halfway_deg"] <= q["heading_error_compass_deg"] + 1.0
    assert q["heading_swing_deg"] <= 6.0                      # no zig-zag (was 9.3, then 7.0)
    assert q["pointer_points"] == 20 and q["pointer_reach"] == 1.0
    for turn in ("90", "180"):
        assert q["turn_steps"][turn] <= 1.5 * q["footage_turn_steps"][turn]
    assert q["jitter_deg"] <= 1.2 * q["footage_jitter_deg"]
    assert q["pops"] <= 1.2 * q["footage_pops"] + 1e-3
    assert q["identity_switches"] is None  # one creature


@pytest.mark.parametrize("n_runs", [8, 16])
def test_footage_holds_the_headings_its_runs_swim(tmp_path, n_runs):
    """Runs of 40 frames at 25 fps, each at one heading (k * 360 / n_runs, within
    3 degrees): the footage holds exactly those goals, for the whole run."""
    bundle = make_bundle(tmp_path / "steady.vsb", n_runs=n_runs, run_length=40, turn=0.0,
                         jumps=4)
    hold_s, held = footage_coverage(bundle)
    swum = [round(g / (360 / n_runs), 6) == round(g / (360 / n_runs)) for g in GOALS_DEG]
    assert held == swum
    np.testing.assert_allclose(np.array(hold_s)[swum], 40 / 25.0)
    assert (np.array(hold_s)[~np.array(swum)] == 0).all()


def test_a_heading_passed_mid_turn_is_not_held(tmp_path):
    """Runs turning 4 degrees a frame pass each goal in at most 3 frames within
    5 degrees: shorter than a stretch that counts, however long the runs."""
    bundle = make_bundle(tmp_path / "turning.vsb", n_runs=8, run_length=60, turn=0.0, jumps=4)
    # Make every run turn at exactly 4 degrees a frame (the velocity is the truth the
    # report reads; the tables do not matter to the footage's coverage).
    t = np.tile(np.arange(60), 8)
    heading = np.radians(45.0 * bundle.run + 4.0 * t)
    speed = np.linalg.norm(bundle.velocity, axis=1)
    bundle.velocity[:] = np.stack([np.cos(heading), np.sin(heading)], 1) * speed[:, None]
    hold_s, held = footage_coverage(bundle)
    assert not any(held)
    assert max(hold_s) == 0.0


def test_a_heading_held_once_is_not_held(tmp_path):
    """One run of 10 frames (0.4 s at 25 fps) per compass heading: each is a
    stretch long enough to count, but one stretch cannot be played for long
    without replaying it, so the footage holds no goal."""
    bundle = make_bundle(tmp_path / "once.vsb", n_runs=8, run_length=10, turn=0.0, jumps=4,
                         idle_runs=0)
    shortest = max(HOLD_FRAMES, math.ceil(HOLD_SECONDS * bundle.fps))
    assert shortest <= 10 < 2 * shortest
    hold_s, held = footage_coverage(bundle)
    assert not any(held)
    np.testing.assert_allclose(np.array(hold_s)[0::2], 10 / 25.0)


def test_replays_find_a_clip_played_three_times_and_no_more():
    walk = list(range(100, 120))                  # 20 fresh tiles
    loop = [7, 8, 9, 10, 11]                      # a clip of 5, played 3 times
    share, periods = replays(walk + loop * 3 + walk[:10])
    assert periods == [5] and share == pytest.approx(15 / 45)
    share, periods = replays(walk + loop * 2 + [7, 8, 9] + walk[:10])   # 2.6 copies
    assert (share, periods) == (0.0, [])
    share, periods = replays([3] * 12)            # one frame held: period 1
    assert (share, periods) == (1.0, [1])
    # A clip longer than the longest counted is not a replay, however often.
    share, periods = replays(list(range(50)) * 3, max_steps=40)
    assert (share, periods) == (0.0, [])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_first_turns_match_a_direct_scan(seed):
    rng = np.random.default_rng(seed)
    for n in (2, 3, 17, 300):
        heading = np.cumsum(rng.normal(0.0, 0.1, n))
        need = float(rng.uniform(0.05, 1.5))
        direct = []
        for t in range(n - 1):
            hit = np.nonzero(np.abs(heading[t + 1:] - heading[t]) >= need)[0]
            if hit.size:
                direct.append(hit[0] + 1)
        assert _first_turns(heading, need).tolist() == direct
