"""The demo tank behind `vsprite play/render`: framing, pointer, controllers, schools."""

import numpy as np
import pytest

import vsprite
from vsprite.app import Player, camera_for, school_scale, school_settings


@pytest.fixture(scope="module")
def fish():
    return vsprite.load_bundle()


def test_the_plate_camera_lines_world_units_up_with_plate_pixels(fish):
    h, w = fish.background.shape[:2]
    world = vsprite.World(fish)
    camera = camera_for(world, size=(w * 2, h * 2))
    # A point on the front face lands where that plate pixel is drawn (cover fit, x2).
    for x, y in [(0, 0), (-w / 2, h / 2), (w / 4, -h / 3)]:
        px, py = camera.project(np.array([[x, y, 0.0]]))[0]
        assert px == pytest.approx(2 * (x + w / 2), abs=0.5)
        assert py == pytest.approx(2 * (h / 2 - y), abs=0.5)
    # The back of the tank is farther away: smaller, but still entirely in view.
    lo, hi = world.bounds
    corners = np.array([[lo[0], lo[1], lo[2]], [hi[0], hi[1], lo[2]]])
    (x0, y0), (x1, y1) = camera.project(corners)
    assert 0 < x0 < x1 < 2 * w and 0 < y1 < y0 < 2 * h


def test_pointer_round_trips_through_the_camera(fish):
    player = Player(fish, control="mouse", size=(640, 480))
    target = np.array([40.0, -30.0, float(player.world.position[0, 2])])
    px, py = player.camera.project(target[None])[0]
    assert np.allclose(player.pointer_to_world(px, py), target, atol=1e-3)


def test_c_cycles_every_controller(fish):
    player = Player(fish, control="mouse")
    seen = [player.cycle_control() for _ in range(3)]
    assert seen == ["keyboard", "flock", "mouse"]
    assert (player.world.controller == int(vsprite.Controller.MOUSE)).all()


def test_scripted_mouse_pointer_stays_in_the_tank_and_the_fish_follows_it(fish):
    player = Player(fish, control="mouse", seed=2)
    lo, hi = (np.asarray(b) for b in player.world.bounds)
    steps = int(4 * fish.fps) - 1  # one pointer spot lasts 4 s
    for slot in range(3):
        start = None
        for i in range(steps):
            player.apply_scripted_input(slot * 4 + i / fish.fps)
            if start is None:
                start = np.linalg.norm(player.world.position[0, :2] - player._pointer[:2])
            player.world.step()
        pointer = player._pointer
        assert (pointer >= lo).all() and (pointer <= hi).all()
        assert pointer[2] == pytest.approx(player.world.position[0, 2])  # the fish's plane
        end = np.linalg.norm(player.world.position[0, :2] - pointer[:2])
        # Arrived (idling within a body length), or at least well on the way.
        speed = player.world.typical_speed
        assert end < player.world.body_size or end < start - 0.3 * speed * steps


def test_a_big_school_is_scaled_down_and_swims_as_one(fish):
    world = vsprite.World(fish, seed=0)
    small = school_scale(world, 200)
    assert school_scale(world, 1) == 1.0 and small < 0.5
    world.add(200, controller="flock", scale=small)
    world.set_flocking(school_settings(world.body_size * small))
    world.step(150)
    heading = world.heading / np.linalg.norm(world.heading, axis=1, keepdims=True)
    assert np.linalg.norm(heading.mean(axis=0)) > 0.8  # aligned: one school


def test_headless_frames_show_the_fish_over_the_plate(fish):
    ctx = vsprite.create_headless_context()
    try:
        player = Player(fish, control="keyboard", size=(240, 180))
        frames = list(player.frames(ctx, 3))
    finally:
        ctx.release()
    assert len(frames) == 3 and frames[0].shape == (180, 240, 3)
    plate = np.asarray(__import__("PIL.Image", fromlist=["Image"]).fromarray(fish.background)
                       .resize((240, 180)), np.int16)
    changed = np.abs(frames[-1].astype(np.int16) - plate).sum(axis=2) > 60
    changed[:30] = False  # the readout
    assert 50 < changed.sum() < 0.3 * changed.size  # one fish, not a smear
