"""Floor footage played back through the footage's own camera (issue 12).

A synthetic pinhole camera films upright boxes standing on a floor: a box whose
lowest row is ``v`` stands at depth ``z = h / (v - v_h)`` (the extractor's row
cue) and is ``T_opaque / (tile_scale z)`` pixels tall. Played back with
``camera_for`` at the default camera, each box must cover the pixels it covered
in the footage, with its feet on its row, at near, middle and far rows.
"""

from __future__ import annotations

import numpy as np
import pytest
from render_testkit import bundle_from_tiles

from vsprite.app import camera_for
from vsprite.render import Renderer, footage_camera
from vsprite.sim import World

FRAME = (320, 240)
CAMERA = {"focal_px": 277.0, "horizon_row": 40.0, "centre": [159.5, 119.5], "height": 60.0}
T = 32
TILE_SCALE = 1.0
BOX = (4, 4, 28, 30)  # x0, y0, x1, y1 (exclusive) of the opaque box in its tile


def _bundle(background=True):
    tile = np.zeros((T, T, 4), np.uint8)
    x0, y0, x1, y1 = BOX
    tile[y0:y1, x0:x1] = (255, 0, 0, 255)
    plate = np.zeros((FRAME[1], FRAME[0], 3), np.uint8)
    plate[..., 1] = 90  # green floor, so red pixels are the sprite's
    b = bundle_from_tiles(tile[None], tile_scale=TILE_SCALE,
                          background=plate if background else None)
    b.meta.update(plane="ground", frame_size=list(FRAME), camera=dict(CAMERA))
    return b


def _footage_box(u, v_bottom):
    """Where the footage shows a box whose feet are at pixel row ``v_bottom``
    (lower edge) and whose tile centre is at column ``u``: continuous pixel
    coordinates (x0, y0, x1, y1), and the world point it stands on."""
    z = CAMERA["height"] / (v_bottom - CAMERA["horizon_row"])
    px_per_tile_px = 1.0 / (TILE_SCALE * z)
    x0, y0, x1, y1 = BOX
    width = (x1 - x0) * px_per_tile_px
    height = (y1 - y0) * px_per_tile_px
    centre_x = u + 0.5 + ((x0 + x1) / 2 - T / 2) * px_per_tile_px
    box = (centre_x - width / 2, v_bottom + 0.5 - height, centre_x + width / 2, v_bottom + 0.5)
    X = (u - CAMERA["centre"][0]) * z
    world = np.array([X, 0.0, -CAMERA["focal_px"] * z])
    return np.array(box), world


def _red_box(img):
    mask = (img[..., 0] > 128) & (img[..., 1] < 80)
    ys, xs = np.nonzero(mask)
    assert len(xs), "nothing drawn"
    return np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], float)


def _iou(a, b):
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


@pytest.mark.parametrize("scale", [1, 2])  # viewport at the footage's size and twice it
def test_sprites_are_drawn_where_and_as_large_as_the_footage_showed_them(gl, scale):
    bundle = _bundle()
    size = (FRAME[0] * scale, FRAME[1] * scale)
    world = World(bundle)
    camera = camera_for(world, size)
    r = Renderer(gl, bundle, size=size, background="plate")
    assert r.anchor == "feet"
    for u, v in [(60.0, 230.0), (200.0, 150.0), (110.0, 90.0), (250.0, 70.0)]:  # near..far
        expected, point = _footage_box(u, v)
        r.render(camera, point[None].astype(np.float32), np.array([0]))
        got = _red_box(r.read_pixels()) / scale
        assert _iou(got, expected) >= 0.8, (u, v, got, expected)
        height_ratio = (got[3] - got[1]) / (expected[3] - expected[1])
        assert height_ratio == pytest.approx(1.0, abs=0.1), (u, v, got, expected)
        assert abs(got[3] - expected[3]) <= 2.0  # the feet on their row
    r.release()


