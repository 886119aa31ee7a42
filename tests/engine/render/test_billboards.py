"""Rendered pixels, read back from a headless framebuffer, against the camera's maths."""

import numpy as np
import pytest
from render_testkit import BLUE, GREEN, RED, box_tile, bundle_from_tiles

from vsprite.render import Camera, Renderer

W, H = 320, 240


def centroid(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    assert len(xs), "nothing drawn"
    return np.array([xs.mean() + 0.5, ys.mean() + 0.5])  # pixel centres


def red_mask(img):
    return (img[..., 0] > 128) & (img[..., 1] < 100) & (img[..., 2] < 100)


@pytest.fixture(scope="module")
def squares(gl):
    """Tile 0: red 16x16 square, tile 1: green, tile 2: blue, in transparent 32x32 tiles."""
    tiles = np.stack([box_tile(32, c, (8, 8, 24, 24)) for c in (RED, GREEN, BLUE)])
    r = Renderer(gl, bundle_from_tiles(tiles, tile_scale=1.0), size=(W, H))
    yield r
    r.release()


def test_sprite_appears_at_its_projected_pixel_position(squares):
    cam = Camera(position=(10, 20, 150), target=(0, 0, -20), fov_y=45, size=(W, H))
    for pos in [(0, 0, 0), (-40, 25, -30), (35, -30, 20), (60, 10, -90)]:
        squares.render(cam, np.array([pos], np.float32), np.array([0]))
        img = squares.read_pixels()
        assert img.shape == (H, W, 3) and img.dtype == np.uint8
        np.testing.assert_allclose(centroid(red_mask(img)), cam.project(pos), atol=0.75)


def test_read_pixels_puts_the_top_row_first(squares):
    cam = Camera(position=(0, 0, 150), target=(0, 0, 0), size=(W, H))
    squares.render(cam, np.array([[0, 30, 0]], np.float32), np.array([0]))
    cy = centroid(red_mask(squares.read_pixels()))[1]
    assert cy < H / 2 - 20  # world +y is up on screen, i.e. near row 0


def column_height(img, channel=0) -> float:
    """Sub-pixel height of the drawn square: coverage summed down its centre column."""
    mask = img[..., channel] > 128
    xs = np.nonzero(mask.any(axis=0))[0]
    col = img[:, (xs.min() + xs.max()) // 2, channel].astype(float) / 255.0
    return col.sum()


@pytest.mark.parametrize("near_depth", [60.0, 110.0])
def test_apparent_height_halves_when_depth_doubles(squares, near_depth):
    cam = Camera(position=(0, 0, 0), target=(0, 0, -1), fov_y=40, size=(W, H))
    heights = []
    for depth in (near_depth, 2 * near_depth):
        squares.render(cam, np.array([[5, -3, -depth]], np.float32), np.array([0]))
        heights.append(column_height(squares.read_pixels()))
    expected = 16 * cam.pixels_per_unit(near_depth)  # the opaque square is 16 units tall
    assert heights[0] == pytest.approx(expected, rel=0.01)
    assert heights[0] / heights[1] == pytest.approx(2.0, rel=0.01)


def test_per_instance_scale_multiplies_the_world_size(squares):
    cam = Camera(position=(0, 0, 0), target=(0, 0, -1), fov_y=40, size=(W, H))
    pos = np.array([[0, 0, -150]], np.float32)
    squares.render(cam, pos, np.array([0]))
    h1 = column_height(squares.read_pixels())
    squares.render(cam, pos, np.array([0]), scale=np.array([2.0]))
    h2 = column_height(squares.read_pixels())
    assert h2 / h1 == pytest.approx(2.0, rel=0.01)


@pytest.mark.parametrize("order", [(0, 1), (1, 0)])
@pytest.mark.parametrize("max_layers", [None, 1])
def test_nearer_sprite_occludes_farther_regardless_of_draw_order(gl, order, max_layers):
    # max_layers=1 puts each tile on its own texture page; pages are drawn in page
    # order, so with order (1, 0) the far sprite is drawn after the near one and only
    # the depth buffer keeps it behind.
    tiles = np.stack([box_tile(32, c, (4, 4, 28, 28)) for c in (RED, GREEN)])
    r = Renderer(gl, bundle_from_tiles(tiles), size=(W, H), max_layers=max_layers)
    cam = Camera(position=(0, 0, 100), target=(0, 0, 0), size=(W, H))
    near, far = np.array([0, 0, 0.0]), np.array([8, 0, -30.0])
    # Tile ids: the near sprite uses tile order[0], colours follow the tiles.
    near_tile, far_tile = order
    positions = np.array([far, near], np.float32)  # given far first, then near
    ids = np.array([far_tile, near_tile])
    r.render(cam, positions, ids)
    img = r.read_pixels()
    x, y = np.round(cam.project(near)).astype(int)
    near_colour = [255, 0, 0] if near_tile == 0 else [0, 255, 0]
    far_colour = [0, 255, 0] if near_tile == 0 else [255, 0, 0]
    np.testing.assert_array_equal(img[y, x], near_colour)
    # The far sprite peeks out on the right, where the near one does not reach.
    fx = int(cam.project(far + [11, 0, 0])[0])
    np.testing.assert_array_equal(img[y, fx], far_colour)
    # And in the reversed input order the picture is the same.
    r.render(cam, positions[::-1].copy(), ids[::-1].copy())
    np.testing.assert_array_equal(r.read_pixels(), img)
    r.release()


def test_transparent_tile_pixels_show_the_background(gl):
    rng = np.random.default_rng(1)
    background = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    ring = box_tile(48, (255, 255, 0, 255), (4, 4, 44, 44))
    ring[16:32, 16:32] = 0  # a transparent hole in the middle
    for crop in (True, False):
        r = Renderer(gl, bundle_from_tiles(ring[None]), size=(W, H), background=background,
                     crop=crop)
        cam = Camera(position=(0, 0, 60), target=(0, 0, 0), size=(W, H))
        r.render(cam, np.zeros((0, 3), np.float32), np.zeros(0, np.int32))
        empty = r.read_pixels()
        np.testing.assert_array_equal(empty, background)  # same size: drawn 1:1
        r.render(cam, np.zeros((1, 3), np.float32), np.array([0]))
        img = r.read_pixels()
        cx, cy = cam.project([0, 0, 0])
        ppu = cam.pixels_per_unit(60)
        hole = (slice(int(cy - 6 * ppu), int(cy + 6 * ppu)), slice(int(cx - 6 * ppu),
                                                                   int(cx + 6 * ppu)))
        np.testing.assert_array_equal(img[hole], background[hole])
        # Outside the tile too; inside the opaque ring it is yellow.
        np.testing.assert_array_equal(img[:20, :20], background[:20, :20])
        ring_px = img[int(cy), int(cx + 13 * ppu)]
        np.testing.assert_array_equal(ring_px, [255, 255, 0])
        r.release()


def test_mirrored_sprites_are_mirrored(gl):
    # Red left half, green right half, opaque only left of the tile centre for the
    # bottom stripe: cropping to off-centre bounds must mirror about the centre too.
    tile = np.zeros((32, 32, 4), np.uint8)
    tile[4:20, 6:16] = RED
    tile[4:20, 16:26] = GREEN
    tile[20:28, 2:10] = BLUE
    r = Renderer(gl, bundle_from_tiles(tile[None]), size=(W, H))
    cam = Camera(position=(0, 0, 80), target=(0, 0, 0), size=(W, H))
    pos = np.array([[0, 0, 0]], np.float32)
    r.render(cam, pos, np.array([0]), mirror=np.array([0]))
    plain = r.read_pixels()
    r.render(cam, pos, np.array([0]), mirror=np.array([1]))
    mirrored = r.read_pixels()
    cx = W // 2
    # Mirroring about the sprite's centre (the viewport's centre column here).
    np.testing.assert_array_equal(mirrored[:, cx - 100:cx], plain[:, cx:cx + 100][:, ::-1])
    ppu = cam.pixels_per_unit(80)
    y = int(H / 2 - 4 * ppu)  # a row through the red / green halves
    left, right = int(cx - 5 * ppu), int(cx + 5 * ppu)
    np.testing.assert_array_equal(plain[y, left], [255, 0, 0])
    np.testing.assert_array_equal(mirrored[y, left], [0, 255, 0])
    np.testing.assert_array_equal(mirrored[y, right], [255, 0, 0])
    yb = int(H / 2 + 8 * ppu)  # the blue stripe, left of centre, moves right
    assert plain[yb, int(cx - 10 * ppu), 2] == 255 and mirrored[yb, int(cx + 10 * ppu), 2] == 255
    assert mirrored[yb, int(cx - 10 * ppu), 2] == 0
    r.release()


def test_premultiplied_alpha_blends_over_the_background(gl):
    half_red = np.zeros((16, 16, 4), np.uint8)
    half_red[...] = (128, 0, 0, 128)  # premultiplied: 50 % red
    r = Renderer(gl, bundle_from_tiles(half_red[None]), size=(W, H), clear_color=(1, 1, 1))
    cam = Camera(position=(0, 0, 30), target=(0, 0, 0), size=(W, H))
    r.render(cam, np.zeros((1, 3), np.float32), np.array([0]))
    px = r.read_pixels()[H // 2, W // 2].astype(int)
    # src + (1 - a) * dst = (128 + 127, 0 + 127, 0 + 127)
    np.testing.assert_allclose(px, [255, 127, 127], atol=2)
    r.release()


def test_tiles_on_many_pages_keep_their_own_images(gl):
    colours = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 0], [0, 255, 255],
                        [255, 0, 255], [255, 255, 255], [128, 128, 255], [255, 128, 0],
                        [0, 128, 0], [128, 0, 0]], np.uint8)
    n = len(colours)
    tiles = np.zeros((n, 8, 8, 4), np.uint8)
    tiles[..., :3] = colours[:, None, None]
    tiles[..., 3] = 255
    r = Renderer(gl, bundle_from_tiles(tiles), size=(W, H), max_layers=3)
    assert r.atlas.n_pages == 4
    cam = Camera(position=(0, 0, 100), target=(0, 0, 0), size=(W, H))
    xs = (np.arange(n) - n // 2) * 9.0
    pos = np.stack([xs, np.zeros(n), np.zeros(n)], axis=1).astype(np.float32)
    ids = np.random.default_rng(2).permutation(n)
    r.render(cam, pos, ids)
    img = r.read_pixels()
    px = np.round(cam.project(pos)).astype(int)
    np.testing.assert_array_equal(img[px[:, 1], px[:, 0]], colours[ids])
    r.release()


def test_distant_sprites_are_mipmapped_to_the_average_colour(gl):
    # A one-texel red/blue checker, shrunk about 9x: without mipmaps the bilinear
    # filter picks near-arbitrary texels (aliasing); with them every pixel is purple.
    checker = np.zeros((64, 64, 4), np.uint8)
    yy, xx = np.mgrid[:64, :64]
    checker[..., 3] = 255
    checker[..., 0] = np.where((xx + yy) % 2 == 0, 255, 0)
    checker[..., 2] = 255 - checker[..., 0]
    r = Renderer(gl, bundle_from_tiles(checker[None]), size=(W, H))
    cam = Camera(position=(0, 0, 0), target=(0, 0, -1), fov_y=40, size=(W, H), far=1e4)
    depth = 64 * cam.pixels_per_unit(1.0) / 7.1  # the tile is 7.1 px wide on screen
    r.render(cam, np.array([[0.3, 0.2, -depth]], np.float32), np.array([0]))
    centre = r.read_pixels()[H // 2 - 2:H // 2 + 2, W // 2 - 2:W // 2 + 2].astype(int)
    np.testing.assert_allclose(centre[..., 0], 127.5, atol=16)
    np.testing.assert_allclose(centre[..., 2], 127.5, atol=16)
    r.release()


def test_sprites_are_sorted_back_to_front_for_translucent_blending(gl):
    # A half-transparent red sprite in front of an opaque green one must blend over
    # it. Drawn front to back, the near sprite's depth would hide the far one.
    tiles = np.zeros((2, 16, 16, 4), np.uint8)
    tiles[0] = (128, 0, 0, 128)
    tiles[1] = GREEN
    r = Renderer(gl, bundle_from_tiles(tiles), size=(W, H), clear_color=(0, 0, 1))
    cam = Camera(position=(0, 0, 50), target=(0, 0, 0), size=(W, H))
    for ids, pos in [([0, 1], [[0, 0, 0], [0, 0, -20]]), ([1, 0], [[0, 0, -20], [0, 0, 0]])]:
        r.render(cam, np.array(pos, np.float32), np.array(ids))
        px = r.read_pixels()[H // 2, W // 2].astype(int)
        np.testing.assert_allclose(px, [128, 127, 0], atol=2)
    r.release()


def test_bad_sprite_arrays_are_refused(squares):
    cam = Camera(size=(W, H))
    with pytest.raises(ValueError, match="sprite ids"):
        squares.render(cam, np.zeros((1, 3), np.float32), np.array([3]))
    with pytest.raises(ValueError, match="positions"):
        squares.render(cam, np.zeros((2, 2), np.float32), np.array([0, 1]))


def test_pointer_unprojected_to_the_motion_plane_draws_under_the_pointer(squares):
    # What the mouse controller does: pointer pixel -> point on the plane z = const.
    cam = Camera(position=(40, 90, 160), target=(0, 0, -30), fov_y=50, size=(W, H))
    for px, py in [(60.0, 50.0), (250.0, 190.0), (160.0, 120.0)]:
        point = cam.unproject_to_plane(px, py, plane_z=-30.0)
        assert point[2] == pytest.approx(-30.0)
        squares.render(cam, point[None].astype(np.float32), np.array([0]))
        np.testing.assert_allclose(centroid(red_mask(squares.read_pixels())), [px, py],
                                   atol=0.75)


@pytest.mark.parametrize("max_layers", [None, 1, 2])
@pytest.mark.parametrize("near_first", [True, False])
def test_depth_order_holds_across_texture_pages(gl, max_layers, near_first):
    # Issue 10: sprites were grouped by page first, so a translucent sprite on one
    # page was drawn before (and depth-hid) a farther sprite on a later page.
    # Tiles: 0 half-transparent red, 1 opaque green, 2 opaque blue, 3 a spare.
    tiles = np.zeros((4, 16, 16, 4), np.uint8)
    tiles[0] = (128, 0, 0, 128)
    tiles[1] = GREEN
    tiles[2] = BLUE
    tiles[3] = RED
    r = Renderer(gl, bundle_from_tiles(tiles), size=(W, H), clear_color=(0, 0, 1),
                 max_layers=max_layers)
    cam = Camera(position=(0, 0, 50), target=(0, 0, 0), size=(W, H))
    near, far = [0, 0, 0], [0, 0, -20]
    cases = [
        # translucent red in front of opaque green (pages 0 and 1 at max_layers=1)
        ([0, 1], [near, far], [128, 127, 0]),
        # opaque blue (a later page) in front of opaque green
        ([2, 1], [near, far], [0, 0, 255]),
        # opaque green in front of translucent red: red is hidden
        ([1, 0], [near, far], [0, 255, 0]),
    ]
    for ids, pos, expected in cases:
        if not near_first:
            ids, pos = ids[::-1], pos[::-1]
        r.render(cam, np.array(pos, np.float32), np.array(ids))
        px = r.read_pixels()[H // 2, W // 2].astype(int)
        np.testing.assert_allclose(px, expected, atol=2)
    r.release()


def test_depth_order_holds_with_more_pages_than_one_draw_binds(gl):
    # More pages than samplers of one draw: the renderer draws depth-ordered runs
    # of page groups, so the order across groups must hold too.
    from vsprite.render._renderer import MAX_PAGES_PER_DRAW
    n = MAX_PAGES_PER_DRAW * 2 + 3
    tiles = np.zeros((n, 16, 16, 4), np.uint8)
    tiles[:] = GREEN
    tiles[0] = (128, 0, 0, 128)  # the translucent tile is on the first page
    tiles[-1] = BLUE  # and an opaque one on the last page group
    r = Renderer(gl, bundle_from_tiles(tiles), size=(W, H), clear_color=(0, 0, 0),
                 max_layers=1)
    assert r.atlas.n_pages == n
    cam = Camera(position=(0, 0, 120), target=(0, 0, 0), size=(W, H))
    # A row of opaque sprites, one per page, with the translucent one (page 0) in
    # front of the middle of them and an opaque blue (the last page) beside it.
    xs = (np.arange(n - 2) - (n - 2) // 2) * 3.0
    pos = [[x, 0, -30] for x in xs] + [[0, 0, -10], [12, 0, 0]]
    ids = list(range(1, n - 1)) + [0, n - 1]
    for order in (slice(None), slice(None, None, -1)):
        r.render(cam, np.array(pos, np.float32)[order], np.array(ids)[order])
        img = r.read_pixels()
        cx, cy = np.round(cam.project([0, 0, -10])).astype(int)
        np.testing.assert_allclose(img[cy, cx].astype(int), [128, 127, 0], atol=2)
        bx, by = np.round(cam.project([12, 0, 0])).astype(int)
        np.testing.assert_array_equal(img[by, bx], [0, 0, 255])
        # Every page's tile still shows its own image where nothing covers it.
        gx, gy = np.round(cam.project([xs[0], 0, -30])).astype(int)
        assert 0 <= gx < W
        np.testing.assert_array_equal(img[gy, gx], [0, 255, 0])
    r.release()


def test_two_bundles_share_one_depth_sorted_pass(gl):
    # A translucent red sprite of bundle 0 in front of an opaque green of bundle 1,
    # and the reverse: the order holds across bundles, and each bundle keeps its
    # own tiles and billboard size (bundle 1 has 16 px tiles at tile_scale 0.5,
    # so its billboards are 32 units wide like bundle 0's).
    red = np.zeros((1, 32, 32, 4), np.uint8)
    red[:] = (128, 0, 0, 128)
    green = np.zeros((2, 16, 16, 4), np.uint8)
    green[1] = GREEN
    fish, crab = bundle_from_tiles(red), bundle_from_tiles(green, tile_scale=0.5)
    r = Renderer(gl, [fish, crab], size=(W, H), clear_color=(0, 0, 1))
    cam = Camera(position=(0, 0, 100), target=(0, 0, 0), size=(W, H))
    for order in ((0, 1), (1, 0)):
        pos = np.array([[0, 0, 0], [0, 0, -20]], np.float32)[list(order)]
        kinds = np.array([0, 1])[list(order)]
        ids = np.array([0, 1])[list(order)]
        r.render(cam, pos, ids, bundle_index=kinds)
        img = r.read_pixels()
        np.testing.assert_allclose(img[H // 2, W // 2].astype(int), [128, 127, 0], atol=2)
    # Same world size: the green square spans 32 units at z = -20.
    r.render(cam, np.array([[0, 0, -20]], np.float32), np.array([1]), bundle_index=1)
    cols = np.flatnonzero(r.read_pixels()[H // 2, :, 1] > 128)
    assert (cols.max() + 1 - cols.min()) == pytest.approx(32 * cam.pixels_per_unit(120), abs=1.5)
    with pytest.raises(ValueError, match="sprite ids"):
        r.render(cam, np.zeros((1, 3), np.float32), np.array([1]), bundle_index=0)
    r.release()


def test_drawing_over_an_existing_frame_keeps_it(gl):
    tiles = box_tile(32, RED, (8, 8, 24, 24))[None]
    r = Renderer(gl, bundle_from_tiles(tiles), size=(W, H))
    cam = Camera(position=(0, 0, 100), target=(0, 0, 0), size=(W, H))
    for clear in (False, "depth"):
        r.fbo.use()
        r.fbo.clear(0.0, 0.5, 0.0, 1.0, depth=1.0)     # "the game's frame"
        r.render(cam, np.zeros((1, 3), np.float32), np.array([0]), clear=clear)
        img = r.read_pixels()
        np.testing.assert_array_equal(img[5, 5], [0, 128, 0])           # kept
        np.testing.assert_array_equal(img[H // 2, W // 2], [255, 0, 0])  # drawn over it
    # With clear=False the game's depth hides sprites behind its objects.
    r.fbo.use()
    r.fbo.clear(0.0, 0.5, 0.0, 1.0, depth=0.0)
    r.render(cam, np.zeros((1, 3), np.float32), np.array([0]), clear=False)
    np.testing.assert_array_equal(r.read_pixels()[H // 2, W // 2], [0, 128, 0])
    r.render(cam, np.zeros((1, 3), np.float32), np.array([0]))
    np.testing.assert_array_equal(r.read_pixels()[5, 5], [0, 0, 0])  # the default clears
    r.release()
