"""Background, foreground, shadow and text layers, read back from the framebuffer."""

import numpy as np
import pytest
from render_testkit import GREEN, RED, box_tile, bundle_from_tiles

from vsprite.errors import VspriteError
from vsprite.render import Camera, ImageLayer, Renderer, Shadows, premultiply

W, H = 320, 240
NONE = (np.zeros((0, 3), np.float32), np.zeros(0, np.int32))


def red_bundle(**kw):
    return bundle_from_tiles(box_tile(32, RED, (8, 8, 24, 24))[None], **kw)


def test_bundle_plate_is_the_background(gl):
    plate = np.zeros((120, 160, 3), np.uint8)
    plate[:60] = (10, 200, 30)  # top half green-ish, bottom half dark red
    plate[60:] = (90, 0, 0)
    r = Renderer(gl, red_bundle(background=plate), size=(W, H), background="plate")
    r.render(Camera(size=(W, H)), *NONE)
    img = r.read_pixels()
    np.testing.assert_array_equal(img[5, 5], (10, 200, 30))
    np.testing.assert_array_equal(img[H - 5, W - 5], (90, 0, 0))
    r.release()
    with pytest.raises(VspriteError, match="no background plate"):
        Renderer(gl, red_bundle(), size=(W, H), background="plate")


