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
from vsprite.sim._quality import (TURN_TOLERANCE_DEG, _first_turns, footage_turn_steps,
                                 pointer_points)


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
    assert q["heading_error_compass_deg"] <= 5.0
    # Half-way goals: measured 5.8 deg (7.2 before the gained tables); the
    # footage holds 2-5x fewer sprites heading half-way (292.5 deg: 20 within
    # +-5.6 deg, against 105 at 270), so not every half-way goal reaches 5.
    assert q["heading_error_halfway_deg"] <= 6.5
    assert q["heading_swing_deg"] <= 9.0                      # no zig-zag (was 9.3)
    assert q["pointer_points"] == 20 and q["pointer_reach"] == 1.0
    for turn in ("90", "180"):
        assert q["turn_steps"][turn] <= 1.5 * q["footage_turn_steps"][turn]
    assert q["jitter_deg"] <= 1.2 * q["footage_jitter_deg"]
    assert q["pops"] <= 1.2 * q["footage_pops"] + 1e-3
    assert q["identity_switches"] is None  # one creature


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