def test_walking_towards_the_camera_grows_as_one_over_distance_feet_on_the_floor(gl):
    bundle = _bundle(background=False)
    size = (640, 480)
    camera = footage_camera(CAMERA, FRAME, size)
    r = Renderer(gl, bundle, size=size)
    heights, distances = [], []
    for distance in np.linspace(900.0, 250.0, 6):
        point = np.array([[20.0, 0.0, -distance]], np.float32)
        r.render(camera, point, np.array([0]))
        box = _red_box(r.read_pixels())
        floor_row = camera.project(point[0].astype(np.float64))[1]
        assert abs(box[3] - floor_row) <= 2.0, (distance, box, floor_row)
        heights.append(box[3] - box[1])
        distances.append(distance)
    heights, distances = np.array(heights), np.array(distances)
    # height x distance is constant: apparent size falls as 1 / distance.
    product = heights * distances
    assert product.std() / product.mean() < 0.05, product
    assert (np.diff(heights) > 0).all()  # bigger as it comes closer


def test_the_floor_tank_is_what_the_footage_camera_sees(gl):
    bundle = _bundle()
    world = World(bundle, seed=2)
    lo, hi = world.bounds
    camera = camera_for(world, FRAME)
    # The near edge of the floor is the picture's bottom edge.
    near = camera.project(np.array([0.0, 0.0, hi[2]]))
    assert near[1] == pytest.approx(FRAME[1], abs=1.0)
    # Sprites spawn on the floor, inside the picture.
    world.add(50)
    px = camera.project(world.position.astype(np.float64))
    assert (world.position[:, 1] == 0).all()
    assert ((px[:, 1] > CAMERA["horizon_row"]) & (px[:, 1] <= FRAME[1] + 1)).all()


def test_walkers_pass_behind_a_foreground_post_and_in_front_of_it(gl):
    from vsprite.render import occluders_from_mask

    bundle = _bundle()
    plate = bundle.background.copy()
    plate[60:180, 150:160] = (0, 0, 255)  # a blue post standing on the floor at row 179
    bundle.arrays()["background"][...] = plate
    mask = np.zeros(plate.shape[:2], np.uint8)
    mask[60:180, 150:160] = 255
    layers = occluders_from_mask(mask, plate, CAMERA)
    assert len(layers) == 1
    r = Renderer(gl, bundle, size=FRAME, background="plate", foreground=layers)
    camera = camera_for(World(bundle), FRAME)
    post_depth = CAMERA["height"] / (179.5 - CAMERA["horizon_row"])
    for depth, visible in [(post_depth * 1.4, False), (post_depth * 0.7, True)]:
        point = np.array([[(155 - CAMERA["centre"][0]) * depth, 0.0,
                           -CAMERA["focal_px"] * depth]], np.float32)
        r.render(camera, point, np.array([0]))
        img = r.read_pixels()
        col = img[:, 153]
        red = (col[:, 0] > 128) & (col[:, 2] < 80)
        blue = col[:, 2] > 128
        if visible:   # nearer than the post: drawn over it
            assert red.sum() > 10
        else:         # behind it: the post hides it, the rest of it still shows
            assert red.sum() == 0 and blue.sum() >= 100
            assert ((img[..., 0] > 128) & (img[..., 2] < 80)).sum() > 20
    r.release()


def test_floor_velocities_move_at_the_footage_speed_at_every_depth():
    # The extractor's floor velocity is d(X, F)/dframe with X = (u - cx) z and
    # F = focal z: through the footage camera a step of it moves the creature
    # as many pixels as it moved in the footage, near or far.
    camera = footage_camera(CAMERA, FRAME, FRAME)
    for v in (80.0, 150.0, 230.0):
        z = CAMERA["height"] / (v - CAMERA["horizon_row"])
        for du, dv in [(3.0, 0.0), (0.0, 1.5)]:
            u0 = 120.0
            z1 = CAMERA["height"] / (v + dv - CAMERA["horizon_row"])
            start = np.array([(u0 - CAMERA["centre"][0]) * z, 0.0, -CAMERA["focal_px"] * z])
            end = np.array([(u0 + du - CAMERA["centre"][0]) * z1, 0.0,
                            -CAMERA["focal_px"] * z1])
            moved = camera.project(end) - camera.project(start)
            np.testing.assert_allclose(moved, [du, dv], atol=1e-6)