def test_background_cover_keeps_the_image_aspect(gl):
    # A 2:1 image (left half black, right half white) over a 4:3 viewport: "cover"
    # crops its sides, so the black/white edge stays in the middle and the image is
    # not squeezed: the image's outer quarter columns fall outside the view.
    image = np.zeros((100, 200, 3), np.uint8)
    image[:, 100:] = 255
    image[:, :20] = (0, 0, 255)  # leftmost tenth: cropped away by "cover"
    r = Renderer(gl, red_bundle(), size=(W, H), background=ImageLayer(image, fit="cover"))
    r.render(Camera(size=(W, H)), *NONE)
    img = r.read_pixels()
    assert img[H // 2, W // 2 - 3].max() < 10 and img[H // 2, W // 2 + 3].min() > 245
    assert img[:, :3, 2].max() < 10  # no blue: it was cropped
    r.release()


def test_world_foreground_hides_sprites_behind_it_only(gl):
    plant = np.zeros((8, 8, 4), np.uint8)
    plant[...] = (0, 255, 0, 255)  # straight alpha, opaque
    fg = ImageLayer(plant, rect=(-100, -100, 0, 100), z=10.0)  # covers x < 0 at z = 10
    r = Renderer(gl, red_bundle(), size=(W, H), foreground=fg)
    cam = Camera(position=(0, 0, 200), target=(0, 0, 0), size=(W, H))
    behind, front = np.array([-30, 0, 0.0]), np.array([-30, 30, 40.0])
    r.render(cam, np.array([behind, front], np.float32), np.array([0, 0]))
    img = r.read_pixels()
    bx, by = np.round(cam.project(behind)).astype(int)
    fx, fy = np.round(cam.project(front)).astype(int)
    np.testing.assert_array_equal(img[by, bx], [0, 255, 0])  # hidden by the plant
    np.testing.assert_array_equal(img[fy, fx], [255, 0, 0])  # in front of it
    # Right of x = 0 there is no plant: the background colour (black) shows.
    assert img[H // 2, W - 10].max() == 0
    r.release()


def test_screen_foreground_uses_straight_alpha(gl):
    overlay = np.zeros((H, W, 4), np.uint8)
    overlay[:, : W // 2] = (0, 0, 255, 128)  # half-transparent blue on the left half
    r = Renderer(gl, red_bundle(), size=(W, H), foreground=overlay, clear_color=(1, 1, 1))
    r.render(Camera(size=(W, H)), *NONE)
    img = r.read_pixels().astype(int)
    np.testing.assert_allclose(img[H // 2, 10], [127, 127, 255], atol=2)
    np.testing.assert_array_equal(img[H // 2, W - 10], [255, 255, 255])
    r.release()


def test_premultiply_rounds_and_keeps_alpha():
    px = np.array([[[255, 128, 0, 128], [10, 20, 30, 0], [200, 100, 50, 255]]], np.uint8)
    out = premultiply(px)
    np.testing.assert_array_equal(out, [[[128, 64, 0, 128], [0, 0, 0, 0], [200, 100, 50, 255]]])


def test_shadows_darken_the_floor_under_each_sprite(gl):
    cam = Camera(position=(0, 80, 200), target=(0, 0, 0), size=(W, H))
    ground = -40.0
    pos = np.array([[-50, 0, 0], [60, -15, -20]], np.float32)
    imgs = {}
    for shadows in (None, Shadows(ground_y=ground, opacity=0.8)):
        r = Renderer(gl, red_bundle(), size=(W, H), clear_color=(0.8, 0.8, 0.8),
                     shadows=shadows)
        r.render(cam, pos, np.array([0, 0]))
        imgs[shadows is None] = r.read_pixels().astype(int)
        r.release()
    plain, shaded = imgs[True], imgs[False]
    for x, _, z in pos:
        sx, sy = np.round(cam.project([x, ground, z])).astype(int)
        assert shaded[sy, sx].sum() < plain[sy, sx].sum() - 150  # dark under the sprite
    # Far from any sprite, the floor is untouched; the sprites themselves are unchanged.
    np.testing.assert_array_equal(shaded[5, 5], plain[5, 5])
    for p in pos:
        x, y = np.round(cam.project(p)).astype(int)
        np.testing.assert_array_equal(shaded[y, x], plain[y, x])


def test_text_overlay_draws_in_the_top_left_corner(gl):
    r = Renderer(gl, red_bundle(), size=(W, H))
    r.render(Camera(size=(W, H)), *NONE, text="fps 60.0\n200 sprites")
    img = r.read_pixels()
    corner = img[:50, :120]
    assert (corner.min(axis=2) > 200).sum() > 50  # white glyph pixels
    assert img[60:, :].max() == 0 and img[:, 160:].max() == 0  # nowhere else
    r.render(Camera(size=(W, H)), *NONE)  # no text: no overlay
    assert r.read_pixels().max() == 0
    r.release()


def test_render_into_another_framebuffer_and_resize(gl):
    r = Renderer(gl, red_bundle(), size=(W, H))
    r.resize((200, 100))
    cam = Camera(position=(0, 0, 100), size=(200, 100))
    r.render(cam, np.zeros((1, 3), np.float32), np.array([0]))
    img = r.read_pixels()
    assert img.shape == (100, 200, 3) and tuple(img[50, 100]) == (255, 0, 0)
    other = gl.simple_framebuffer((64, 48))
    cam2 = Camera(position=(0, 0, 100), size=(64, 48))
    r.render(cam2, np.zeros((1, 3), np.float32), np.array([0]), target=other)
    out = r.read_pixels(other)
    assert out.shape == (48, 64, 3) and tuple(out[24, 32]) == (255, 0, 0)
    other.release()
    r.release()


def test_two_sprite_kinds_share_one_frame(gl):
    tiles = np.stack([box_tile(32, RED, (8, 8, 24, 24)), box_tile(32, GREEN, (8, 8, 24, 24))])
    r = Renderer(gl, bundle_from_tiles(tiles), size=(W, H))
    cam = Camera(position=(0, 0, 100), size=(W, H))
    pos = np.array([[-30, 0, 0], [30, 0, 0]], np.float32)
    r.render(cam, pos, np.array([1, 0]))
    img = r.read_pixels()
    (lx, ly), (rx, ry) = np.round(cam.project(pos)).astype(int)
    assert tuple(img[ly, lx]) == (0, 255, 0) and tuple(img[ry, rx]) == (255, 0, 0)
    r.release()
