"""A video texture on a quad in the 3D scene, headless: pixels read back from the framebuffer."""

import numpy as np
import pytest
from texture_testkit import make_texture

from vsprite.bundle import BUNDLE_SCHEMA, Bundle, validate
from vsprite.errors import VspriteError
from vsprite.render import Camera, Renderer, read_framebuffer
from vsprite.texture import TexturePlayer, TextureQuad

W, H = 320, 240
COLOURS = {"top-left": (255, 0, 0), "top-right": (0, 255, 0), "bottom-left": (0, 0, 255),
           "bottom-right": (255, 255, 255)}


def quadrant_frames(n=3, size=(64, 48)):
    """Frames with four coloured quadrants (row 0 at the top)."""
    w, h = size
    f = np.zeros((n, h, w, 3), np.uint8)
    f[:, : h // 2, : w // 2] = COLOURS["top-left"]
    f[:, : h // 2, w // 2:] = COLOURS["top-right"]
    f[:, h // 2:, : w // 2] = COLOURS["bottom-left"]
    f[:, h // 2:, w // 2:] = COLOURS["bottom-right"]
    return f


def framebuffer(gl):
    fbo = gl.simple_framebuffer((W, H))
    fbo.use()
    fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
    return fbo


@pytest.mark.parametrize("center, right", [((0, 0, 0), (1, 0, 0)),
                                           ((30, -10, -40), (1, 0, 0)),
                                           ((-20, 15, 10), (0.8, 0, -0.6))])
def test_quad_shows_the_frame_where_it_projects(gl, center, right):
    tex = make_texture(3, frames=quadrant_frames())
    quad = TextureQuad(gl, tex, center=center, width=80, right=right)
    assert quad.height == pytest.approx(60)
    cam = Camera(position=(0, 0, 220), target=(0, 0, 0), fov_y=45, size=(W, H))
    fbo = framebuffer(gl)
    quad.draw(cam, fbo)
    img = read_framebuffer(fbo)
    c = np.asarray(center, float)
    r, u = quad.right, quad.up
    for name, (sx, sy) in {"top-left": (-1, 1), "top-right": (1, 1), "bottom-left": (-1, -1),
                           "bottom-right": (1, -1)}.items():
        point = c + sx * 20 * r + sy * 15 * u  # the middle of each quadrant
        px, py = cam.project(point)
        np.testing.assert_array_equal(img[int(py), int(px)], COLOURS[name], err_msg=name)
    # Outside the projected quad: the clear colour; inside: nothing black.
    corners = cam.project(quad.corners())
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    np.testing.assert_array_equal(img[int(lo[1]) - 3, int(lo[0]) - 3], (0, 0, 0))
    np.testing.assert_array_equal(img[min(H - 1, int(hi[1]) + 3), min(W - 1, int(hi[0]) + 3)],
                                  (0, 0, 0))
    drawn = img.any(axis=2)
    area = drawn.sum()
    x0, y0 = corners[:, 0], corners[:, 1]
    # Shoelace area of the projected quad (corners BL, BR, TR, TL in order).
    order = [0, 1, 3, 2]
    poly = (x0[order] * np.roll(y0[order], -1) - np.roll(x0[order], -1) * y0[order]).sum() / 2
    assert area == pytest.approx(abs(poly), rel=0.03)
    quad.release()


def test_quad_follows_the_player_frame_by_frame(gl):
    tex = make_texture(10, mode="loop", loop=[7, 8, 9, 3, 4], loop_cost=[0, 0, 0.5, 0, 0.5])
    player = TexturePlayer(tex)
    quad = TextureQuad(gl, tex, center=(0, 0, 0), width=100)
    cam = Camera(position=(0, 0, 150), size=(W, H))
    seen = []
    for _ in range(7):
        quad.show(player)
        fbo = framebuffer(gl)
        quad.draw(cam, fbo)
        seen.append(int(read_framebuffer(fbo)[H // 2, W // 2, 0]))
        player.advance(1.0 / tex.fps)
    assert seen == [70, 80, 90, 30, 40, 70, 80]  # red = 10 * frame number


def sprite_bundle(colour=(255, 0, 255, 255), t=32, tile=None, bounds=(4, 4, 28, 28)):
    """One sprite: an opaque square of ``colour`` (or the given premultiplied ``tile``)."""
    if tile is None:
        tile = np.zeros((1, t, t, 4), np.uint8)
        tile[0, 4:28, 4:28] = colour
    arrays = {
        "tiles": tile, "tile_bounds": np.array([bounds], np.uint16),
        "velocity": np.zeros((1, 2), np.float32), "depth": np.ones(1, np.float32),
        "scale": np.ones(1, np.float32), "run": np.zeros(1, np.int32),
        "frame": np.zeros(1, np.int32), "mirrored": np.zeros(1, np.uint8),
        "source_index": np.zeros(1, np.int32), "edge_offsets": np.array([0, 1], np.int64),
        "edge_target": np.zeros(1, np.int32), "edge_cost": np.zeros(1, np.float32),
        "directions": np.zeros(1, np.float32), "direction_cost": np.zeros((1, 1), np.float32),
        "value_direction": np.zeros((1, 2, 1), np.float32),
        "value_free": np.zeros(1, np.float32)}
    meta = {"fps": 25.0, "tile": t, "tile_scale": 1.0, "alpha": 0.9, "sigma": 1.0,
            "blend_frames": 1}
    validate("<test>", meta, arrays, BUNDLE_SCHEMA)
    return Bundle(meta, arrays)


def test_quad_and_sprites_hide_each_other_by_depth(gl):
    """A fire in the fireplace: the quad at z = 0, one sprite in front, one behind."""
    tex = make_texture(2, frames=quadrant_frames(2))
    renderer = Renderer(gl, sprite_bundle(), size=(W, H))
    quad = TextureQuad(gl, tex, center=(0, 0, 0), width=120)
    cam = Camera(position=(0, 0, 250), size=(W, H))
    front, behind = (-30, 20, 40), (30, -20, -40)  # over the red and the white quadrant
    renderer.render(cam, np.array([front, behind], np.float32), np.array([0, 0]),
                    scene=[quad])
    img = renderer.read_pixels()
    magenta = (255, 0, 255)
    px, py = cam.project(front)
    np.testing.assert_array_equal(img[int(py), int(px)], magenta)            # in front: seen
    px, py = cam.project(behind)
    np.testing.assert_array_equal(img[int(py), int(px)], COLOURS["bottom-right"])  # hidden
    # Away from the sprites the quad shows its picture.
    px, py = cam.project((-45, -35, 0))
    np.testing.assert_array_equal(img[int(py), int(px)], COLOURS["bottom-left"])
    # With the quad moved back, the second sprite comes out in front of it; the
    # renderer's own scene list works as the per-frame argument does.
    quad.center = np.array([0.0, 0.0, -80.0])
    renderer.scene.append(quad)
    renderer.render(cam, np.array([front, behind], np.float32), np.array([0, 0]))
    img = renderer.read_pixels()
    px, py = cam.project(behind)
    np.testing.assert_array_equal(img[int(py), int(px)], magenta)
    quad.release()
    renderer.release()


def soft_sprite_bundle(t=32):
    """A red square with a two-texel rim at half alpha (premultiplied), 6..26 of 32."""
    tile = np.zeros((1, t, t, 4), np.uint8)
    tile[0, 6:26, 6:26] = (128, 0, 0, 128)
    tile[0, 8:24, 8:24] = (255, 0, 0, 255)
    return sprite_bundle(tile=tile, bounds=(6, 6, 26, 26))


def test_sprite_rims_blend_over_the_quad_not_the_background(gl):
    """No halo: a soft sprite in front of the quad blends over the picture; one behind is hidden.

    Blue clear colour, a green picture filling the view, a red sprite with a
    half-transparent rim. One tile texel spans about 5 screen pixels here, so the
    middle of the rim samples exactly the rim's texels.
    """
    green = np.zeros((2, 48, 64, 3), np.uint8)
    green[..., 1] = 255
    quad = TextureQuad(gl, make_texture(2, frames=green), center=(0, 0, 0), width=120)
    renderer = Renderer(gl, soft_sprite_bundle(), size=(W, H), clear_color=(0, 0, 1))
    cam = Camera(position=(0, 0, 80), size=(W, H))
    front, behind = np.array([0.0, 0.0, 20.0]), np.array([-30.0, 15.0, -20.0])
    positions = np.array([front, behind], np.float32)
    rim = np.round(cam.project(front + [-9.0, 0.0, 0.0])).astype(int)   # texel column 7
    core = np.round(cam.project(front)).astype(int)
    hidden = np.round(cam.project(behind)).astype(int)
    assert cam.pixels_per_unit(60.0) > 5

    renderer.render(cam, positions, np.array([0, 0]), scene=[quad])
    img = renderer.read_pixels().astype(int)
    np.testing.assert_array_equal(img[core[1], core[0]], (255, 0, 0))
    np.testing.assert_allclose(img[rim[1], rim[0]], (128, 127, 0), atol=3)  # red over green
    np.testing.assert_array_equal(img[hidden[1], hidden[0]], (0, 255, 0))   # behind: hidden
    assert img[..., 2].max() <= 2          # the blue background shows nowhere, not even a rim

    # Drawn after render(), as before, the rim had been blended over the background.
    fbo = renderer.render(cam, positions, np.array([0, 0]))
    quad.draw(cam, fbo)
    halo = renderer.read_pixels().astype(int)
    assert halo[rim[1], rim[0], 2] > 100
    np.testing.assert_array_equal(halo[hidden[1], hidden[0]], (0, 255, 0))
    quad.release()
    renderer.release()


def test_bad_quads_are_refused(gl):
    tex = make_texture(2, frames=quadrant_frames(2))
    with pytest.raises(VspriteError, match="right"):
        TextureQuad(gl, tex, right=(0, 0, 0))
    with pytest.raises(VspriteError, match="not parallel"):
        TextureQuad(gl, tex, right=(0, 1, 0), up=(0, 2, 0))
    quad = TextureQuad(gl, tex)
    with pytest.raises(VspriteError, match="expected a"):
        quad.update(np.zeros((5, 5, 3), np.uint8))
    quad.release()
