"""Opaque scene objects between the background and the sprites, read back from the framebuffer.

The scene object here is the engine's own :class:`vsprite.texture.TextureQuad`
(a flat-coloured video texture); the halo test of sprites over a quad is in
``tests/engine/texture/test_texture_quad.py``.
"""

import numpy as np
from render_testkit import BLUE, RED, box_tile, bundle_from_tiles

from vsprite.render import Camera, Renderer, Shadows
from vsprite.texture import TextureQuad, texture_from_arrays

W, H = 320, 240


def flat_quad(gl, colour, **kw):
    """A quad showing one colour (a two-frame texture of a 100 x 40 picture)."""
    frames = np.zeros((2, 40, 100, 3), np.uint8)
    frames[...] = colour
    texture = texture_from_arrays(
        {"fps": 10.0, "alpha": 0.9, "sigma": 1.0, "mode": "random"},
        {"frames": frames, "edge_offsets": np.array([0, 1, 2]),
         "edge_target": np.array([1, 0], np.int32), "edge_cost": np.zeros(2, np.float32),
         "value": np.zeros(2)})
    return TextureQuad(gl, texture, **kw)


def pixel(img, cam, point):
    x, y = np.round(cam.project(point)).astype(int)
    return img[y, x].astype(int)


def test_shadows_are_hidden_behind_scene_objects_and_never_cut_sprites(gl):
    """A green wall standing on the floor at z = -30; sprites and shadows around it."""
    ground = -40.0
    wall = flat_quad(gl, (0, 255, 0), center=(0, 0, -30), width=200)   # y from -40 to 40
    cam = Camera(position=(0, 80, 200), target=(0, 0, 0), size=(W, H))
    tiles = np.stack([box_tile(32, RED, (8, 8, 24, 24)), box_tile(32, BLUE, (0, 0, 32, 32))])
    r = Renderer(gl, bundle_from_tiles(tiles), size=(W, H), clear_color=(0.8, 0.8, 0.8),
                 shadows=Shadows(ground_y=ground, opacity=0.8))
    front, behind = [70, -20, 30], [60, -15, -60]
    # A red sprite whose shadow falls, on screen, on a blue sprite that reaches below
    # the floor further back: shadows write no depth, so the blue one is not cut.
    over, under = [-50, -20, 10], [-50, -45, -20]
    pos = np.array([front, behind, over, under], np.float32)
    r.render(cam, pos, np.array([0, 0, 0, 1]), scene=[wall])
    img = r.read_pixels()
    floor = (204, 204, 204)
    assert pixel(img, cam, [front[0], ground, front[2]]).max() < 120      # shadow in front
    assert tuple(pixel(img, cam, [0, ground, 60])) == floor                # bare floor
    np.testing.assert_array_equal(pixel(img, cam, behind), (0, 255, 0))    # sprite hidden
    # Its shadow, on the floor behind the wall, does not darken the wall.
    np.testing.assert_array_equal(pixel(img, cam, [behind[0], ground, behind[2]]), (0, 255, 0))
    np.testing.assert_array_equal(pixel(img, cam, front), (255, 0, 0))
    np.testing.assert_array_equal(pixel(img, cam, [over[0], ground, over[2]]), (0, 0, 255))
    np.testing.assert_array_equal(pixel(img, cam, [-50, -61, -20]), (0, 0, 255))
    wall.release()
    r.release()


def test_renderer_scene_and_per_frame_objects_draw_into_the_given_target(gl):
    r = Renderer(gl, bundle_from_tiles(box_tile(32, RED, (8, 8, 24, 24))[None]), size=None,
                 clear_color=(0, 0, 1))
    left = flat_quad(gl, (0, 255, 0), center=(-50, 0, 0), width=90)       # y from -18 to 18
    right = flat_quad(gl, (255, 255, 0), center=(50, 0, 0), width=90)
    r.scene.append(left)
    cam = Camera(position=(0, 0, 200), size=(200, 150))
    other = gl.simple_framebuffer((200, 150))
    r.render(cam, np.array([[-50, 0, 10]], np.float32), np.array([0]), target=other,
             scene=[right])
    img = r.read_pixels(other)
    assert img.shape == (150, 200, 3)
    np.testing.assert_array_equal(pixel(img, cam, [-50, 0, 10]), (255, 0, 0))   # sprite
    np.testing.assert_array_equal(pixel(img, cam, [-50, 14, 0]), (0, 255, 0))   # kept object
    np.testing.assert_array_equal(pixel(img, cam, [50, 0, 0]), (255, 255, 0))   # this frame's
    np.testing.assert_array_equal(pixel(img, cam, [0, 60, 0]), (0, 0, 255))     # background
    # Without the per-frame object, only the kept one is drawn.
    r.render(cam, np.zeros((0, 3), np.float32), np.zeros(0, np.int32), target=other)
    img = r.read_pixels(other)
    np.testing.assert_array_equal(pixel(img, cam, [50, 0, 0]), (0, 0, 255))
    np.testing.assert_array_equal(pixel(img, cam, [-50, 0, 0]), (0, 255, 0))
    other.release()
    left.release()
    right.release()
    r.release()
