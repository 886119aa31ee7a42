"""Extraction against ground truth on the synthetic fish tank (SPEC sections 2-4)."""

from __future__ import annotations

import numpy as np
from scipy.stats import spearmanr


def _angle_error(a, b):
    """Absolute angle between 2-D vectors (degrees)."""
    d = np.arctan2(a[:, 1], a[:, 0]) - np.arctan2(b[:, 1], b[:, 0])
    return np.degrees(np.abs(np.angle(np.exp(1j * d))))


def test_every_frame_gives_one_sprite(fishtank_sprites):
    sprites, truth, fish, iou = fishtank_sprites
    usable = ~truth.touches_border[:, 0]
    # All frames where the fish is clear of the border are kept, nothing else.
    assert len(sprites) >= 0.95 * usable.sum()
    assert not truth.touches_border[sprites.frame, 0].any()
    assert sprites.meta["frames_read"] == truth.frames
    # --plane auto (the default) sees a side view of a tank, not a floor.
    assert sprites.meta["plane"] == "image", sprites.meta["plane_evidence"]


def test_mattes_match_true_masks(fishtank_sprites):
    sprites, truth, fish, iou = fishtank_sprites
    assert iou.mean() >= 0.9, iou.mean()
    assert np.percentile(iou, 5) >= 0.8


def test_centroids_match(fishtank_sprites):
    sprites, truth, fish, iou = fishtank_sprites
    err = np.hypot(*(sprites.centroid - truth.centroid[sprites.frame, fish]).T)
    assert np.median(err) <= 1.0, np.median(err)


def test_velocity_directions_match(fishtank_sprites):
    sprites, truth, fish, iou = fishtank_sprites
    true_v = truth.velocity_world[sprites.frame, fish, :2]  # x right, y up
    err = _angle_error(sprites.velocity.astype(np.float64), true_v)
    assert np.median(err) <= 10.0, np.median(err)
    # World units per frame: the speed follows the true speed scaled to the
    # reference depth (one source pixel at depth 1).
    speed = np.hypot(*sprites.velocity.T)
    true_speed = np.hypot(*true_v.T)
    assert spearmanr(speed, true_speed)[0] >= 0.8


def test_velocity_is_smooth(fishtank_sprites):
    """Matte jitter must not reach the velocity: frame-to-frame changes are small."""
    sprites, truth, fish, iou = fishtank_sprites
    v = sprites.velocity.astype(np.float64)
    same = sprites.next_in_run()[:-1]
    jump = np.hypot(*(v[1:] - v[:-1])[same].T)
    speed = np.hypot(*v.T)
    assert np.median(jump) <= 0.05 * np.median(speed)


def test_depth_follows_true_depth(fishtank_sprites):
    sprites, truth, fish, iou = fishtank_sprites
    true_depth = truth.depth[sprites.frame, fish]
    assert spearmanr(sprites.depth, true_depth)[0] >= 0.9
    for r in np.unique(sprites.run):
        sel = sprites.run == r
        if sel.sum() >= 60 and np.ptp(true_depth[sel]) > 0.1 * true_depth[sel].mean():
            assert spearmanr(sprites.depth[sel], true_depth[sel])[0] >= 0.9
    # Relative depth: the median is the reference depth 1.
    assert abs(np.median(sprites.depth) - 1.0) < 1e-3
    # Depth changed enough in this clip for the test to mean something.
    assert true_depth.max() / true_depth.min() >= 1.4


def test_perspective_correction_evens_out_size(fishtank_sprites):
    sprites, truth, fish, iou = fishtank_sprites
    raw = np.sqrt(sprites.area)
    corrected = np.sqrt(sprites.tiles[..., 3].reshape(len(sprites), -1).sum(axis=1) / 255.0)

    def cv(x):
        return x.std() / x.mean()

    assert cv(raw) >= 0.08  # the fish did change apparent size
    assert cv(corrected) <= cv(raw) / 3.0
    # scale = tile_scale * depth (tile px per source px).
    np.testing.assert_allclose(sprites.scale, sprites.meta["tile_scale"] * sprites.depth,
                               rtol=1e-5)


