"""Camera maths against hand-computed truth (no GL needed)."""

import math

import numpy as np
import pytest

from vsprite.render import Camera, frame_box


def test_default_camera_looks_down_minus_z_and_projects_target_to_centre():
    cam = Camera(position=(0, 0, 10), target=(0, 0, 0), size=(640, 480))
    np.testing.assert_allclose(cam.forward, [0, 0, -1])
    np.testing.assert_allclose(cam.project([0, 0, 0]), [320, 240])
    # x right and y up in the world are right and up (smaller row) on screen.
    right, up = cam.project(np.array([[1.0, 0, 0], [0, 1.0, 0]]))
    assert right[0] > 320 and right[1] == pytest.approx(240)
    assert up[1] < 240 and up[0] == pytest.approx(320)


def test_projection_scale_follows_pinhole_model():
    cam = Camera(position=(0, 0, 0), target=(0, 0, -1), fov_y=60, size=(800, 600))
    focal = 300 / math.tan(math.radians(30))
    for depth in (5.0, 10.0, 40.0):
        px = cam.project([2.0, 1.0, -depth])
        np.testing.assert_allclose(px, [400 + focal * 2 / depth, 300 - focal * 1 / depth])
        assert cam.pixels_per_unit(depth) == pytest.approx(focal / depth)
    assert np.isnan(cam.project([0, 0, 5.0])).all()  # behind the eye


def test_unproject_to_plane_inverts_project_from_an_oblique_camera():
    cam = Camera(position=(30, 40, 120), target=(-5, 2, -10), fov_y=35, size=(1280, 720))
    rng = np.random.default_rng(0)
    pts = rng.uniform(-50, 50, (20, 3))
    pts[:, 2] = -7.5
    px = cam.project(pts)
    back = cam.unproject_to_plane(px[:, 0], px[:, 1], plane_z=-7.5)
    np.testing.assert_allclose(back, pts, atol=1e-8)
    one = cam.unproject_to_plane(640, 360, plane_z=-7.5)
    assert one.shape == (3,)


def test_unproject_is_nan_when_the_plane_is_behind_or_parallel():
    cam = Camera(position=(0, 0, 10), target=(0, 0, 0))
    assert np.isnan(cam.unproject_to_plane(640, 360, plane_z=20.0)).all()
    side = Camera(position=(0, 0, 0), target=(1, 0, 0))  # looks along +x: parallel to z planes
    assert np.isnan(side.unproject_to_plane(640, 360, plane_z=0.0)).all()


@pytest.mark.parametrize("direction", [(0, 0, 1), (0, 0.4, 1), (0.3, 0.2, 1)])
def test_frame_box_fits_every_corner_and_is_tight(direction):
    lo, hi = np.array([-320.0, -180.0, -100.0]), np.array([320.0, 180.0, 100.0])
    cam = frame_box(lo, hi, size=(1280, 720), fov_y=40, direction=direction, margin=1.0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    px = cam.project(corners)
    assert np.all(px >= -1e-6)
    assert np.all(px[:, 0] <= 1280 + 1e-6) and np.all(px[:, 1] <= 720 + 1e-6)
    # Tight: some corner touches the border of the view.
    slack = np.minimum(np.minimum(px[:, 0], 1280 - px[:, 0]), np.minimum(px[:, 1], 720 - px[:, 1]))
    assert slack.min() < 1e-6 * 1280 + 1e-3
    depth = cam.view_depth(corners)
    assert cam.near < depth.min() and depth.max() < cam.far


def test_orbit_and_zoom_keep_the_target_and_move_the_eye():
    cam = Camera(position=(0, 0, 100), target=(0, 0, 0))
    cam.orbit(yaw=90)
    np.testing.assert_allclose(cam.position, [100, 0, 0], atol=1e-9)
    cam.orbit(pitch=30)
    np.testing.assert_allclose(np.linalg.norm(cam.position), 100)
    assert cam.position[1] == pytest.approx(50)
    cam.zoom(0.5)
    np.testing.assert_allclose(np.linalg.norm(cam.position), 50)
    cam.move((1, 2, 3))
    np.testing.assert_allclose(cam.target, [1, 2, 3])


def test_straight_down_view_keeps_x_right_and_the_far_side_up():
    cam = Camera(position=(0, 100, 0), target=(0, 0, 0), size=(100, 100))
    east, far = cam.project(np.array([[10.0, 0, 0], [0, 0, -10.0]]))
    assert east[0] > 50 and east[1] == pytest.approx(50)
    assert far[1] < 50 and far[0] == pytest.approx(50)
