"""``--plane auto`` on calibration evidence (issue 12)."""

from __future__ import annotations

import numpy as np

from vsprite.precompute.extract._plane import choose_plane


def _blobs(rows, sizes, rng, noise=0.05):
    sizes = np.asarray(sizes) * (1 + noise * rng.standard_normal(len(sizes)))
    return np.asarray(sizes) ** 2, np.asarray(rows, float)


def test_people_on_a_floor_seen_at_an_angle_are_ground():
    rng = np.random.default_rng(0)
    rows = rng.uniform(150, 560, 200)
    area, bottom = _blobs(rows, 0.12 * (rows + 90), rng)  # size ~ row - horizon
    choice = choose_plane(area, bottom, 576)
    assert choice.plane == "ground" and not choice.level_horizon
    assert "per 100 rows" in choice.message()


def test_fish_anywhere_in_a_tank_are_a_side_view():
    rng = np.random.default_rng(1)
    rows = rng.uniform(40, 700, 200)
    area, bottom = _blobs(rows, rng.uniform(30, 60, 200), rng)
    assert choose_plane(area, bottom, 720).plane == "image"


def test_a_walker_seen_from_the_side_stands_on_a_floor_line():
    rng = np.random.default_rng(2)
    rows = 400 + rng.normal(0, 2, 150)
    area, bottom = _blobs(rows, np.full(150, 80.0), rng)
    x = rng.uniform(50, 590, 150)  # walking across the picture
    choice = choose_plane(area, bottom, 480, centre_x=x, width=640)
    assert choice.plane == "ground" and choice.level_horizon


def test_a_creature_resting_in_one_place_is_no_floor_line():
    # Its lowest row barely moves because it does not move at all (the beetle of
    # `vsprite synth floor`, seen from above, rests for most of the clip).
    rng = np.random.default_rng(4)
    rows = np.r_[np.full(100, 170.0), rng.uniform(40, 220, 50)] + rng.normal(0, 1, 150)
    area, bottom = _blobs(rows, np.full(150, 30.0), rng)
    x = np.r_[np.full(100, 200.0), rng.uniform(20, 300, 50)]
    assert choose_plane(area, bottom, 240, centre_x=x, width=320).plane == "image"


def test_too_little_evidence_is_a_side_view():
    assert choose_plane(np.ones(3), np.arange(3.0), 100).plane == "image"