def test_tiles_are_centred_and_fill_the_tile(fishtank_sprites):
    sprites, truth, fish, iou = fishtank_sprites
    T = sprites.tile_size
    a = sprites.tiles[..., 3].astype(np.float64)
    ys, xs = np.mgrid[0:T, 0:T] + 0.5
    total = a.sum(axis=(1, 2))
    cx = (a * xs).sum(axis=(1, 2)) / total
    cy = (a * ys).sum(axis=(1, 2)) / total
    assert np.median(np.hypot(cx - T / 2, cy - T / 2)) < 0.5
    # The creature fills the tile (not tiny in a big tile) and is rarely clipped.
    extent = np.array([np.abs(np.argwhere(t > 8) + 0.5 - T / 2).max() for t in a])
    assert np.median(extent) >= 0.6 * T / 2
    edge = (a[:, 0].max(1) > 64) | (a[:, -1].max(1) > 64) | (a[:, :, 0].max(1) > 64) \
        | (a[:, :, -1].max(1) > 64)
    assert edge.mean() <= 0.05
    # Premultiplied alpha.
    assert (sprites.tiles[..., :3] <= sprites.tiles[..., 3:]).all()


def test_tiles_project_back_onto_the_mattes(fishtank_sprites, truth_tools):
    """Placing a tile back at its centroid and scale reproduces the matte."""
    sprites, truth, fish, iou = fishtank_sprites
    T = sprites.tile_size
    scores = []
    for i in range(0, len(sprites), 25):
        x0, y0, alpha = sprites.mattes[i]
        h, w = alpha.shape
        ys, xs = np.mgrid[0:h, 0:w]
        s = sprites.scale[i]
        tx = (xs + x0 - sprites.centroid[i, 0]) * s + T / 2
        ty = (ys + y0 - sprites.centroid[i, 1]) * s + T / 2
        inside = (tx >= 0) & (tx < T) & (ty >= 0) & (ty < T)
        back = np.zeros((h, w), np.uint8)
        back[inside] = sprites.tiles[i, ty[inside].astype(int), tx[inside].astype(int), 3]
        scores.append(truth_tools.matte_iou((x0, y0, back), (x0, y0, alpha >= 128)))
    assert np.mean(scores) >= 0.85


def test_positions_follow_the_convention(fishtank_sprites):
    sprites, truth, fish, iou = fishtank_sprites
    W, H = sprites.meta["frame_size"]
    cx, cy = (W - 1) / 2, (H - 1) / 2
    d = sprites.depth
    np.testing.assert_allclose(sprites.position[:, 0], (sprites.centroid[:, 0] - cx) * d,
                               rtol=1e-4, atol=1e-3)
    np.testing.assert_allclose(sprites.position[:, 1], -(sprites.centroid[:, 1] - cy) * d,
                               rtol=1e-4, atol=1e-3)
    np.testing.assert_allclose(sprites.position[:, 2], d, rtol=1e-6)
    assert sprites.meta["plane"] == "image"
    # The background plate is stored and looks like the tank without the fish.
    assert sprites.background.shape == (H, W, 3)


def test_file_round_trip(fishtank_sprites, tmp_path):
    from vsprite.precompute.extract import load_sprites, save_sprites

    sprites = fishtank_sprites[0]
    path = save_sprites(tmp_path / "tank.sprites", sprites.meta, sprites.arrays())
    back = load_sprites(path)
    assert len(back) == len(sprites)
    np.testing.assert_array_equal(back.tiles, sprites.tiles)
    np.testing.assert_allclose(back.velocity, sprites.velocity, rtol=1e-6)
    for key in ("frames_read", "frames_with_sprites", "tile_scale", "fps", "tile"):
        assert back.meta[key] == sprites.meta[key]


def test_extraction_is_deterministic(fishtank_clip, tmp_path):
    from vsprite.precompute.extract import extract_sprites, save_sprites

    video, truth = fishtank_clip
    files = []
    for name in ("a", "b"):
        s = extract_sprites(video, end=90)
        files.append(save_sprites(tmp_path / f"{name}.sprites", s.meta, s.arrays()).read_bytes())
    assert files[0] == files[1]


def test_mirror_adds_flipped_runs(fishtank_clip):
    from vsprite.precompute.extract import extract_sprites

    video, truth = fishtank_clip
    plain = extract_sprites(video, end=90)
    both = extract_sprites(video, end=90, mirror=True)
    n = len(plain)
    assert len(both) == 2 * n
    assert (both.mirrored[:n] == 0).all() and (both.mirrored[n:] == 1).all()
    np.testing.assert_array_equal(both.tiles[n:], plain.tiles[:, :, ::-1])
    np.testing.assert_allclose(both.velocity[n:, 0], -plain.velocity[:, 0], rtol=1e-6)
    np.testing.assert_allclose(both.velocity[n:, 1], plain.velocity[:, 1], rtol=1e-6)
    assert set(both.run[n:]).isdisjoint(set(both.run[:n]))
    assert (np.diff(both.run) >= 0).all()
